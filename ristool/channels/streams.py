"""Where a draw's random numbers come from: realization r of an evaluation from a stream of its own, so that its
channel is a function of the seed, r and the setting only, the same whatever `profile.realizations`, chunking or
launcher (the first n draws of any evaluation are the n draws of an evaluation of n).

The streams (numpy SeedSequence entropy words; SeedSequence drops trailing zero words, which the nonzero last word
of each keeps from making two of them one):
    (seed, r, REALIZATION_STREAM)   realization r of an evaluation's draw (`channels.draw.draw_system`)
    (seed, r, MOTION_STREAM)        realization r's walk and fading in time (`channels.sequence`)
    (seed, e)                       training episode e's draw (`channels.draw.episode_channels`)
    (seed, e, j, 1), (seed, 0, j, 2)  the unfolded policy's training pools and held-out draws
and, for torch's draws, (a generator's seed, r) for realization r (`realization_generators`): a method's random
draws (`methods.base.realization_generators`) and the CSI error's (`channels.csi`).
"""

from __future__ import annotations

import numpy as np
import torch

REALIZATION_STREAM = 4
MOTION_STREAM = 5


def _row(value: np.ndarray | float, r: int, rows: int) -> np.ndarray | float:
    """Row r of a parameter broadcast against [rows, ...]: the parameter itself where it has no leading axis of
    `rows` (a scalar, or a shape shared by every row)."""
    array = np.asarray(value)
    if array.ndim and array.shape[0] == rows:
        return array[r]
    if array.ndim and array.shape[0] == 1:
        return array[0]
    return value


class PerRealization:
    """The draws of a numpy Generator made row by row: every array [R, ...] it returns has row r from generator r
    alone, asked for that row's shape, so that row r is the same whichever other rows are drawn beside it. Only
    the calls the draws make: `standard_normal(shape)` and `uniform(low, high, size)`, each shape leading with R."""

    def __init__(self, generators: list[np.random.Generator]) -> None:
        self.generators = generators

    @classmethod
    def of(cls, seed: int, first: int, count: int, stream: int) -> PerRealization:
        """Generators (seed, r, stream) for r = first .. first + count - 1."""
        return cls([np.random.default_rng((seed, r, stream)) for r in range(first, first + count)])

    def _rows(self, shape: tuple[int, ...]) -> int:
        if not shape or shape[0] != len(self.generators):
            raise ValueError(f"a per-realization draw of shape {shape}: expected [{len(self.generators)}, ...]")
        return shape[0]

    def standard_normal(self, shape: tuple[int, ...]) -> np.ndarray:
        rows = self._rows(tuple(shape))
        return np.stack([g.standard_normal(tuple(shape[1:])) for g in self.generators[:rows]])

    def uniform(
        self, low: np.ndarray | float = 0.0, high: np.ndarray | float = 1.0, size: tuple[int, ...] | None = None
    ) -> np.ndarray:
        shape = tuple(size) if size is not None else np.broadcast_shapes(np.shape(low), np.shape(high))
        rows = self._rows(shape)
        return np.stack(
            [g.uniform(_row(low, r, rows), _row(high, r, rows), shape[1:]) for r, g in enumerate(self.generators)]
        )


Rng = np.random.Generator | PerRealization
"""What a draw takes its random numbers from: one Generator (a training episode's, a pool's) or one a realization."""


def realization_generators(seed: int, numbers: range) -> list[torch.Generator]:
    """One CPU torch generator a realization: realization n (its number in the evaluation) from the seed sequence
    (seed, n), so that what is drawn for it is the same whichever other realizations are drawn beside it."""
    words = [np.random.SeedSequence((seed, n)).generate_state(2, np.uint32) for n in numbers]
    return [torch.Generator().manual_seed(int(w[0]) << 31 | int(w[1]) >> 1) for w in words]
