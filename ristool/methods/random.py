"""`method=random`: uniformly random phases theta_in = exp(j 2 pi u), u ~ U[0, 1), on every RIS of the chain,
then ZF (or regularised ZF) on the resulting effective channel h_k. The floor any RIS optimiser must beat."""

from __future__ import annotations

import math

import torch

from ristool.beamforming.precoding import rzf_precoder, zf_precoder
from ristool.channels.channel_set import Channels
from ristool.config.schema import RandomConfig
from ristool.methods.base import Solution
from ristool.system_model import effective_channel


def random_phases(R: int, elements: list[int], generator: torch.Generator, like: torch.Tensor) -> list[torch.Tensor]:
    """Unit-modulus phases [R, N_i] for each RIS, drawn on the CPU (same numbers on every device)."""
    thetas = []
    for n in elements:
        angle = 2.0 * math.pi * torch.rand((R, n), generator=generator, dtype=torch.float64)
        thetas.append(torch.polar(torch.ones_like(angle), angle).to(device=like.device, dtype=like.dtype))
    return thetas


def solve_random(cfg: RandomConfig, channels: Channels, generator: torch.Generator) -> Solution:
    R, K, M = channels.shape
    thetas = random_phases(R, [h.shape[1] for h in channels.H], generator, channels.W)
    h = effective_channel(channels.W, channels.H, channels.G, thetas)
    if cfg.precoder.value == "rzf":
        F = rzf_precoder(h, channels.pt_w, channels.noise_w)
    else:
        F = zf_precoder(h, channels.pt_w, channels.noise_w, cfg.power_allocation.value)
    return Solution(F=F, thetas=thetas)
