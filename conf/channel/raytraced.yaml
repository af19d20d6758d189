# Every link of the chain traced by Sionna RT (pip install 'ristool[rt]') in a scene: a bundled scene by name or a
# Mitsuba XML file; ristool's geometry placed at origin_m, turned by heading_deg; the scene's materials at the
# carrier by ITU-R P.2040's laws, extrapolated (docs/model.md, "Ray-traced scenes").
# The keys and their defaults: RaytracedConfig in ristool/config/schema.py.
defaults:
  - base_raytraced
  - _self_
