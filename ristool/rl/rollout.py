r"""One step of Algorithm 1, the one function every caller runs (train, method=ddpg, the benchmarks, the tests):

    a_t = mu(s_t) (+ exploration noise),  r_t = R(a_t; h),  D <- D + (s_t, a_t, r'_t, s_(t+1)),
    `updates_per_step` minibatch updates once D holds a minibatch,  s_(t+1) = (a_t, h)

with r'_t = r_t (Table I) or, with method.reward_normalisation=initial, r_t / r_0 - 1 where r_0 is the rate of
the episode's initial action: the learning signal then has the same scale on every channel and power.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from ristool.rl.agent import DdpgAgent
from ristool.rl.env import BatchedEnv, initial_action


@dataclass
class Episodes:
    """P episodes in progress: environment, buffer slots [P] (host), previous actions [P, D_a], and the rate
    [P] of each episode's initial action (the learning-off baseline and r_0 of the reward normalisation)."""

    env: BatchedEnv
    features: torch.Tensor  # [P, D_ch] float32
    slots: torch.Tensor
    previous: torch.Tensor
    initial_rate: torch.Tensor


def begin_episodes(
    agent: DdpgAgent,
    env: BatchedEnv,
    generator: torch.Generator,
    previous: torch.Tensor | None = None,
    slots: torch.Tensor | None = None,
    initial_rate: torch.Tensor | None = None,
) -> Episodes:
    """Start P episodes on env's channels (previous None), or continue resumed ones (their previous action,
    slots and initial rate). New episodes start with fresh networks and buffer if method.fresh_per_episode."""
    new = previous is None
    if new and agent.cfg.fresh_per_episode and agent.buffer.size > 0:
        agent.fresh()
    features = env.features.float()
    if slots is None:  # a resumed episode keeps its slot: minibatches see the same rows
        slots = agent.buffer.add_features(features)
    if previous is None:
        previous = initial_action(env.channels, env.layout, agent.cfg.init.value, generator).float()
        initial_rate = env.rate(previous)
        if agent.cfg.actor_zero_init and agent.cfg.residual_scale == 0 and not agent.cfg.checkpoint:
            agent.anchor(previous[0])  # the first episode's initial action (all P share it with precoder != actor)
    if initial_rate is None:  # a checkpoint of a run that did not record it
        initial_rate = env.rate(previous)
    return Episodes(env, features, slots, previous, initial_rate)


def learning_reward(agent: DdpgAgent, reward: torch.Tensor, initial_rate: torch.Tensor) -> torch.Tensor:
    """r'_t [P]: what the agent stores and learns from."""
    if agent.cfg.reward_normalisation.value == "initial":
        return reward / initial_rate.clamp_min(1e-12) - 1.0
    return reward


def rollout_step(
    agent: DdpgAgent, episodes: Episodes, explore: bool = True, learn: bool = True
) -> tuple[torch.Tensor, torch.Tensor, tuple[torch.Tensor, torch.Tensor] | None]:
    """(a_t [P, D_a], r_t [P], the last update's (critic, actor) losses or None); advances episodes.previous."""
    previous = episodes.previous
    action = agent.act(previous, episodes.features, explore=explore)
    reward = episodes.env.reward(action, previous)
    losses = None
    if learn:
        agent.buffer.add(previous, action, learning_reward(agent, reward, episodes.initial_rate), episodes.slots)
        if agent.ready():
            for _ in range(agent.cfg.updates_per_step):
                losses = agent.update()
    episodes.previous = action
    return action, reward, losses
