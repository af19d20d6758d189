"""The one decision timer: a method's decision on single channels as a user meets it (one channel, one thread,
warm, from the channel in memory to F and every phase), the device synchronised once on each side of a decision.
Where a method times its own decision (`decision_s` in its extras: method=unfolded, which leaves out the untrained
comparison its solver also computes; a frozen DDPG policy), that time is the decision's. The latency family, the
scaling family, the moving evaluation's measured latency and the policy's solver (through `timing.time_each`)
all time with it."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from ristool.channels.channel_set import Channels
from ristool.methods import Solution, get_method
from ristool.timing import one_thread, time_each


def decision_seconds(solution: Solution, wall_s: float) -> float:
    """A decision's time: the method's own (`decision_s`, the median where it holds several) or the wall time."""
    own = solution.extras.get("decision_s")
    return float(np.median(own)) if own is not None else wall_s


def time_decisions(
    decide: Callable[[int], Solution], count: int, device: torch.device | None = None, warm: bool = True
) -> tuple[list[Solution], np.ndarray]:
    """decide(r) for r = 0..count-1 on one thread, each alone after one untimed decide(0) (`warm`; the caller may
    have warmed up otherwise): (the solutions, each decision's seconds [count], `decision_seconds`)."""
    with one_thread():
        solutions, wall = time_each(decide, count, device, warm)
    return solutions, np.asarray([decision_seconds(s, t) for s, t in zip(solutions, wall, strict=True)])


def time_method(
    cfg: Any, channels: Channels, seed_of: Callable[[int], int], warm: bool = True
) -> tuple[list[Solution], np.ndarray]:
    """The method of `cfg` (a method's config, `RootConfig.method`) on each realization of `channels` alone
    (`time_decisions`), realization r from a generator seeded seed_of(r)."""
    solver = get_method(cfg.name)

    def decide(r: int) -> Solution:
        return solver(cfg, channels.realization(r), torch.Generator().manual_seed(seed_of(r)))

    return time_decisions(decide, channels.shape[0], channels.W.device, warm)
