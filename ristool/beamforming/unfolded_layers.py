r"""The unfolded ascent: a fixed number of WMMSE and phase-alignment steps, with per-layer parameters, that maps
a channel to F and every RIS's phases. `method=unfolded` runs it with parameters learned over many channels
(`rl.unfolded_training`); with its neutral parameters it is the plain algorithm ("untrained"). numpy arrays (one channel,
the low-latency path) or torch tensors (batches, training through autograd); docs/model.md, "The unfolded
policy".

In units where the noise power is 1 (W and every G_i divided by sigma), for channels h(theta) (`cascade`):

    start   theta = 1; `start_sweeps` times, for i = 1..I in turn (Gauss-Seidel):
                theta_i <- align(d/dtheta_i^* sum_k ||h_k||^2)         (the total gain: phase alignment)
            F = the matched filter h^H, scaled to P_t;  z = log10(P_t ||h||^2 / K) / 10   (the SNR feature)
    layer l (l = 1..L), with p_l = c_l0 + c_l1 z for each of lambda, log kappa, log gamma, nu (`PARAMETERS`;
            kappa and gamma bounded, `bounded_exp`):
            F, a, b <- regularised WMMSE step (weights w^kappa, multiplier gamma sigma^2 sum a / P_t)
            dh = b ⊙ F^H - a ⊙ (h F F^H) + lambda (||dh_wmse|| / ||h||) h   (-d WMSE / dh^*, plus the total gain)
            g_i = phase_gradients(dh)_i,  theta_i <- align(g_i + nu mean|g_i| theta_i)  for every RIS at once
    end     F <- one more regularised WMMSE step (parameters of index L)

with align(g) = g / |g| elementwise: the phases that maximise Re(g^H theta), the linearisation of the objective
(for the total gain, a convex quadratic, each alignment never lowers it; for the weighted MSE, nu = 0, it is the
majorisation step without its majoriser; nu > 0 holds each phase back towards where it was, a majoriser's share).
Every theta has |theta_n| = 1 and tr(F F^H) = P_t by construction. The neutral parameters (lambda = nu = 0,
kappa = gamma = 1, `neutral`) make each layer one WMMSE step and one phase alignment on its weighted MSE.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Generic

import numpy as np
import torch

from ristool.arrays import Array, conj_t, ones
from ristool.beamforming.wmmse import regularised_wmmse_step
from ristool.system_model import cascade, phase_gradients

PARAMETERS = ("mix", "log_weight_exponent", "log_mu_scale", "inertia")
"""The per-layer parameters, each an affine function c0 + c1 z of the SNR feature z: lambda (the total gain's
share in the phase step), log kappa (the exponent on the WMMSE weights), log gamma (the multiplier's scale), nu
(how far each phase is held back towards its value)."""


@dataclass(frozen=True)
class Decision(Generic[Array]):
    """F [..., M, K] (tr F F^H = P_t) and thetas[i] [..., N_i] (|theta| = 1) in the caller's units."""

    F: Array
    thetas: list[Array]


def neutral(layers: int) -> np.ndarray:
    """Coefficients [L + 1, 4, 2] of the plain algorithm: lambda = nu = 0, kappa = gamma = 1 in every layer."""
    return np.zeros((layers + 1, len(PARAMETERS), 2))


def align(theta: Array, gradient: Array | None) -> Array:
    """g / |g| elementwise: the unit-modulus phases closest to the gradient's direction; theta where there is no
    gradient (a RIS whose signal reaches no user)."""
    return theta if gradient is None else gradient / abs(gradient)


def hold_back(gradient: Array | None, theta: Array, inertia: Array | float) -> Array | None:
    """g + nu mean_n |g_n| theta ([..., N]; nu a number or [...]): the direction `align` turns theta to, held
    back towards theta itself by nu."""
    if gradient is None:
        return None
    return gradient + (inertia * abs(gradient).sum(-1) / gradient.shape[-1])[..., None] * theta


def start_phases(
    W: Array, H: Sequence[Array], G: Sequence[Array | None], sweeps: int, initial: Sequence[Array] | None = None
) -> list[Array]:
    """theta_i [..., N_i] from theta = 1 (or from `initial`, a previous decision's phases) by `sweeps` Gauss-Seidel
    passes of phase alignment on the total gain sum_k ||h_k||^2 (whose gradient in h is h itself)."""
    thetas = [ones(W, (*W.shape[:-2], H_i.shape[-2])) for H_i in H] if initial is None else list(initial)
    for _ in range(sweeps):
        for i in range(len(H)):
            h, upstream = cascade(W, H, G, thetas)
            thetas[i] = align(thetas[i], phase_gradients(h, H, G, thetas, upstream, last=i)[i])
    return thetas


def matched_filter(h: Array, pt_w: float) -> Array:
    """F = h^H [..., M, K] scaled to tr(F F^H) = P_t."""
    F = conj_t(h)
    return F * ((pt_w / (abs(F) ** 2).sum((-2, -1))) ** 0.5)[..., None, None]


def snr_feature(h: Array, pt_w: float) -> Array:
    """z [...] = log10(P_t ||h||_F^2 / K) / 10 (noise power 1): a tenth of the SNR in dB of one user served
    alone with all the power, averaged over the users."""
    K = h.shape[-2]
    energy = (abs(h) ** 2).sum((-2, -1)) * (pt_w / K)
    if isinstance(h, torch.Tensor):
        return torch.log10(energy) / 10.0
    return np.log10(energy) / 10.0


LOG_BOUND = 4.0
"""kappa and gamma are exp(LOG_BOUND tanh(p / LOG_BOUND)) of their affine p: e^p near p = 0, and never beyond
e^(+-4) (0.018-55), so that no learned layer makes the multiplier vanish (A + mu I singular) or the weights'
power overflow."""


def bounded_exp(p: Array | float) -> Array | float:
    """exp(LOG_BOUND tanh(p / LOG_BOUND)): a positive scale, 1 at p = 0, within e^(+-LOG_BOUND)."""
    if isinstance(p, torch.Tensor):
        return torch.exp(LOG_BOUND * torch.tanh(p / LOG_BOUND))
    if isinstance(p, float):
        return math.exp(LOG_BOUND * math.tanh(p / LOG_BOUND))
    return np.exp(LOG_BOUND * np.tanh(p / LOG_BOUND))


def decide(
    W: Array,
    H: Sequence[Array],
    G: Sequence[Array | None],
    pt_w: float,
    noise_w: float,
    coefficients: np.ndarray | torch.Tensor,
    start_sweeps: int,
    initial: Sequence[Array] | None = None,
) -> Decision[Array]:
    """The unfolded ascent on one channel (W [K, M], H[i] [N_i, N_(i-1)], G[i] [K, N_i] | None) or a batch
    ([..., K, M], ...). `coefficients` [L + 1, 4, 2] (`PARAMETERS`; `neutral(L)` for the plain algorithm): a numpy
    array, or a torch tensor through which the result can be differentiated. `initial`: the phases the start
    sweeps begin from (a previous decision's, a warm start; None: theta = 1)."""
    scale = 1.0 / math.sqrt(noise_w)
    W = W * scale
    G = [None if G_i is None else G_i * scale for G_i in G]
    thetas = start_phases(W, H, G, start_sweeps, initial)
    h, upstream = cascade(W, H, G, thetas)
    F = matched_filter(h, pt_w)
    feature = snr_feature(h, pt_w)
    # one channel: every learned scale a number, not an array of one; a batch: z [...], z_users [..., 1] for [..., K]
    one_channel = not isinstance(feature, torch.Tensor) and feature.ndim == 0
    z: Array | float = float(feature) if one_channel else feature
    z_users = z if one_channel else feature[..., None]
    fixed = isinstance(coefficients, np.ndarray)  # numbers, not a tensor to differentiate through
    c = coefficients.tolist() if fixed else coefficients
    layers = len(c) - 1
    for layer in range(layers + 1):
        (m0, m1), (k0, k1), (g0, g1), (n0, n1) = c[layer]
        kappa = 1.0 if fixed and k0 == k1 == 0.0 else bounded_exp(k0 + k1 * z_users)  # 1.0: the plain step
        gamma = 1.0 if fixed and g0 == g1 == 0.0 else bounded_exp(g0 + g1 * z)
        F, a, b = regularised_wmmse_step(h, F, pt_w, 1.0, kappa, gamma)
        if layer == layers:
            break
        Fh = conj_t(F)
        dh = b[..., None] * Fh - a[..., None] * (h @ (F @ Fh))
        if not (fixed and m0 == m1 == 0.0):
            norms = ((abs(dh) ** 2).sum((-2, -1)) / (abs(h) ** 2).sum((-2, -1))) ** 0.5
            dh = dh + ((m0 + m1 * z) * norms)[..., None, None] * h
        gradients = phase_gradients(dh, H, G, thetas, upstream)
        if not (fixed and n0 == n1 == 0.0):
            gradients = [hold_back(g, theta, n0 + n1 * z) for g, theta in zip(gradients, thetas, strict=True)]
        thetas = [align(theta, g) for theta, g in zip(thetas, gradients, strict=True)]
        h, upstream = cascade(W, H, G, thetas)
    return Decision(F, thetas)
