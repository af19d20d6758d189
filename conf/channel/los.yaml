# Rician: plane-wave LOS with ULA/UPA array responses plus Rayleigh scatter; k_factor_db: null = pure LOS;
# wavefront: spherical gives each element pair its own distance (near field).
# The keys and their defaults: LosConfig in ristool/config/schema.py.
defaults:
  - base_los
  - _self_
