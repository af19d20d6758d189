"""`method=zf`: the paper's ideal benchmark without RIS (I = 0): zero forcing on the direct channel W only."""

from __future__ import annotations

import torch

from ristool.beamforming.precoding import zf_precoder
from ristool.channels.channel_set import Channels
from ristool.config.schema import ZfConfig
from ristool.methods.base import Solution


def solve_zf(cfg: ZfConfig, channels: Channels, generator: torch.Generator) -> Solution:
    """F = ZF(W) with water-filling (or equal) power; no RIS takes part, whatever `hop` is."""
    F = zf_precoder(channels.W, channels.pt_w, channels.noise_w, cfg.power_allocation.value)
    return Solution(F=F, thetas=[])
