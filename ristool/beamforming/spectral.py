r"""The total channel gain as a quadratic in one RIS's phases, and the spectral closed form for the phases
(manifold's restart 0 and every learner's `start=spectral`): RIS by RIS, the principal eigenvector of the
homogenised total channel gain

    sum_k ||h_k||^2 = z^H Psi z + 2 Re(b^H z) + ||c||^2,   h = c + (D ⊙ z) U   (`system_model.ris_linear_form`)
    Psi = (D^H D) ⊙ conj(U U^H),   b_n = sum_k conj(D_kn) (c U^H)_kn,   P = [[Psi, b], [b^H, 0]]

(`total_gain_quadratic`, `homogenised_quadratic`), the rank-one counterpart of Wu & Zhang's SDR (`method=ao` relaxes
the same P), exact for one user up to the relaxation gap.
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


def spectral_phases(channels: Channels, thetas: list[torch.Tensor]) -> list[torch.Tensor]:
    """Phases maximising the total channel gain of each RIS in turn (the others as they stand); [R, N_i] each."""
    thetas = list(thetas)
    for i in range(len(thetas)):
        c, D, U = ris_linear_form(channels.W, channels.H, channels.G, thetas, i)
        work = torch.complex128
        P = homogenised_quadratic(*total_gain_quadratic(c.to(work), D.to(work), U.to(work)))  # [R, N + 1, N + 1]
        N = P.shape[-1] - 1
        scale = P.abs().amax((-2, -1), keepdim=True).clamp_min(1e-300)
        vector = torch.linalg.eigh(P / scale).eigenvectors[..., -1]  # principal eigenvector [R, N + 1]
        ratio = vector[:, :N] * vector[:, N:].conj()
        phases = torch.where(ratio.abs() > 0, ratio / ratio.abs().clamp_min(1e-300), torch.ones_like(ratio))
        thetas[i] = phases.to(thetas[i].dtype)
    return thetas
