"""`ChannelSet`: R channel realizations of the multi-hop RIS system, as numpy arrays.

Shapes (R realizations, M BS antennas, K users, I RISs with N_1..N_I elements):
    W       : [R, K, M] complex, direct BS -> user rows w_k
    H[0]    : [R, N_1, M] complex, BS -> RIS 1
    H[i-1]  : [R, N_i, N_(i-1)] complex, RIS i-1 -> RIS i, i = 2..I
    G[i-1]  : [R, K, N_i] complex or None, RIS i -> user rows (None: RIS i reaches no user)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class ChannelSet:
    W: np.ndarray
    H: list[np.ndarray]
    G: list[np.ndarray | None]
    pt_w: float
    noise_w: float
    bandwidth_hz: float
    extras: dict[str, np.ndarray] = field(default_factory=dict)  # positions, gains, distance_m, seed

    @property
    def realizations(self) -> int:
        return int(self.W.shape[0])

    @property
    def users(self) -> int:
        return int(self.W.shape[1])

    @property
    def antennas(self) -> int:
        return int(self.W.shape[2])

    @property
    def hop(self) -> int:
        return len(self.H)

    @property
    def elements(self) -> list[int]:
        return [int(h.shape[1]) for h in self.H]
