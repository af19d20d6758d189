"""Imperfect channel knowledge: the estimate a method designs on.

    H_hat = H + E,  E ~ CN(0, v * P_link),  P_link = mean |entry|^2 of that link matrix in that realization

for every link (W, each H_i and each G_i); v = `csi_error` (0 = perfect CSI). Rates are always computed on H.
"""

from __future__ import annotations

import math

import torch

from ristool.channels.channel_set import Channels


def _perturb(x: torch.Tensor, variance: float, generator: torch.Generator) -> torch.Tensor:
    power = x.abs().square().mean(dim=tuple(range(1, x.ndim)), keepdim=True)  # per realization
    real = torch.randn(x.shape, generator=generator, dtype=torch.float64)
    imag = torch.randn(x.shape, generator=generator, dtype=torch.float64)
    noise = torch.complex(real, imag).to(device=x.device, dtype=x.dtype) / math.sqrt(2.0)
    return x + (variance * power).sqrt() * noise


def estimated_channels(channels: Channels, variance: float, generator: torch.Generator) -> Channels:
    """The channels as the method sees them; `channels` itself when `variance` is 0. Noise drawn on the CPU."""
    if variance == 0:
        return channels
    return channels.map(lambda link: _perturb(link, variance, generator))
