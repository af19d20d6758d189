# The budgets of a full reproduction.
name: paper
realizations: 500
episodes: 5000           # Table I: Z
steps_per_episode: 20000 # Table I: T
checkpoint_every: 20000
