# The paper's eq. 1 at the carrier: one LOS ray plus `rays` single-bounce NLOS rays, each with reflection loss.
# wavefront: spherical gives each element its own path length on every ray (near field).
# The keys and their defaults: MultirayConfig in ristool/config/schema.py.
defaults:
  - base_multiray
  - _self_
