# Every link CN(0, beta) per element pair: the paper's simulations.
defaults:
  - base_rayleigh
  - _self_
