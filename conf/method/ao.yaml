# Wu & Zhang (TWC 2019) alternating optimisation, single hop: SDR (cvxpy, SCS) with Gaussian randomisation, then
# closed-form element-wise phase updates alternating with MRT (K = 1) or WMMSE (K > 1); docs/model.md, decision 10.
# Every option and its default is declared once, in AoConfig (ristool/config/schema.py).
name: ao
