# ristool's root config. The keys, their types and their defaults are the schemas in ristool/config/schema.py
# (`ristool_defaults`, first below): the paper's Fig. 2 setting. This file holds the links from the top-level keys
# that researchers override on the command line (`ristool evaluate method=zf distance=10 pt=10`) to the groups.
# The top-level keys and what they mean: `ristool evaluate --help` and RootConfig.
defaults:
  - ristool_defaults
  - _self_
  - system: fig2
  - scenario: chain
  - channel: rayleigh
  - method: zf
  - profile: quick

system:
  antennas: ${antennas}
  users: ${users}
  elements: ${elements}
  hop: ${hop}
  pt_w: ${pt}
scenario:
  distance_m: ${distance}
