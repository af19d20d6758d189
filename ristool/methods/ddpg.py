"""`method=ddpg`: the paper's agent on channel realizations, as its Fig. 2 uses it.

Each realization is an episode of T = `method.steps_per_episode` steps (the profile's, by default). The R episodes are stepped together
(`rl.env.BatchedEnv`) by one agent that learns as it goes: every step adds R transitions and makes one minibatch
update. The best action each episode found is its solution. `method.checkpoint=PATH` starts the agent's
networks from a trained run (loaded with weights_only=True; a checkpoint of another configuration is refused).
"""

from __future__ import annotations

from pathlib import Path

import torch

from ristool.config.schema import DdpgConfig
from ristool.methods.base import Solution, register
from ristool.rl.agent import DdpgAgent
from ristool.rl.env import BatchedEnv, initial_action
from ristool.rl.spaces import Layout, action_to_solution
from ristool.system_model import Channels


@register("ddpg")
def solve_ddpg(cfg: DdpgConfig, channels: Channels, generator: torch.Generator) -> Solution:
    from ristool.jobs.train import check_compatible, load_checkpoint

    R = channels.shape[0]
    steps = cfg.steps_per_episode
    env = BatchedEnv(channels, cfg.penalty)
    layout = Layout.of(channels)
    agent = DdpgAgent(cfg, layout, steps, R, channels.W.device, generator)
    if cfg.checkpoint:
        path = Path(cfg.checkpoint)
        state = load_checkpoint(path)
        check_compatible(state, layout, cfg, path)
        agent.load_networks(state["agent"])
    features = env.features.float()
    slots = agent.buffer.add_channels(features)
    previous = initial_action(channels, layout, cfg.init.value, generator).float()
    best_reward = env.rate(previous)
    best_action = previous.clone()
    for _ in range(steps):
        action = agent.act(previous, features, explore=True)
        reward = env.reward(action, previous)
        agent.buffer.add(previous, action, reward, slots)
        if agent.buffer.size >= max(cfg.warmup, cfg.batch_size):
            agent.update()
        rate = env.rate(action)
        better = rate > best_reward
        best_reward = torch.where(better, rate, best_reward)
        best_action = torch.where(better[:, None], action, best_action)
        previous = action
    F, thetas = action_to_solution(best_action, layout, channels.pt_w, channels.W.dtype)
    return Solution(F=F, thetas=thetas)
