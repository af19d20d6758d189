r"""The spectral closed form for the RIS phases (manifold's restart 0 and every learner's `start=spectral`):
RIS by RIS, the principal eigenvector of the homogenised total channel gain

    sum_k ||h_k||^2 = z^H Psi z + 2 Re(b^H z) + const,   h = c + (D ⊙ theta_i) U   (`system_model.ris_linear_form`)
    Psi = (D^H D) ⊙ conj(U U^H),   b_n = sum_k conj(D_kn) (c U^H)_kn,   P = [[Psi, b], [b^H, 0]]

the rank-one counterpart of Wu & Zhang's SDR, exact for one user up to the relaxation gap.
"""

from __future__ import annotations

import torch

from ristool.channels.channel_set import Channels
from ristool.system_model import ris_linear_form


def spectral_phases(channels: Channels, thetas: list[torch.Tensor]) -> list[torch.Tensor]:
    """Phases maximising the total channel gain of each RIS in turn (the others as they stand); [R, N_i] each."""
    thetas = list(thetas)
    for i in range(len(thetas)):
        c, D, U = ris_linear_form(channels.W, channels.H, channels.G, thetas, i)
        work = torch.complex128
        c, D, U = c.to(work), D.to(work), U.to(work)
        psi = (D.mH @ D) * (U @ U.mH).conj()  # [R, N, N]
        b = (D.conj() * (c @ U.mH)).sum(-2)  # [R, N]
        R, N = b.shape
        P = torch.zeros((R, N + 1, N + 1), dtype=work, device=b.device)
        P[:, :N, :N], P[:, :N, N], P[:, N, :N] = psi, b, b.conj()
        scale = P.abs().amax((-2, -1), keepdim=True).clamp_min(1e-300)
        vector = torch.linalg.eigh(P / scale).eigenvectors[..., -1]  # principal eigenvector [R, N + 1]
        ratio = vector[:, :N] * vector[:, N:].conj()
        phases = torch.where(ratio.abs() > 0, ratio / ratio.abs().clamp_min(1e-300), torch.ones_like(ratio))
        thetas[i] = phases.to(thetas[i].dtype)
    return thetas
