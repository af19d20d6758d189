# Small budgets for a first look and for CI.
name: quick
realizations: 32
episodes: 4              # DDPG: Z episodes ...
steps_per_episode: 500   # ... of T steps (the paper's 5000 x 20000 is the paper profile)
checkpoint_every: 500
