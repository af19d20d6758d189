"""`method=es`: the reward-only population learner (`rl.es_search`) on channel realizations, online.

The R realizations are searched together (`rl.learners.PopulationLearner` in the shared loop), each with its own
phases and Adam moments, for `method.evaluations` reward evaluations each (the start's included; P + 1 per step):
every step evaluates R x (P + 1) actions in one batched call, realization r's perturbations from its own stream
(`realization_generators`), so that its search is the same among any others. The best action each realization
evaluated is its solution (`methods.learning`).
"""

from __future__ import annotations

import torch

from ristool.channels.channel_set import Channels
from ristool.config.schema import EsConfig
from ristool.methods.base import Solution, realization_generators
from ristool.methods.learning import learned_solution
from ristool.rl.learners import PopulationLearner


def es_steps(cfg: EsConfig, start_evaluations: int) -> int:
    """Steps that fit `cfg.evaluations` after the start's evaluations, P + 1 each."""
    return max(0, (cfg.evaluations - start_evaluations) // (cfg.population + 1))


def solve_es(cfg: EsConfig, channels: Channels, generator: torch.Generator, start: Solution | None = None) -> Solution:
    """The search from `cfg.start`'s candidates; `start` (a previous decision, a warm start): its phases are one
    more candidate, one more reward evaluation."""
    start_thetas = None if start is None else start.thetas
    learner = PopulationLearner(cfg, channels, generator, start_thetas, realization_generators(generator, channels))
    return learned_solution(learner, channels, es_steps(cfg, learner.start_evaluations))
