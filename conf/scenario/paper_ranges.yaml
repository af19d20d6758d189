# The chain scenario with its last RIS 16 m from the BS, whatever the distance: the setting where the sensitivity
# study (REPRODUCTION.md) finds the paper's 1 Gbit/s ranges, two hops about +50 % over ZF and +14 % over one hop
# (measured 1.49 and 1.13). Chosen to match those ranges, so it is no evidence for them; it is the paper's regime
# for testing its claims 2 and 3.
defaults:
  - chain
  - _self_

name: paper_ranges
last_ris: fixed
last_ris_x_m: 16.0
