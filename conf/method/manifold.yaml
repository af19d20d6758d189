# WMMSE precoder alternating with Riemannian gradient ascent on each RIS's phases (complex circle manifold),
# for any number of hops and per-user hop masks; batched over realizations on the CPU or a GPU.
name: manifold
max_iterations: 200
tolerance: 1.0e-5
restarts: 1
phase_steps: 2
wmmse_steps: 1
step_rad: 0.5
