"""The paper's DDPG agent: state/action layout, gymnasium environment, networks, replay buffer, Algorithm 1."""
