"""The interface every back end implements, and the lookup of `method=NAME`'s solver in the method table."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import hydra.utils
import numpy as np
import torch

from ristool.channels import streams
from ristool.channels.channel_set import Channels
from ristool.config.schema import METHODS, RootConfig
from ristool.errors import RistoolError


@dataclass
class Solution:
    """A method's output: its decision (F, thetas) on each realization, with what evaluate records beside it.

    F: [R, M, K] complex precoder, tr(F F^H) <= P_t; thetas[i]: [R, N_i] complex, |theta| = 1, for the
    RISs the method used (an empty list for a method without RIS; then h = W).
    history: [R, T] objective (sum rate, bit/s/Hz) after each outer iteration, for iterative methods.
    extras: per-realization columns [R] for metrics.csv (an SDR bound, iteration counts).

    The pair alone is `beamforming.unfolded_layers.Decision`, generic over numpy and torch because the policy
    decides one channel in numpy, and what a learner's `solution()` returns: two containers, since a decision made
    below `methods/` has no history or columns to carry.
    """

    F: torch.Tensor
    thetas: list[torch.Tensor]
    history: torch.Tensor | None = None
    extras: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def hop(self) -> int:
        return len(self.thetas)

    @classmethod
    def concatenate(cls, parts: list[Solution]) -> Solution:
        """The realizations of `parts` one after another; histories padded with their last value to the longest
        (and dropped unless every part has one), extras concatenated."""
        if len(parts) == 1:
            return parts[0]
        histories = [s.history for s in parts if s.history is not None]
        history = torch.cat(padded_histories(histories)) if len(histories) == len(parts) else None
        return cls(
            F=torch.cat([s.F for s in parts]),
            thetas=[torch.cat([s.thetas[i] for s in parts]) for i in range(parts[0].hop)],
            history=history,
            extras={key: np.concatenate([np.asarray(s.extras[key]) for s in parts]) for key in parts[0].extras},
        )


def padded_histories(histories: list[torch.Tensor]) -> list[torch.Tensor]:
    """Objective traces [..., T_j], each padded with its last value to the longest T."""
    length = max(h.shape[-1] for h in histories)
    return [torch.cat([h, h[..., -1:].expand(*h.shape[:-1], length - h.shape[-1])], -1) for h in histories]


def realization_generators(generator: torch.Generator, channels: Channels) -> list[torch.Generator]:
    """One torch generator a realization: realization n (its number in the evaluation, `Channels.numbers`) from
    the seed sequence (the method's seed, n) (`channels.streams.realization_generators`), so that what a method
    draws for it is the same whichever other realizations it is solved among (alone, in a chunk, among 500)."""
    return streams.realization_generators(generator.initial_seed(), channels.numbers)


Solver = Callable[..., Solution]
"""solve(method_cfg, channels, generator) -> Solution; a method with `Method.warm_start` also takes start=Solution."""


def get_method(name: str) -> Solver:
    """The solver of `method=name` in the method table (`config.schema.METHODS`):
    solve(method_cfg, channels, generator) -> Solution."""
    if name not in METHODS:
        raise RistoolError(f"method={name}: unknown method; expected one of: {', '.join(sorted(METHODS))}")
    try:
        return hydra.utils.get_method(METHODS[name].solver)
    except Exception as error:  # a plugin's solver path that does not import
        cause = error.__cause__ or error
        raise RistoolError(
            f"method={name}: its solver {METHODS[name].solver} does not import ({type(cause).__name__}: "
            f"{' '.join(str(cause).split())[:200]})"
        ) from None


def fraction_of(value: float, reference: float) -> float:
    """value / reference, the way a learner's rate is judged against its reference's; NaN where the reference is
    not a positive number (a rate that underflowed to 0, or none measured)."""
    return value / reference if reference > 0 else math.nan


REFERENCE_SEED_OFFSET = 104_729  # a training episode's reference method's generator: seed + this + episode


def reference_rate(cfg: RootConfig, channels: Channels, episode: int) -> float:
    """`method.reference`'s sum rate (bit/s/Hz) on training episode `episode`'s channel (one realization) with
    its default settings, from a generator of its own (seed + REFERENCE_SEED_OFFSET + episode); NaN if none."""
    name = cfg.method.reference
    if name is None:
        return float("nan")
    generator = torch.Generator().manual_seed(cfg.seed + REFERENCE_SEED_OFFSET + episode)
    return float(reference_sum_rates(name, channels, generator)[0])


def reference_sum_rates(name: str, channels: Channels, generator: torch.Generator) -> torch.Tensor:
    """Sum rates [R] (bit/s/Hz) of method `name` with its default settings on `channels`: the reference
    (`method.reference`) that a learner's rows and summaries are set against."""
    solution = get_method(name)(METHODS[name].schema(), channels, generator)
    return channels.sum_rates(solution.F, solution.thetas)


def runs_compiled(compiled: bool | None, channels: Channels) -> bool:
    """Whether a method with a `compiled` key (`method.compiled`) decides by its compiled CPU kernel: None picks it
    on the CPU and torch on a GPU; true on a GPU is refused rather than run slowly on the CPU's kernel."""
    on_cpu = channels.W.device.type == "cpu"
    if compiled and not on_cpu:
        raise RistoolError(
            f"method.compiled=true: the compiled kernel runs on the CPU, and these channels are on "
            f"{channels.W.device.type}; use method.compiled=null (torch on the GPU) or device=cpu"
        )
    return on_cpu if compiled is None else compiled
