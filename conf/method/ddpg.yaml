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
