r"""Discrete RIS phases: quantise any method's solution to 2^b levels, optionally followed by a local search.

    theta_q = exp(j 2 pi / L * round(arg(theta) L / (2 pi))),  L = 2^b

For one user and many elements, plain quantisation keeps the fraction (L / pi * sin(pi / L))^2 of the received
power (0.405, 0.81, 0.95 for b = 1, 2, 3), the mean of cos^2 of a phase error uniform in [-pi / L, pi / L].

After quantising, the precoder is refitted to the new effective channel: the better of the method's F and ZF
water-filling (regularised ZF when K > M) is kept, per realization. The local search then visits every element
of every RIS in turn and sets it to the level with the highest sum rate with F fixed (batched over realizations
and levels through the affine form of `ris_linear_form`), then refits F again; it never lowers the sum rate.
"""

from __future__ import annotations

import math

import torch

from ristool.methods.base import Solution
from ristool.methods.precoding import rzf_precoder, zf_precoder
from ristool.system_model import Channels, effective_channel, ris_linear_form, sum_rate


def quantize(theta: torch.Tensor, bits: int) -> torch.Tensor:
    """Nearest of the 2^bits phases exp(j 2 pi l / 2^bits) for each entry of theta."""
    levels = 2**bits
    step = 2 * math.pi / levels
    index = torch.round(torch.angle(theta) / step)
    return torch.polar(torch.ones_like(index), index * step).to(theta.dtype)


def plain_quantization_power_factor(bits: int) -> float:
    """(L / pi sin(pi / L))^2: the expected power kept by plain b-bit quantisation of co-phased elements."""
    levels = 2**bits
    return (levels / math.pi * math.sin(math.pi / levels)) ** 2


def _refit(channels: Channels, thetas: list[torch.Tensor], F: torch.Tensor) -> torch.Tensor:
    h = effective_channel(channels.W, channels.H, channels.G, thetas)
    R, K, M = h.shape
    fresh = (
        zf_precoder(h, channels.pt_w, channels.noise_w) if K <= M else rzf_precoder(h, channels.pt_w, channels.noise_w)
    )
    better = sum_rate(h, fresh, channels.noise_w) > sum_rate(h, F, channels.noise_w)
    return torch.where(better[:, None, None], fresh, F)


def local_search(
    channels: Channels, thetas: list[torch.Tensor], F: torch.Tensor, bits: int, sweeps: int
) -> list[torch.Tensor]:
    """Element-wise search over the 2^bits levels, F fixed; returns the new phases (never a lower sum rate)."""
    levels = torch.polar(torch.ones(2**bits, dtype=torch.float64), torch.arange(2**bits) * 2 * math.pi / 2**bits)
    levels = levels.to(device=F.device, dtype=F.dtype)
    thetas = [t.clone() for t in thetas]
    for _ in range(sweeps):
        for i in range(len(thetas)):
            c, D, U = ris_linear_form(channels.W, channels.H, channels.G, thetas, i)
            h = c + (D * thetas[i].unsqueeze(-2)) @ U
            for n in range(thetas[i].shape[1]):
                # h as a function of element n's phase z: h + (z - theta_n) D[:, :, n] U[:, n, :]
                direction = D[:, :, n, None] * U[:, None, n, :]  # [R, K, M]
                change = levels[None, :] - thetas[i][:, n, None]  # [R, L]
                candidates = h[:, None] + change[:, :, None, None] * direction[:, None]  # [R, L, K, M]
                R, L = change.shape
                rates = sum_rate(candidates.reshape(R * L, *h.shape[1:]), F.repeat_interleave(L, 0), channels.noise_w)
                best = rates.reshape(R, L).argmax(-1)
                thetas[i][:, n] = levels[best]
                h = h + change.gather(1, best[:, None])[:, :, None] * direction
    return thetas


def apply_phase_bits(solution: Solution, channels: Channels, bits: int, search: bool, sweeps: int) -> Solution:
    """The solution with its phases quantised to 2^bits levels (on the channels the method designed on)."""
    if not solution.thetas:
        return solution
    thetas = [quantize(t, bits) for t in solution.thetas]
    F = _refit(channels, thetas, solution.F)
    if search:
        thetas = local_search(channels, thetas, F, bits, sweeps)
        F = _refit(channels, thetas, F)
    return Solution(F=F, thetas=thetas, history=solution.history, extras=solution.extras)
