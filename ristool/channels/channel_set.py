"""The two containers of R channel realizations of the multi-hop RIS system: `ChannelSet` as numpy arrays
(as drawn or read from a file) and `Channels` as torch tensors on one device (the maths, the back ends, the agent).

Shapes (R realizations, M BS antennas, K users, I RISs with N_1..N_I elements):
    W       : [R, K, M] complex, direct BS -> user rows w_k
    H[0]    : [R, N_1, M] complex, BS -> RIS 1
    H[i-1]  : [R, N_i, N_(i-1)] complex, RIS i-1 -> RIS i, i = 2..I
    G[i-1]  : [R, K, N_i] complex or None, RIS i -> user rows (None: RIS i reaches no user)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
import torch

from ristool.system_model import effective_channel, sinr


@dataclass
class ChannelSet:
    W: np.ndarray
    H: list[np.ndarray]
    G: list[np.ndarray | None]
    pt_w: float
    noise_w: float
    bandwidth_hz: float
    extras: dict[str, np.ndarray] = field(default_factory=dict)  # positions, gains, distance_m, seed
    first: int = 0  # the number of the first realization in its evaluation (a chunk's start), for its streams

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


@dataclass
class Channels:
    """A `ChannelSet` as torch tensors on one device: W [R, K, M]; H[i] [R, N_i, N_(i-1)]; G[i] [R, K, N_i]|None."""

    W: torch.Tensor
    H: list[torch.Tensor]
    G: list[torch.Tensor | None]
    pt_w: float
    noise_w: float
    bandwidth_hz: float
    first: int = 0  # realization 0's number in its evaluation: realization r's streams are those of first + r

    @classmethod
    def from_set(cls, channel_set: ChannelSet, device: torch.device, dtype: torch.dtype) -> Channels:
        def put(a: np.ndarray) -> torch.Tensor:
            return torch.as_tensor(np.ascontiguousarray(a)).to(device=device, dtype=dtype)

        return cls(
            W=put(channel_set.W),
            H=[put(h) for h in channel_set.H],
            G=[None if g is None else put(g) for g in channel_set.G],
            pt_w=channel_set.pt_w,
            noise_w=channel_set.noise_w,
            bandwidth_hz=channel_set.bandwidth_hz,
            first=channel_set.first,
        )

    @property
    def hop(self) -> int:
        return len(self.H)

    @property
    def shape(self) -> tuple[int, int, int]:
        """(R, K, M)."""
        R, K, M = self.W.shape
        return int(R), int(K), int(M)

    def sinrs(self, F: torch.Tensor, thetas: list[torch.Tensor]) -> torch.Tensor:
        """rho [R, K]: each user's SINR under the precoder F [R, M, K] and the phases thetas[i] [R, N_i] (none for a
        method without RIS) on these channels, through h = W + sum_i G_i diag(theta_i) H_i ... H_1
        (`system_model.effective_channel`). The one place a decision's channel and SINR are formed for scoring."""
        return sinr(effective_channel(self.W, self.H, self.G, thetas), F, self.noise_w)

    def sum_rates(self, F: torch.Tensor, thetas: list[torch.Tensor]) -> torch.Tensor:
        """C [R] = sum_k log2(1 + rho_k) (bit/s/Hz) of F and thetas on these channels (`sinrs`), in their
        precision: the rate of a solution, a policy's decision or a learner's action, wherever it is asked."""
        return torch.log2(1.0 + self.sinrs(F, thetas)).sum(-1)

    def map(self, link: Callable[[torch.Tensor], torch.Tensor]) -> Channels:
        """The same system with `link` applied to every link tensor, in the order W, H_1..H_I, the present G_i."""
        W = link(self.W)
        H = [link(h) for h in self.H]
        G = [None if g is None else link(g) for g in self.G]
        return replace(self, W=W, H=H, G=G)

    def realization(self, r: int) -> Channels:
        """Realization r alone, [1, ...] on every link (its number in the evaluation kept: `first`)."""
        return replace(self.map(lambda link: link[r : r + 1]), first=self.first + r)

    @property
    def numbers(self) -> range:
        """The realizations' numbers in their evaluation, first .. first + R - 1: what their streams are keyed by."""
        return range(self.first, self.first + self.shape[0])

    def normalised(self) -> Channels:
        """The same system in units of the noise power and of P_t: W and every G_i times sqrt(P_t / sigma^2),
        pt_w = noise_w = 1. Every sum rate is unchanged (the SINR is P_t |h f|^2 / sigma^2 with tr F F^H = 1),
        and draws of other distances and powers can then share one batch (`concatenate`)."""
        scale = math.sqrt(self.pt_w / self.noise_w)
        W = self.W * scale
        G = [None if g is None else g * scale for g in self.G]
        return replace(self, W=W, G=G, pt_w=1.0, noise_w=1.0)

    @classmethod
    def concatenate(cls, parts: list[Channels]) -> Channels:
        """The realizations of `parts` one after another ([sum R, ...]); they must share their system (shapes,
        which G_i are present, P_t, noise and bandwidth: `normalised` parts do)."""
        first = parts[0]
        for part in parts[1:]:
            if (part.pt_w, part.noise_w, [g is None for g in part.G]) != (
                first.pt_w,
                first.noise_w,
                [g is None for g in first.G],
            ):
                raise ValueError("channels of different systems cannot share a batch; normalise them first")
        G = [None if g is None else torch.cat([p.G[i] for p in parts]) for i, g in enumerate(first.G)]  # type: ignore[misc]
        return replace(
            first,
            W=torch.cat([p.W for p in parts]),
            H=[torch.cat([p.H[i] for p in parts]) for i in range(first.hop)],
            G=G,
        )
