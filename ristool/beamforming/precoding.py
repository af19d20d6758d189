r"""Linear precoders shared by the back ends: zero forcing with water-filling or equal power, regularised ZF.

For effective channels h [R, K, M] (K <= M for ZF):

    ZF directions   V = h^H (h h^H)^{-1},  u_k = v_k / ||v_k||,  so that h_j u_k = delta_jk / ||v_k||
    per-user gain   g_k = 1 / ||v_k||^2 = 1 / [(h h^H)^{-1}]_kk
    powers          p_k = max(mu - sigma^2 / g_k, 0) with sum_k p_k = P_t   (water-filling), or p_k = P_t / K
    precoder        F = [sqrt(p_1) u_1, ..., sqrt(p_K) u_K],  tr(F F^H) = sum_k p_k = P_t

Water-filling maximises sum_k log2(1 + p_k g_k / sigma^2), the sum rate of ZF's interference-free users.
Regularised ZF: F = c h^H (h h^H + (K sigma^2 / P_t) I)^{-1}, c scaling tr(F F^H) to P_t.
Channels are normalised by their RMS before the solves so that complex64 keeps its precision at THz path gains.
"""

from __future__ import annotations

import torch

from ristool.errors import RistoolError
from ristool.system_model import sum_rate

INSEPARABLE = (
    "zero forcing: the users' channels cannot be separated (rank-deficient or underflowed; at very long "
    "distances or losses try precision=complex128)"
)


def _rms(h: torch.Tensor) -> torch.Tensor:
    """[R, 1, 1] root-mean-square entry of each realization's channel."""
    return h.abs().square().mean((-2, -1), keepdim=True).sqrt().clamp_min(torch.finfo(h.real.dtype).tiny)


def zf_directions(h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Unit-norm ZF directions U [R, M, K] and the gains g [R, K] = |h_k u_k|^2."""
    R, K, M = h.shape
    if K > M:
        raise RistoolError(f"users: zero forcing needs K <= M, got K={K} users and M={M} antennas")
    scale = _rms(h)
    hn = h / scale
    gram = hn @ hn.mH  # [R, K, K]
    inseparable = RistoolError(INSEPARABLE)
    try:
        V = torch.linalg.solve(gram, hn).mH  # [R, M, K] = hn^H (hn hn^H)^{-1}
    except torch.linalg.LinAlgError:
        raise inseparable from None
    norms = torch.linalg.vector_norm(V, dim=-2)  # [R, K]
    U = V / norms.unsqueeze(-2)
    gains = (scale[..., 0] / norms).square()  # [R, K], real
    if not bool((torch.isfinite(gains) & (gains > 0)).all()):  # an underflowed channel solves without error
        raise inseparable
    return U, gains


def waterfilling(gains: torch.Tensor, pt_w: float, noise_w: float) -> torch.Tensor:
    """Powers p [R, K] >= 0, sum p = P_t, maximising sum_k log2(1 + p_k g_k / sigma^2); batched, exact."""
    floors = noise_w / gains  # sigma^2 / g_k: the "water floor" of each user
    sorted_floors = torch.sort(floors, dim=-1).values
    K = gains.shape[-1]
    counts = torch.arange(1, K + 1, device=gains.device, dtype=gains.dtype)
    levels = (pt_w + torch.cumsum(sorted_floors, dim=-1)) / counts  # water level mu_n if n users are active
    active = (levels > sorted_floors).to(gains.dtype)
    n_active = active.sum(-1, keepdim=True).clamp_min(1).long()  # the floors are sorted: active users form a prefix
    mu = torch.gather(levels, -1, n_active - 1)
    return (mu - floors).clamp_min(0.0)


def equal_power(gains: torch.Tensor, pt_w: float) -> torch.Tensor:
    K = gains.shape[-1]
    return torch.full_like(gains, pt_w / K)


def zf_precoder(h: torch.Tensor, pt_w: float, noise_w: float, power_allocation: str = "waterfilling") -> torch.Tensor:
    """F [R, M, K]: ZF directions scaled by the chosen power allocation; tr(F F^H) = P_t."""
    U, gains = zf_directions(h)
    if power_allocation == "waterfilling":
        powers = waterfilling(gains, pt_w, noise_w)
    else:
        powers = equal_power(gains, pt_w)
    return U * powers.sqrt().to(U.dtype).unsqueeze(-2)


def rzf_precoder(h: torch.Tensor, pt_w: float, noise_w: float) -> torch.Tensor:
    """Regularised ZF (MMSE) F [R, M, K] with tr(F F^H) = P_t; works for any K."""
    R, K, M = h.shape
    scale = _rms(h)
    hn = h / scale
    alpha = (K * noise_w / pt_w) / scale.square()  # [R, 1, 1]
    eye = torch.eye(K, dtype=h.dtype, device=h.device)
    F = torch.linalg.solve(hn @ hn.mH + alpha.to(h.dtype) * eye, hn).mH
    power = F.abs().square().sum((-2, -1), keepdim=True)
    return F * (pt_w / power).sqrt().to(F.dtype)


def closed_form_precoder(h: torch.Tensor, pt_w: float, noise_w: float) -> torch.Tensor:
    """ZF with water-filling when K <= M, regularised ZF otherwise: F [R, M, K]."""
    K, M = h.shape[-2:]
    return zf_precoder(h, pt_w, noise_w) if K <= M else rzf_precoder(h, pt_w, noise_w)


def keep_better_precoder(h: torch.Tensor, F: torch.Tensor, pt_w: float, noise_w: float) -> torch.Tensor:
    """Per realization, F or a fresh `closed_form_precoder` on h [R, K, M], whichever gives the higher sum rate:
    the refit every back end makes after its phases move, so that no result is below its own closed form."""
    fresh = closed_form_precoder(h, pt_w, noise_w)
    better = sum_rate(h, fresh, noise_w) > sum_rate(h, F, noise_w)
    return torch.where(better[:, None, None], fresh, F)


def best_closed_form_precoder(h: torch.Tensor, pt_w: float, noise_w: float) -> torch.Tensor:
    """F [R, M, K] for h [R, K, M]: per realization the better (by sum rate) of RZF and `closed_form_precoder`
    (ZF water-filling for K <= M): the precoder a phase candidate is scored with."""
    return keep_better_precoder(h, rzf_precoder(h, pt_w, noise_w), pt_w, noise_w)
