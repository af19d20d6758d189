# Wu & Zhang (TWC 2019) alternating optimisation, single hop: SDR (cvxpy, SCS) with Gaussian randomisation, then
# closed-form element-wise phase updates alternating with MRT (K = 1) or WMMSE (K > 1); docs/model.md, decision 10.
# The keys and their meaning: AoConfig in ristool/config/schema.py.
name: ao
randomizations: 100
max_iterations: 1000
tolerance: 1.0e-6
phase_sweeps: 1
wmmse_steps: 1
wmmse_start_steps: 30
refinements: 50
sdr_eps: 1.0e-4
gain_sdr_eps: 1.0e-3
gain_sdr_max_iters: 200
