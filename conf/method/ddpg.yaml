# The paper's DDPG agent: Algorithm 1 with Table I's values. docs/model.md gives each reading of the paper
# (decay, activations, exploration noise, penalty, the state's direct channel).
name: ddpg
gamma: 0.99          # beta
actor_lr: 0.001      # mu_a
critic_lr: 0.001     # mu_c
tau: 0.001           # tau_a = tau_c
decay: 0.005         # lambda_a = lambda_c ...
decay_mode: weight_decay   # ... read as Adam weight decay (per_episode: lr *= 1 - decay each episode; none)
buffer_size: 100000  # D
batch_size: 16       # W
target_every: 1      # U
hidden: [256, 256]
critic_activation: relu    # relu | tanh
noise_std: 0.1       # Gaussian exploration noise on the whitened action
noise_decay: 1.0
init: maxmin         # maxmin | svd | random: the action in the episode's first state
penalty: 0.0         # beam-change penalty weight (off by default)
warmup: 16
checkpoint: null     # evaluate: start from a trained checkpoint
steps_per_episode: ${profile.steps_per_episode}   # evaluate: T steps per realization
reference: manifold  # train: manifold's sum rate on each episode's channel, a column of rewards.csv (null: off)
# Options beyond Table I (docs/model.md "Beyond Table I"); these values are Table I as written.
precoder: actor            # actor: F in the action | zf | wmmse: the action holds only phases, F in closed form
wmmse_steps: 3             # precoder=wmmse: WMMSE updates per action
residual_scale: 0.0        # > 0: a = project(s_a + residual_scale tanh(actor output))
actor_zero_init: false     # last actor layer zero, its bias the episode's initial action: mu(s) starts there
anchor_scale: 1.0          # with actor_zero_init: bias = this x the initial action (an actor step turns ~actor_lr / this rad)
anchor_decay: true         # with actor_zero_init: weight decay also on the anchored bias (false: it keeps its scale)
fresh_per_episode: false   # new networks, optimisers and replay buffer for every channel
reward_normalisation: none # none | initial: learn from r / r_0 - 1, r_0 the initial action's rate
twin_critics: false        # TD3: min of two target critics
target_noise_std: 0.0      # TD3 target policy smoothing
target_noise_clip: 0.5
policy_delay: 1            # TD3: actor and targets every d-th critic update
updates_per_step: 1        # minibatch updates per environment step
channel_state: true        # the whitened channels in the state (false: the previous action alone)
online: true               # evaluate: false plays the checkpoint's policy frozen (no noise, no updates)
