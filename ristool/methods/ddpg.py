"""`method=ddpg` (Table I as written) and `method=ddpg_hybrid` (the options of docs/model.md "Beyond Table I"):
the agent on channel realizations, as the paper's Fig. 2 uses it.

Each realization is an episode of T = `method.steps_per_episode` steps (the profile's, by default). The R episodes
are stepped together by one agent that learns as it goes (`rl.learners.DdpgLearner` in the shared loop): every
step adds R transitions and makes `updates_per_step` minibatch updates; with method.fresh_per_episode each
realization is played, one after another, by an agent of its own. The best action each episode found is its
solution (`methods.learning`), with T + 1 reward evaluations (the initial action's and one per step).
`method.checkpoint=PATH` starts the agent's networks from a trained run (loaded with weights_only=True; a
checkpoint of another configuration is refused); `method.online=false` then plays that policy frozen: no
exploration noise, no updates, and `decision_s` times the episodes' play (the batch's time over R), not the
building of the agent and the reading of its checkpoint.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from ristool.channels.channel_set import Channels
from ristool.config.schema import DdpgConfig
from ristool.methods.base import Solution, realization_generators
from ristool.methods.learning import learned_solution
from ristool.rl.checkpoint import TrainingState
from ristool.rl.learners import DdpgLearner
from ristool.timing import timed


def solve_ddpg(cfg: DdpgConfig, channels: Channels, generator: torch.Generator) -> Solution:
    """One agent over the R episodes side by side, or (`fresh_per_episode`) an agent of its own per realization,
    realization r's from its own stream (`realization_generators`), so that its result is the same alone or among
    others."""
    if cfg.fresh_per_episode:  # one channel = one problem
        generators = realization_generators(generator, channels)
        return Solution.concatenate([play(cfg, channels.realization(r), g) for r, g in enumerate(generators)])
    return play(cfg, channels, generator)


def play(cfg: DdpgConfig, channels: Channels, generator: torch.Generator) -> Solution:
    """The agent (trained from `method.checkpoint` where given) played over the episodes of `channels`."""
    learner = DdpgLearner(cfg, channels, cfg.steps_per_episode, generator, online=cfg.online)
    if cfg.checkpoint:
        learner.start_from(Path(cfg.checkpoint))
    solution, seconds = timed(lambda: learned_solution(learner, channels, cfg.steps_per_episode), channels.W.device)
    if not cfg.online:  # a deployed policy's decision: its episode played, without building or loading the agent
        solution.extras["decision_s"] = np.full(channels.shape[0], seconds / channels.shape[0])
    return solution


def frozen_decisions(cfg: DdpgConfig, channels: Channels, generator: torch.Generator) -> Callable[[int], Solution]:
    """decide(r): `cfg.checkpoint`'s policy used frozen on realization r, its networks loaded once (as a deployed
    agent holds them): the episode's start (the initial action, evaluated), one actor pass and its action
    evaluated, the better of the two as F and the phases."""
    assert cfg.checkpoint is not None
    learner = DdpgLearner(cfg, channels.realization(0), 1, generator, online=False)
    learner.start_from(Path(cfg.checkpoint))

    def decide(r: int) -> Solution:
        learner.begin_episode(channels.realization(r), TrainingState())
        learner.step(TrainingState())
        best = learner.solution()
        return Solution(F=best.F, thetas=best.thetas)

    return decide
