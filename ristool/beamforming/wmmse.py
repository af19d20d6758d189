r"""The WMMSE precoder of Shi et al., "An Iteratively Weighted MMSE Approach to Distributed Sum-Utility
Maximization for a MIMO Interfering Broadcast Channel", IEEE TSP 2011, for single-antenna users, batched.

For effective channels h [R, K, M] and precoder F [R, M, K] one step is

    T_k = sum_j |h_k f_j|^2 + sigma^2,   u_k = (h_k f_k)^* / T_k,   w_k = 1 / (1 - |h_k f_k|^2 / T_k) = 1 + rho_k
    A = sum_k w_k |u_k|^2 h_k^H h_k  [M, M],   B = [w_1 u_1^* h_1^H, ..., w_K u_K^* h_K^H]  [M, K]
    F = (A + mu I)^{-1} B,   mu >= 0 the smallest with tr(F F^H) <= P_t (bisection on A's eigenvalues)

Each step never lowers the sum rate (block coordinate descent on the weighted MSE), and tr(F F^H) <= P_t.
The solves run in complex128 on channels normalised by their RMS, whatever the caller's precision.
"""

from __future__ import annotations

import torch

BISECTION_STEPS = 60


def _normalise(h: torch.Tensor, noise_w: float) -> tuple[torch.Tensor, torch.Tensor]:
    scale = h.abs().square().mean((-2, -1), keepdim=True).sqrt().clamp_min(1e-300)
    return h / scale, noise_w / scale.square()[..., 0]  # [R, K, M], [R, 1]


def mmse_receivers(
    h: torch.Tensor, F: torch.Tensor, noise_w: float | torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """The MMSE receivers u_k = (h_k f_k)^* / T_k and weights w_k = 1 / (1 - |h_k f_k|^2 / T_k), [..., K], of
    precoder F [..., M, K] on channels h [..., K, M] (T_k = sum_j |h_k f_j|^2 + sigma^2)."""
    gains = h @ F  # [..., K, K]
    signal = torch.diagonal(gains, dim1=-2, dim2=-1)
    total = gains.abs().square().sum(-1) + noise_w  # T_k
    u = signal.conj() / total
    w = 1.0 / (1.0 - signal.abs().square() / total).clamp_min(1e-12)
    return u, w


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
    weights = (V.mH @ B).abs().square().sum(-1)  # [R, M]: ||(V^H B)_m||^2
    tiny = 1e-12 * eigenvalues.amax(-1, keepdim=True).clamp_min(1e-300)
    weights = torch.where(eigenvalues > tiny, weights, torch.zeros_like(weights))  # B has no null-space part

    def power(mu: torch.Tensor) -> torch.Tensor:
        return (weights / (eigenvalues + mu).clamp_min(1e-300).square()).sum(-1, keepdim=True)

    zero = torch.zeros_like(eigenvalues[..., :1])
    low, high = zero.clone(), (weights.sum(-1, keepdim=True) / pt_w).sqrt()
    interior = power(torch.maximum(zero, tiny)) <= pt_w  # mu = 0 already meets the budget
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (low + high)
        too_much = power(mid) > pt_w
        low = torch.where(too_much, mid, low)
        high = torch.where(too_much, high, mid)
    mu = torch.where(interior, zero, high)
    # (A + mu I)^+ on A's range only, as `power` counts it: B has no part in A's null space (a user whose
    # column carries no power has u_k = 0, so neither A nor B sees h_k), and dividing by a clamped zero
    # eigenvalue there would blow up F, whose rescaling below would then send it to zero.
    inverse_eigenvalues = torch.where(
        eigenvalues > tiny, 1.0 / (eigenvalues + mu).clamp_min(1e-300), torch.zeros_like(eigenvalues)
    )
    inverse = V @ torch.diag_embed(inverse_eigenvalues.to(V.dtype)) @ V.mH
    F_new = inverse @ B
    excess = (F_new.abs().square().sum((-2, -1)) / pt_w).clamp_min(1.0)
    F_new = F_new / excess.sqrt()[..., None, None]  # bisection tolerance: never above P_t
    return F_new.to(out_dtype)


def wmmse(h: torch.Tensor, F: torch.Tensor, pt_w: float, noise_w: float, steps: int) -> torch.Tensor:
    """`steps` WMMSE updates from F."""
    for _ in range(steps):
        F = wmmse_step(h, F, pt_w, noise_w)
    return F
