r"""The WMMSE precoder of Shi et al., "An Iteratively Weighted MMSE Approach to Distributed Sum-Utility
Maximization for a MIMO Interfering Broadcast Channel", IEEE TSP 2011, for single-antenna users, batched.

For effective channels h [R, K, M] and precoder F [R, M, K] one step is

    T_k = sum_j |h_k f_j|^2 + sigma^2,   u_k = (h_k f_k)^* / T_k,   w_k = 1 / (1 - |h_k f_k|^2 / T_k) = 1 + rho_k
    A = sum_k w_k |u_k|^2 h_k^H h_k  [M, M],   B = [w_1 u_1^* h_1^H, ..., w_K u_K^* h_K^H]  [M, K]
    F = (A + mu I)^{-1} B,   mu >= 0 the smallest with tr(F F^H) <= P_t

mu solves the secular equation p(mu) = sum_m c_m / (lambda_m + mu)^2 = P_t on A's eigenvalues lambda_m
(c_m = ||(V^H B)_m||^2) by Newton's method on psi(mu) = p(mu)^(-1/2), which is concave and increasing: from
mu = 0 the iterates rise to the root without passing it, quadratically near it (Moré & Sorensen's secular
equation of the trust region), so a fixed NEWTON_STEPS replaces a bisection.

Each step never lowers the sum rate (block coordinate descent on the weighted MSE), and tr(F F^H) <= P_t.
The solves run in complex128 on channels normalised by their RMS, whatever the caller's precision.
"""

from __future__ import annotations

import torch

from ristool.arrays import Array, amax, conj_t, eye, solve

NEWTON_STEPS = 8  # worst relative error of mu after k steps over 128,000 random spectra: 4e-3 (4), 2e-7 (5), 1e-11 (6)


def _normalise(h: torch.Tensor, noise_w: float) -> tuple[torch.Tensor, torch.Tensor]:
    scale = h.abs().square().mean((-2, -1), keepdim=True).sqrt().clamp_min(1e-300)
    return h / scale, noise_w / scale.square()[..., 0]  # [R, K, M], [R, 1]


def receiver_powers(h: Array, F: Array, noise_w: float | Array) -> tuple[Array, Array, Array, Array]:
    """(s_k = h_k f_k, |s_k|^2, T_k, I_k) [..., K] of precoder F [..., M, K] on channels h [..., K, M]: the signal
    amplitude and power, the total received power T_k = |s_k|^2 + I_k, and the interference plus noise
    I_k = sum_(j != k) |h_k f_j|^2 + sigma^2, summed as (sum_j - the signal) + sigma^2, which is at least sigma^2 in
    floating point too (a sum of non-negative terms is never below one of them). numpy or torch."""
    gains = h @ F  # [..., K, K]
    powers = abs(gains) ** 2
    own = powers.diagonal(0, -2, -1)
    interference = powers.sum(-1) - own + noise_w
    return gains.diagonal(0, -2, -1), own, interference + own, interference


def mmse_receivers(h: Array, F: Array, noise_w: float | Array) -> tuple[Array, Array]:
    """The MMSE receivers u_k = s_k^* / T_k and weights w_k = T_k / I_k = 1 / (1 - |s_k|^2 / T_k), [..., K]
    (`receiver_powers`); numpy or torch."""
    signal, _, total, interference = receiver_powers(h, F, noise_w)
    return signal.conj() / total, total / interference


