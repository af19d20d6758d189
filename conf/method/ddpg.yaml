# The paper's DDPG agent: Algorithm 1 with Table I's values, which are the defaults of DdpgConfig in
# ristool/config/schema.py (docs/model.md gives each reading of the paper: decay, activations, exploration noise,
# penalty, the state's direct channel; and each option beyond Table I, off by default).
defaults:
  - base_ddpg
  - _self_

steps_per_episode: ${profile.steps_per_episode}   # evaluate: T steps per realization
