# Wu & Zhang (TWC 2019) alternating optimisation, single hop: SDR (cvxpy, SCS) with Gaussian randomisation, then
# closed-form element-wise phase updates alternating with MRT (K = 1) or WMMSE (K > 1); docs/model.md, decision 10.
# The keys and their defaults: AoConfig in ristool/config/schema.py.
defaults:
  - base_ao
  - _self_
