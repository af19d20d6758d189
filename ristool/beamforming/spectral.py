r"""The total channel gain as a quadratic in one RIS's phases, and the spectral closed form for the phases
(manifold's restart 0 and every learner's `start=spectral`): RIS by RIS, the principal eigenvector of the
homogenised total channel gain

    sum_k ||h_k||^2 = z^H Psi z + 2 Re(b^H z) + ||c||^2,   h = c + (D ⊙ z) U   (`system_model.ris_linear_form`)
    Psi = (D^H D) ⊙ conj(U U^H),   b_n = sum_k conj(D_kn) (c U^H)_kn,   P = [[Psi, b], [b^H, 0]]

(`total_gain_quadratic`, `homogenised_quadratic`), the rank-one counterpart of Wu & Zhang's SDR (`method=ao` relaxes
the same P), exact for one user up to the relaxation gap.

P is never formed for the spectral start: Psi = Y Y^H with Y [N, K M], Y_n,(k,j) = conj(D_kn U_nj), so P has rank at
most K M + 2 and its range lies in the span of [[Y, b, 0], [0, 0, 1]] ([N + 1, K M + 2]). With Q an orthonormal basis
of that span, P's principal eigenvector is Q y, y the principal eigenvector of the small Q^H P Q
(`principal_homogenised_vector`): O(N (K M)^2) work and O(N K M) memory instead of a dense (N + 1)^2 eigh.
"""

from __future__ import annotations

import torch

from ristool.channels.channel_set import Channels
from ristool.system_model import ris_linear_form


def total_gain_quadratic(c: torch.Tensor, D: torch.Tensor, U: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(Psi [..., N, N], b [..., N]) with sum_k ||h_k||^2 = z^H Psi z + 2 Re(b^H z) + ||c||^2, h = c + (D ⊙ z) U:

        Psi = (D^H D) ⊙ conj(U U^H),   b_n = sum_k conj(D_kn) (c U^H)_kn

    c [..., K, M], D [..., K, N], U [..., N, M] (`ris_linear_form`); Psi is Hermitian positive semidefinite."""
    Psi = (D.mH @ D) * (U @ U.mH).conj()
    b = (D.conj() * (c @ U.mH)).sum(-2)
    return Psi, b


def homogenised_quadratic(Psi: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """P [..., N + 1, N + 1] = [[Psi, b], [b^H, 0]]: with v = [z; 1], v^H P v = z^H Psi z + 2 Re(b^H z), so that
    maximising over |z_n| = 1 becomes max v^H P v over |v_n| = 1 (z = v_(1..N) conj(v_(N+1)))."""
    N = b.shape[-1]
    P = torch.zeros((*b.shape[:-1], N + 1, N + 1), dtype=b.dtype, device=b.device)
    P[..., :N, :N], P[..., :N, N], P[..., N, :N] = Psi, b, b.conj()
    return P


def principal_homogenised_vector(c: torch.Tensor, D: torch.Tensor, U: torch.Tensor) -> torch.Tensor:
    """The principal eigenvector v [..., N + 1] of P = `homogenised_quadratic(*total_gain_quadratic(c, D, U))`,
    found in the span of P's range, [[Y, b, 0], [0, 0, 1]] with Psi = Y Y^H, without forming P.

    c [..., K, M], D [..., K, N], U [..., N, M]; any precision (the caller's). v is defined up to a unit factor.
    Where the span is the whole space (K M + 2 >= N + 1), the dense P's eigh is the cheaper way to the same vector."""
    K, N = D.shape[-2:]
    if K * U.shape[-1] + 2 >= N + 1:
        P = homogenised_quadratic(*total_gain_quadratic(c, D, U))
        scale = P.abs().amax((-2, -1), keepdim=True).clamp_min(1e-300)
        return torch.linalg.eigh(P / scale).eigenvectors[..., -1]
    Y = (D.conj().unsqueeze(-1) * U.conj().unsqueeze(-3)).transpose(-3, -2).flatten(-2)  # [..., N, K M]
    b = (D.conj() * (c @ U.mH)).sum(-2)  # [..., N]
    batch = b.shape[:-1]
    basis = torch.zeros((*batch, N + 1, Y.shape[-1] + 2), dtype=b.dtype, device=b.device)
    basis[..., :N, :-2], basis[..., :N, -2], basis[..., N, -1] = Y, b, 1.0
    Q = torch.linalg.qr(basis).Q  # [..., N + 1, r], orthonormal, r = min(N + 1, K M + 2)
    z, t = Q[..., :N, :], Q[..., N:, :]  # the columns as [z; t]
    PQ_top = Y @ (Y.mH @ z) + b.unsqueeze(-1) * t  # [..., N, r]: Psi z + b t
    PQ_bottom = b.conj().unsqueeze(-2) @ z  # [..., 1, r]: b^H z
    S = z.mH @ PQ_top + t.mH @ PQ_bottom  # Q^H P Q [..., r, r]
    S = (S + S.mH) / 2
    scale = S.abs().amax((-2, -1), keepdim=True).clamp_min(1e-300)
    y = torch.linalg.eigh(S / scale).eigenvectors[..., -1]  # [..., r]
    return (Q @ y.unsqueeze(-1)).squeeze(-1)


def spectral_phases(channels: Channels, thetas: list[torch.Tensor]) -> list[torch.Tensor]:
    """Phases maximising the total channel gain of each RIS in turn (the others as they stand); [R, N_i] each."""
    thetas = list(thetas)
    for i in range(len(thetas)):
        c, D, U = ris_linear_form(channels.W, channels.H, channels.G, thetas, i)
        work = torch.complex128
        vector = principal_homogenised_vector(c.to(work), D.to(work), U.to(work))  # [R, N + 1]
        N = vector.shape[-1] - 1
        ratio = vector[:, :N] * vector[:, N:].conj()
        phases = torch.where(ratio.abs() > 0, ratio / ratio.abs().clamp_min(1e-300), torch.ones_like(ratio))
        thetas[i] = phases.to(thetas[i].dtype)
    return thetas
