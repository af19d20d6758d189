# The unfolded policy: a fixed count of WMMSE + phase-alignment layers with per-layer parameters learned over
# freshly drawn channels (`ristool train method=unfolded`); `method.checkpoint=PATH` decides with them, and without
# a checkpoint it runs untrained (the plain algorithm). docs/model.md, "The unfolded policy".
# The keys and their defaults: UnfoldedConfig in ristool/config/schema.py.
defaults:
  - base_unfolded
  - _self_
