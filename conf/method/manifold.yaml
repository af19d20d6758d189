# WMMSE precoder alternating with Riemannian gradient ascent on each RIS's phases (complex circle manifold),
# for any number of hops and per-user hop masks; batched over realizations on the CPU or a GPU.
# restarts: 1 = the spectral start only, 2 = also method=random's phases, more = further random draws.
name: manifold
max_iterations: 200
tolerance: 1.0e-5
restarts: 2
phase_steps: 2
wmmse_steps: 1
step_rad: 0.5
