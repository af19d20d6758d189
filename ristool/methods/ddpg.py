"""`method=ddpg` (Table I as written) and `method=ddpg_hybrid` (the options of docs/model.md "Beyond Table I"):
the agent on channel realizations, as the paper's Fig. 2 uses it.

Each realization is an episode of T = `method.steps_per_episode` steps (the profile's, by default). The R episodes
are stepped together (`rl.rollout.rollout_step`) by one agent that learns as it goes: every step adds R
transitions and makes `updates_per_step` minibatch updates; with method.fresh_per_episode each realization is
played, one after another, by an agent of its own. The best action each episode found is its solution; `metrics.csv` gets
each realization's reward `evaluations` (T + 1: the initial action's and one per step) and `initial_bps_hz`.
`method.checkpoint=PATH` starts the agent's networks from a trained run (loaded with weights_only=True; a
checkpoint of another configuration is refused); `method.online=false` then plays that policy frozen: no
exploration noise, no updates.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ristool.channels.channel_set import Channels
from ristool.config.schema import DdpgConfig
from ristool.methods.base import Solution
from ristool.rl.agent import DdpgAgent
from ristool.rl.checkpoint import check_compatible, load_checkpoint
from ristool.rl.env import make_env
from ristool.rl.rollout import begin_episodes, rollout_step


def solve_ddpg(cfg: DdpgConfig, channels: Channels, generator: torch.Generator) -> Solution:
    R = channels.shape[0]
    if cfg.fresh_per_episode and R > 1:  # one channel = one problem: an agent of its own per realization
        parts = [solve_ddpg(cfg, channels.realization(r), generator) for r in range(R)]
        thetas = [torch.cat([p.thetas[i] for p in parts]) for i in range(len(parts[0].thetas))]
        extras = {key: np.concatenate([p.extras[key] for p in parts]) for key in parts[0].extras}
        return Solution(F=torch.cat([p.F for p in parts]), thetas=thetas, extras=extras)
    steps = cfg.steps_per_episode
    env = make_env(cfg, channels)
    agent = DdpgAgent(cfg, env.layout, steps, R, channels.W.device, generator)
    if cfg.checkpoint:
        path = Path(cfg.checkpoint)
        state = load_checkpoint(path)
        check_compatible(state, env.layout, cfg, path)
        agent.load_networks(state["agent"])
    episodes = begin_episodes(agent, env, generator)
    best_reward = episodes.initial_rate
    best_action = episodes.previous.clone()
    for _ in range(steps):
        action, reward, _ = rollout_step(agent, episodes, explore=cfg.online, learn=cfg.online)
        rate = reward if not cfg.penalty else env.rate(action)
        better = rate > best_reward
        best_reward = torch.where(better, rate, best_reward)
        best_action = torch.where(better[:, None], action, best_action)
    F, thetas, _ = env.solution(best_action)
    extras = {
        "evaluations": np.full(R, float(steps + 1)),  # the initial action's and one per step
        "initial_bps_hz": episodes.initial_rate.double().cpu().numpy(),
    }
    return Solution(F=F, thetas=thetas, extras=extras)
