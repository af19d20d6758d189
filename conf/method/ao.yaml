# Wu & Zhang (TWC 2019) alternating optimisation, single hop: SDR on the phases (cvxpy, SCS) with Gaussian
# randomisation; K = 1 alternates with MRT, K > 1 with WMMSE (docs/model.md, decision 10).
name: ao
randomizations: 100
max_iterations: 3
tolerance: 1.0e-4
wmmse_steps: 30
refinements: 50
sdr_eps: 1.0e-4
surrogate_eps: 1.0e-3
surrogate_max_iters: 200
