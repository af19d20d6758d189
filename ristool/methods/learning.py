"""A learner method's solution: the learner plays one episode per realization (all R side by side) through the
shared loop (`rl.loop`), and its best evaluated action is the solution. `metrics.csv` gets each realization's
reward `evaluations` (the start's included) and `initial_bps_hz` (the start's rate, learning off)."""

from __future__ import annotations

import numpy as np

from ristool.channels.channel_set import Channels
from ristool.methods.base import Solution
from ristool.rl.learners import Learner
from ristool.rl.loop import evaluations_after, play


def learned_solution(learner: Learner, channels: Channels, steps: int) -> Solution:
    """Play `steps` steps of `learner` on `channels` and return its best action as the solution."""
    play(learner, channels, steps)
    best = learner.solution()
    R = channels.shape[0]
    extras = {
        "evaluations": np.full(R, float(evaluations_after(learner, steps))),
        "initial_bps_hz": learner.initial_rate().double().cpu().numpy(),
    }
    return Solution(F=best.F, thetas=best.thetas, extras=extras)
