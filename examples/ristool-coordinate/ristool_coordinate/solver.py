r"""The solver of `method=coordinate`, on ristool's batched tensors (any number of hops, CPU or GPU).

With every RIS but i held, h = c + (D ⊙ theta_i) U (`ristool.system_model.ris_linear_form`); changing element n
of RIS i to the phase p moves h by (p - theta_in) D[:, n] U[n, :], so the L candidates of one element are one
batched evaluation of [R, L + 1] effective channels (the current phase is candidate 0: no step lowers the rate).
"""

from __future__ import annotations

import math

import numpy as np
import torch

from ristool.beamforming.precoding import best_closed_form_precoder, keep_better_precoder
from ristool.beamforming.spectral import spectral_phases
from ristool.beamforming.wmmse import wmmse
from ristool.channels.channel_set import Channels
from ristool.methods.base import Solution
from ristool.system_model import affine_channel, effective_channel, ris_linear_form, sum_rate
from ristool_coordinate import CoordinateConfig


def closed_form_rate(h: torch.Tensor, pt_w: float, noise_w: float) -> torch.Tensor:
    """Sum rate [...] of the closed-form precoder on effective channels h [..., K, M]."""
    shape = h.shape[:-2]
    flat = h.reshape(-1, *h.shape[-2:])
    return sum_rate(flat, best_closed_form_precoder(flat, pt_w, noise_w), noise_w).reshape(shape)


def element_sweep(
    c: torch.Tensor, D: torch.Tensor, U: torch.Tensor, theta: torch.Tensor, levels: torch.Tensor, pt_w: float, noise_w: float
) -> torch.Tensor:
    """One pass over the N elements of one RIS: theta [R, N] -> theta, each element set to the best of its current
    phase and `levels` [L] for the sum rate with the closed-form F."""
    theta = theta.clone()
    h = affine_channel(c, D, U, theta)  # [R, K, M]
    for n in range(theta.shape[1]):
        candidates = torch.cat([theta[:, n : n + 1], levels.expand(theta.shape[0], -1)], 1)  # [R, L + 1]
        move = (candidates - theta[:, n : n + 1])[..., None, None] * (D[:, None, :, n, None] * U[:, None, None, n, :])
        trial = h[:, None] + move  # [R, L + 1, K, M]
        best = closed_form_rate(trial, pt_w, noise_w).argmax(1)
        rows = torch.arange(theta.shape[0], device=theta.device)
        theta[:, n] = candidates[rows, best]
        h = trial[rows, best]
    return theta


def solve_coordinate(cfg: CoordinateConfig, channels: Channels, generator: torch.Generator) -> Solution:
    R, K, M = channels.shape
    pt_w, noise_w, dtype = channels.pt_w, channels.noise_w, channels.W.dtype
    device = channels.W.device
    ones = [torch.ones((R, h.shape[1]), dtype=dtype, device=device) for h in channels.H]
    thetas = spectral_phases(channels, ones)
    levels = torch.polar(torch.ones(cfg.grid), torch.arange(cfg.grid) * (2 * math.pi / cfg.grid)).to(dtype).to(device)
    history = [closed_form_rate(effective_channel(channels.W, channels.H, channels.G, thetas), pt_w, noise_w)]
    for _ in range(cfg.sweeps):
        for i in range(len(thetas)):
            c, D, U = ris_linear_form(channels.W, channels.H, channels.G, thetas, i)
            thetas[i] = element_sweep(c, D, U, thetas[i], levels, pt_w, noise_w)
        history.append(closed_form_rate(effective_channel(channels.W, channels.H, channels.G, thetas), pt_w, noise_w))
        if bool((history[-1] - history[-2] <= cfg.tolerance * history[-2].abs()).all()):
            break
    h = effective_channel(channels.W, channels.H, channels.G, thetas)
    F = wmmse(h, best_closed_form_precoder(h, pt_w, noise_w), pt_w, noise_w, cfg.wmmse_steps)
    F = keep_better_precoder(h, F, pt_w, noise_w)
    trace = torch.stack(history, -1).double().cpu()
    return Solution(F=F, thetas=thetas, history=trace, extras={"iterations": np.full(R, float(len(history) - 1))})
