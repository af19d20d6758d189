# The paper's ideal benchmark without RIS: ZF directions on W, power over users by water-filling or equally.
# The keys and their defaults: ZfConfig in ristool/config/schema.py.
defaults:
  - base_zf
  - _self_
