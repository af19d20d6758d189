# The improved agent: Algorithm 1's code path (method=ddpg) with the options of docs/model.md "Beyond Table I",
# each measured in docs/ablation.md. Everything not set here is Table I's value (conf/method/ddpg.yaml).
# "Hybrid": the actor learns the RIS phases, F comes in closed form from them (a WMMSE step from ZF).
defaults:
  - ddpg
  - _self_

name: ddpg_hybrid
precoder: wmmse            # F in closed form from the phases: ZF + water-filling, then WMMSE steps ...
wmmse_steps: 1             # ... one (3 is slower and measured no better)
fresh_per_episode: true    # one channel = one problem: new networks and buffer per channel
gamma: 0.0                 # a contextual bandit: the reward of a_t does not depend on later actions
actor_zero_init: true      # the actor's first action is the episode's initial one (every theta = 1) ...
anchor_scale: 0.1          # ... its bias 0.1 x that action: an actor step turns a phase by ~actor_lr / 0.1 rad ...
anchor_decay: false        # ... and keeps that scale (Table I's weight decay shrank it to 0: steps grew, then collapsed)
reward_normalisation: initial  # ... and it learns from r / r_0 - 1, the gain over that action
channel_state: false       # the state is the previous action: the channel is constant within an episode
buffer_size: 2000          # the recent neighbourhood of the moving policy
batch_size: 64
warmup: 64
actor_lr: 0.003
