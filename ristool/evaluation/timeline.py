r"""When a moving evaluation's decisions are made and land, and which steps are scored.

The channel is a sequence at steps (frames) t_n = n dt. A method decides back to back, as a receiver with one
processor would: decision j is made on the channel at step j k and lands k steps later, where it stays in force
until the next one lands,

    k = max(1, ceil(latency / dt))   frames from a decision's channel to its landing,
    decision in force at step n >= k:  j(n) = floor(n / k) - 1, made on step j(n) k, so n - j(n) k in [k, 2k).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ristool.errors import RistoolError


@dataclass(frozen=True)
class Timeline:
    """When decisions are made and which steps are scored: a decision lands `lag` = k steps after its channel."""

    lag: int
    scored: np.ndarray  # steps [S], ascending, each >= lag
    decisions: np.ndarray  # decision indices j [J] made (step j k each), ascending

    def in_force(self, step: int) -> int:
        """j(n) = floor(n / k) - 1: the decision in force at step `step` (>= k)."""
        return step // self.lag - 1


def lag_steps(latency_s: float, interval_s: float) -> int:
    """k = max(1, ceil(latency / dt)): a decision lands on the first frame after its latency."""
    return max(1, math.ceil(latency_s / interval_s - 1e-9))


def timeline(
    latency_s: float, interval_s: float, steps: int, decisions: int, samples: int, warm_start: bool
) -> Timeline:
    """The scored steps (every one while `decisions` decisions are in force, from the first landing k to
    (decisions + 1) k - 1 or the sequence's end, `samples` evenly spaced where there are more) and the decisions
    they need (all of 0..max with a warm start, which chains them)."""
    k = lag_steps(latency_s, interval_s)
    if k >= steps:
        raise RistoolError(
            f"latency {latency_s * 1e3:.4g} ms: longer than the sequence ({(steps - 1) * interval_s * 1e3:.4g} ms,"
            " motion.duration_ms), so no decision lands; expected a shorter latency_ms or a longer motion.duration_ms"
        )
    scored = np.arange(k, min(steps, (decisions + 1) * k))
    if len(scored) > samples:
        scored = np.unique(np.round(np.linspace(scored[0], scored[-1], samples)).astype(int))
    needed = np.unique(scored // k - 1)
    return Timeline(k, scored, np.arange(needed.max() + 1) if warm_start else needed)


def time_average(rate_t: np.ndarray) -> np.ndarray:
    """The mean over the last axis as x_0 + mean(x - x_0): the same number, and exactly x_0 where every step's
    rate is x_0 (a user standing still), which a plain mean of equal numbers is not always."""
    first = rate_t[..., :1]
    return (first + (rate_t - first).mean(-1, keepdims=True))[..., 0]
