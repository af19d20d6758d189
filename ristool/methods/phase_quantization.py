r"""Discrete RIS phases: quantise any method's solution to 2^b levels, optionally followed by a local search.

    theta_q = exp(j 2 pi / L * round(arg(theta) L / (2 pi))),  L = 2^b

For one user and many elements, plain quantisation keeps the fraction (L / pi * sin(pi / L))^2 of the received
power (0.405, 0.81, 0.95 for b = 1, 2, 3), the mean of cos^2 of a phase error uniform in [-pi / L, pi / L].

After quantising, the precoder is refitted to the new effective channel: the better of the method's F and ZF
water-filling (regularised ZF when K > M) is kept, per realization. The local search then visits every element
of every RIS in turn and tries each of the 2^b levels, judging each candidate with the better of the current F
and its own refitted ZF water-filling precoder (batched over realizations and levels through the affine form of
`ris_linear_form`; a ZF precoder held fixed would make every single change look worse, a WMMSE one would not).
A change is kept only when it raises the sum rate.
"""

from __future__ import annotations

import math

import torch

from ristool.beamforming.precoding import closed_form_precoder, keep_better_precoder
from ristool.channels.channel_set import Channels
from ristool.methods.base import Solution
from ristool.system_model import effective_channel, ris_linear_form, sum_rate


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
    """F or a fresh precoder on h(thetas), whichever gives the higher sum rate, per realization."""
    h = effective_channel(channels.W, channels.H, channels.G, thetas)
    return keep_better_precoder(h, F, channels.pt_w, channels.noise_w)


def local_search(
    channels: Channels, thetas: list[torch.Tensor], F: torch.Tensor, bits: int, sweeps: int
) -> tuple[list[torch.Tensor], torch.Tensor]:
    """Element-wise search over the 2^bits levels; each candidate is judged with the better of the current F and
    its own refitted ZF precoder.

    A change is kept only when it raises the sum rate, so the result is never worse. Returns (thetas, F)."""
    angles = torch.arange(2**bits, dtype=torch.float64) * (2 * math.pi / 2**bits)
    levels = torch.polar(torch.ones_like(angles), angles).to(device=F.device, dtype=F.dtype)
    noise_w, pt_w = channels.noise_w, channels.pt_w
    thetas = [t.clone() for t in thetas]
    h = effective_channel(channels.W, channels.H, channels.G, thetas)
    rate = sum_rate(h, F, noise_w)
    for _ in range(sweeps):
        for i in range(len(thetas)):
            c, D, U = ris_linear_form(channels.W, channels.H, channels.G, thetas, i)
            for n in range(thetas[i].shape[1]):
                # h as a function of element n's phase z: h + (z - theta_n) D[:, :, n] U[:, n, :]
                direction = D[:, :, n, None] * U[:, None, n, :]  # [R, K, M]
                change = levels[None, :] - thetas[i][:, n, None]  # [R, L]
                R, L = change.shape
                candidates = (h[:, None] + change[:, :, None, None] * direction[:, None]).reshape(R * L, *h.shape[1:])
                fixed = F.repeat_interleave(L, 0)
                refitted = closed_form_precoder(candidates, pt_w, noise_w)
                rate_fixed = sum_rate(candidates, fixed, noise_w)
                rate_refitted = sum_rate(candidates, refitted, noise_w)
                use_refit = (rate_refitted > rate_fixed)[:, None, None]
                precoders = torch.where(use_refit, refitted, fixed)
                rates = torch.maximum(rate_fixed, rate_refitted).reshape(R, L)
                best_rate, best = rates.max(-1)
                take = best_rate > rate
                pick = torch.arange(R, device=best.device) * L + best
                thetas[i][:, n] = torch.where(take, levels[best], thetas[i][:, n])
                F = torch.where(take[:, None, None], precoders[pick], F)
                h = torch.where(take[:, None, None], candidates[pick], h)
                rate = torch.where(take, best_rate, rate)
    return thetas, F


def apply_phase_bits(solution: Solution, channels: Channels, bits: int, search: bool, sweeps: int) -> Solution:
    """The solution with its phases quantised to 2^bits levels (on the channels the method designed on)."""
    if not solution.thetas:
        return solution
    thetas = [quantize(t, bits) for t in solution.thetas]
    F = _refit(channels, thetas, solution.F)
    if search:
        thetas, F = local_search(channels, thetas, F, bits, sweeps)
    return Solution(F=F, thetas=thetas, history=solution.history, extras=solution.extras)
