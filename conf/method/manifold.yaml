# WMMSE precoder alternating with Riemannian gradient ascent on each RIS's phases (complex circle manifold),
# for any number of hops and per-user hop masks; batched over realizations on the CPU or a GPU.
# restarts: 1 = the spectral start only, 2 = also method=random's phases, more = further random draws.
# The keys and their defaults: ManifoldConfig in ristool/config/schema.py.
defaults:
  - base_manifold
  - _self_
