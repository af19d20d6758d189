"""Imperfect channel knowledge: the estimate a method designs on.

    H_hat = H + E,  E ~ CN(0, v * P_link),  P_link = mean |entry|^2 of that link matrix in that realization

for every link (W, each H_i and each G_i); v = `csi_error` (0 = perfect CSI). Rates are always computed on H.
"""

from __future__ import annotations

import math

import torch

from ristool.channels.channel_set import Channels
from ristool.channels.streams import realization_generators


def _perturb(x: torch.Tensor, variance: float, generators: list[torch.Generator]) -> torch.Tensor:
    power = x.abs().square().mean(dim=tuple(range(1, x.ndim)), keepdim=True)  # per realization
    shape = x.shape[1:]
    real, imag = (
        torch.stack([torch.randn(shape, generator=g, dtype=torch.float64) for g in generators]) for _ in range(2)
    )
    noise = torch.complex(real, imag).to(device=x.device, dtype=x.dtype) / math.sqrt(2.0)
    return x + (variance * power).sqrt() * noise


def estimated_channels(channels: Channels, variance: float, generator: torch.Generator) -> Channels:
    """The channels as the method sees them; `channels` itself when `variance` is 0. Noise drawn on the CPU,
    realization r's from its own stream (`generator`'s seed, r) (`streams.realization_generators`), so that a
    draw's estimate is the same in any batch or chunk."""
    if variance == 0:
        return channels
    generators = realization_generators(generator.initial_seed(), channels.numbers)
    return channels.map(lambda link: _perturb(link, variance, generators))
