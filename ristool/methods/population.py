"""`method=es`: the reward-only population learner (`rl.population`) on channel realizations, online.

The R realizations are searched together, each with its own phases and Adam moments, for `method.evaluations`
reward evaluations each (the start's included; P + 1 per step): every step evaluates R x (P + 1) actions in one
batched call. The best action each realization evaluated is its solution; `metrics.csv` gets its `evaluations`
and `initial_bps_hz` (the start's rate, learning off).
"""

from __future__ import annotations

import numpy as np
import torch

from ristool.channels.channel_set import Channels
from ristool.config.schema import EsConfig
from ristool.methods.base import Solution
from ristool.rl.population import PopulationSearch


def es_steps(cfg: EsConfig, start_evaluations: int) -> int:
    """Steps that fit `cfg.evaluations` after the start's evaluations, P + 1 each."""
    return max(0, (cfg.evaluations - start_evaluations) // (cfg.population + 1))


def solve_es(cfg: EsConfig, channels: Channels, generator: torch.Generator) -> Solution:
    search = PopulationSearch.begin(cfg, channels)
    for _ in range(es_steps(cfg, search.evaluations)):
        search.step(generator)
    F, thetas = search.solution()
    R = channels.shape[0]
    extras = {
        "evaluations": np.full(R, float(search.evaluations)),
        "initial_bps_hz": search.initial_rate.double().cpu().numpy(),
    }
    return Solution(F=F.detach(), thetas=[t.detach() for t in thetas], extras=extras)
