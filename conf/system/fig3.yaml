# @package _global_
# The paper's Fig. 3 setting: Fig. 2's with K = 4 users, N_i = 64 elements and Pt = 5 W (also 20 and 30 W).
defaults:
  - fig2
  - _self_

pt: 5.0
users: 4
elements: 64
system:
  name: fig3
