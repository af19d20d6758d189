# The improved agent: Algorithm 1's code path (method=ddpg) with the options docs/model.md "Beyond Table I"
# lists and docs/ablation.md measures. Everything not set here is Table I's value (conf/method/ddpg.yaml).
defaults:
  - ddpg
  - _self_

name: ddpg_hybrid
precoder: wmmse            # F in closed form from the phases: ZF + water-filling, then WMMSE steps
wmmse_steps: 3
fresh_per_episode: true    # one channel = one problem: new networks and buffer per episode
gamma: 0.0                 # a contextual bandit: the reward of a_t does not depend on later actions
residual_scale: 0.1        # actions move around the previous action ...
actor_zero_init: true      # ... and the first one is the episode's initial action
reward_normalisation: initial
