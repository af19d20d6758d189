"""`method=random`: uniformly random phases theta_in = exp(j 2 pi u), u ~ U[0, 1), on every RIS of the chain,
then ZF (or regularised ZF) on the resulting effective channel h_k. The floor any RIS optimiser must beat."""

from __future__ import annotations

import math

import torch

from ristool.beamforming.precoding import rzf_precoder, zf_precoder
from ristool.channels.channel_set import Channels
from ristool.config.schema import RandomConfig
from ristool.methods.base import Solution, realization_generators
from ristool.system_model import effective_channel


def random_phases(generators: list[torch.Generator], elements: list[int], like: torch.Tensor) -> list[torch.Tensor]:
    """Unit-modulus phases [R, N_i] for each RIS, realization r's from generators[r] (RIS by RIS), drawn on the CPU
    (the same numbers on every device)."""
    angles = [[2.0 * math.pi * torch.rand(n, generator=g, dtype=torch.float64) for n in elements] for g in generators]
    thetas = []
    for i in range(len(elements)):
        angle = torch.stack([a[i] for a in angles])
        thetas.append(torch.polar(torch.ones_like(angle), angle).to(device=like.device, dtype=like.dtype))
    return thetas


def solve_random(cfg: RandomConfig, channels: Channels, generator: torch.Generator) -> Solution:
    R, K, M = channels.shape
    generators = realization_generators(generator, channels)
    thetas = random_phases(generators, [h.shape[1] for h in channels.H], channels.W)
    h = effective_channel(channels.W, channels.H, channels.G, thetas)
    if cfg.precoder.value == "rzf":
        F = rzf_precoder(h, channels.pt_w, channels.noise_w)
    else:
        F = zf_precoder(h, channels.pt_w, channels.noise_w, cfg.power_allocation.value)
    return Solution(F=F, thetas=thetas)