def regularised_wmmse_step(
    h: Array, F: Array, pt_w: float, noise_w: float, weight_exponent: float | Array = 1.0, mu_scale: float | Array = 1.0
) -> tuple[Array, Array, Array]:
    r"""One WMMSE update of F [..., M, K] with the power multiplier in closed form instead of a search:

        a_k = w_k^kappa |u_k|^2,   b_k = w_k^kappa u_k^*          (`mmse_receivers`; kappa = weight_exponent)
        F = c (A + mu I)^{-1} B,   A = h^H diag(a) h,  B = h^H diag(b),  mu = mu_scale sigma^2 sum_k a_k / P_t

    with c scaling tr(F F^H) to P_t (Christensen et al., "Weighted sum-rate maximization using weighted MMSE for
    MIMO-BC beamforming design", IEEE TWC 2008: the multiplier of the MSE with a common receive scaling). kappa = 1
    and mu_scale = 1 is that step; the unfolded policy learns both per layer. One solve of M x M, no
    eigendecomposition: the step of a decision that must be fast, its weights written from the powers directly
    (u_k^* = s_k / T_k, |u_k|^2 = |s_k|^2 / T_k^2). `weight_exponent` is a number or an array that broadcasts
    against [..., K], `mu_scale` a number or [...]. With kappa != 1 the weights are w_k^kappa / max_j w_j^kappa,
    which scales a and b by one factor per channel (F is unchanged by it) and keeps the power from overflowing.
    Returns (F, a, b); numpy or torch.
    """
    signal, own, total, interference = receiver_powers(h, F, noise_w)
    if isinstance(weight_exponent, float) and weight_exponent == 1.0:
        scale = 1.0 / interference  # w_k / T_k
    else:  # (w / max_k w)^kappa: F and the weighted MSE's direction are unchanged by a common factor of a and b
        w = total / interference
        scale = (w / amax(w)) ** weight_exponent / total
    a = scale * own / total
    b = scale * signal
    hH = conj_t(h)
    A = hH @ (a[..., None] * h)
    mu = mu_scale * noise_w * a.sum(-1) / pt_w
    F_new = solve(A + mu[..., None, None] * eye(h, h.shape[-1]), hH * b[..., None, :])
    power = (abs(F_new) ** 2).sum((-2, -1))
    return F_new * ((pt_w / power) ** 0.5)[..., None, None], a, b


def wmmse_step(h: torch.Tensor, F: torch.Tensor, pt_w: float, noise_w: float) -> torch.Tensor:
    """One WMMSE update of F [R, M, K] for channels h [R, K, M]; returns the new F in F's dtype."""
    out_dtype = F.dtype
    hn, noise = _normalise(h.to(torch.complex128), noise_w)
    F64 = F.to(torch.complex128)
    u, w = mmse_receivers(hn, F64, noise)
    alpha = (w * u.abs().square()).unsqueeze(-1)  # [R, K, 1]
    A = hn.mH @ (alpha * hn)  # [R, M, M]
    B = hn.mH * (w * u.conj()).unsqueeze(-2)  # [R, M, K]
    eigenvalues, V = torch.linalg.eigh(A)
    eigenvalues = eigenvalues.clamp_min(0.0)
    VB = V.mH @ B  # [R, M, K]
    tiny = 1e-12 * eigenvalues.amax(-1, keepdim=True).clamp_min(1e-300)
    on_range = eigenvalues > tiny
    weights = torch.where(on_range, VB.abs().square().sum(-1), 0.0)  # [R, M]: c_m; B has no null-space part

    def inverse(mu: torch.Tensor) -> torch.Tensor:
        """1 / (lambda_m + mu) on A's range, 0 on its null space ([R, M])."""
        return torch.where(on_range, 1.0 / (eigenvalues + mu).clamp_min(1e-300), 0.0)

    mu = torch.zeros_like(eigenvalues[..., :1])  # [R, 1]; mu = 0 already meets the budget where p(0) <= P_t
    for _ in range(NEWTON_STEPS):
        d = inverse(mu)
        power = (weights * d.square()).sum(-1, keepdim=True)  # p(mu)
        slope = 2.0 * (weights * d.pow(3)).sum(-1, keepdim=True)  # -p'(mu)
        # psi = p^(-1/2), psi' = -p' / (2 p^(3/2)):  mu <- mu + (P_t^(-1/2) - psi) / psi'
        step = (pt_w**-0.5 - power.rsqrt()) * 2.0 * power.pow(1.5) / slope.clamp_min(1e-300)
        mu = torch.where(power > pt_w, mu + step, mu)
    # (A + mu I)^+ on A's range only, as `weights` counts it: B has no part in A's null space (a user whose
    # column carries no power has u_k = 0, so neither A nor B sees h_k), and dividing by a clamped zero
    # eigenvalue there would blow up F, whose rescaling below would then send it to zero.
    F_new = V @ (inverse(mu).to(V.dtype).unsqueeze(-1) * VB)
    excess = (F_new.abs().square().sum((-2, -1)) / pt_w).clamp_min(1.0)
    F_new = F_new / excess.sqrt()[..., None, None]  # Newton stops a hair left of the root: exactly P_t
    return F_new.to(out_dtype)


def wmmse(h: torch.Tensor, F: torch.Tensor, pt_w: float, noise_w: float, steps: int) -> torch.Tensor:
    """`steps` WMMSE updates from F."""
    for _ in range(steps):
        F = wmmse_step(h, F, pt_w, noise_w)
    return F
