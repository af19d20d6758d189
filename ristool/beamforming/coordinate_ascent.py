r"""Element-wise coordinate ascent of one RIS's phases, the optimiser behind AO's independent reference
(`python -m ristool.bench ao-quality`, BENCHMARKS.md): written to share no code with `method=ao`, so that AO is
judged by something that cannot make its mistakes.

The objective is a function of theta alone, C(theta) = the sum rate of ZF with water-filling on the effective
channel h(theta) = c + (D diag(theta)) U (one RIS, `system_model.affine_channel`). From each of S random phase
vectors, a sweep sets every theta_n in turn to the best of L phases on a grid (the L trial channels
h + (p - theta_n) D_n U_n batched at once), until a sweep gains less than 1e-7 relative; F is then the better of
WMMSE (from ZF) and ZF water-filling, and the best of the S starts is kept.
"""

from __future__ import annotations

import numpy as np
import torch

from ristool.beamforming.precoding import keep_better_precoder, waterfilling, zf_precoder
from ristool.beamforming.wmmse import wmmse
from ristool.channels.channel_set import Channels
from ristool.system_model import affine_channel, sum_rate


def zf_rate(h: torch.Tensor, pt_w: float, noise_w: float) -> torch.Tensor:
    """Sum rate [...] of ZF with water-filling on h [..., K, M] (K <= M): g_k = 1 / [(h h^H)^-1]_kk."""
    shape = h.shape[:-2]
    flat = h.reshape(-1, *h.shape[-2:])
    scale = flat.abs().square().mean((-2, -1), keepdim=True).sqrt()
    inverse = torch.linalg.inv((flat / scale) @ (flat / scale).mH)
    gains = scale[..., 0].square() / torch.diagonal(inverse, dim1=-2, dim2=-1).real  # [B, K]
    powers = waterfilling(gains, pt_w, noise_w)
    return torch.log2(1 + powers * gains / noise_w).sum(-1).reshape(shape)


def coordinate_ascent(channels: Channels, starts: int, sweeps: int, grid: int, seed: int) -> np.ndarray:
    """Best sum rate [R] on one-RIS `channels` of at most `sweeps` sweeps from each of `starts` random phase
    vectors (drawn from a generator seeded `seed`), on a grid of `grid` phases."""
    R, K, M = channels.shape
    G = channels.G[0]
    assert G is not None, "RIS 1 reaches the users"
    c, D, U = (x.to(torch.complex128).repeat_interleave(starts, 0) for x in (channels.W, G, channels.H[0]))
    N = U.shape[1]
    g = torch.Generator().manual_seed(seed)
    theta = torch.exp(2j * torch.pi * torch.rand(R * starts, N, generator=g, dtype=torch.float64))
    phases = torch.exp(2j * torch.pi * torch.arange(grid, dtype=torch.float64) / grid)  # [L]
    pt_w, noise_w = channels.pt_w, channels.noise_w
    h = affine_channel(c, D, U, theta)
    previous = zf_rate(h, pt_w, noise_w)
    for _ in range(sweeps):
        for n in range(N):
            # h_k(theta_n = p) = h_k + (p - theta_n) D_kn U_n:   [B, L, K, M]
            trial = h[:, None] + (phases[None, :] - theta[:, n, None])[..., None, None] * (
                D[:, None, :, n, None] * U[:, None, None, n, :]
            )
            best = zf_rate(trial, pt_w, noise_w).argmax(-1)
            theta[:, n] = phases[best]
            h = trial[torch.arange(h.shape[0]), best]
        rate = zf_rate(h, pt_w, noise_w)
        if bool(((rate - previous) < 1e-7 * previous.abs()).all()):
            break
        previous = rate
    F_zf = zf_precoder(h, pt_w, noise_w)
    F = keep_better_precoder(h, wmmse(h, F_zf, pt_w, noise_w, 100), pt_w, noise_w)
    return sum_rate(h, F, noise_w).reshape(R, starts).amax(-1).numpy()
