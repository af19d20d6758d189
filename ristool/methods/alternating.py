r"""`method=ao`: alternating optimisation after Wu & Zhang, "Intelligent Reflecting Surface Enhanced Wireless
Network via Joint Active and Passive Beamforming", IEEE TWC 2019. Single hop only.

With h = c + (d ⊙ theta) U = c + theta^T Q_k for user k (Q_k = diag(D_k) H_1 [N, M], c = W):

K = 1 (their single-user problem, exactly). With MRT f = sqrt(P_t) h^H / ||h||, maximise ||c + theta^T Q||^2:
    ||c + z^T Q||^2 = z^H Psi z + 2 Re(b^H z) + ||c||^2,  Psi = conj(Q) Q^T,  b = conj(Q c^H)
    homogenised with v = [z; t] and relaxed (`sdr.solve_sdr`); the relaxation gives the upper bound
    log2(1 + P_t (value + ||c||^2) / sigma^2), reported as `sdr_bound_bps_hz`; Gaussian randomisation picks
    theta, then closed-form phases theta_n = exp(j(arg(c f) - arg((Q f)_n))) alternate with MRT until the rate
    stops rising.

K > 1 (a sum-rate adaptation: their multi-user problem is power minimisation). With the WMMSE receivers u_k and
weights w_k of the current F fixed, the weighted MSE is a convex quadratic in theta,
    sum_k w_k (|u_k|^2 sum_j |a_kj + q_kj^T z|^2 - 2 Re(u_k (a_kk + q_kk^T z))),  a_kj = c_k f_j, q_kj = Q_k f_j
    minimised over |z_n| = 1 by the same SDR and randomisation; the candidate (or the current theta) with the
    highest sum rate for that F is kept, then F takes `wmmse_steps` WMMSE updates. Each half-step never lowers
    the sum rate. `sdr_bound_bps_hz` is NaN for K > 1 (the relaxation bounds the surrogate, not the sum rate).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from tqdm import tqdm

from ristool.config.schema import AoConfig
from ristool.errors import RistoolError
from ristool.methods.base import Solution, register
from ristool.methods.precoding import rzf_precoder, zf_precoder
from ristool.methods.random_phase import random_phases
from ristool.methods.sdr import gaussian_randomization, solve_sdr
from ristool.methods.wmmse import wmmse
from ristool.system_model import Channels, sum_rate


def _homogenise(Psi: np.ndarray, b: np.ndarray) -> np.ndarray:
    n = Psi.shape[0]
    P = np.zeros((n + 1, n + 1), dtype=complex)
    P[:n, :n], P[:n, n], P[n, :n] = Psi, b, b.conj()
    return P


def _single_user(
    c: np.ndarray, Q: np.ndarray, pt_w: float, noise_w: float, cfg: AoConfig, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, float, list[float]]:
    """K = 1: returns (theta [N], f [M], bound, history list)."""
    Psi = Q.conj() @ Q.T
    b = (Q @ c.conj()).conj()
    V, value = solve_sdr(_homogenise(Psi, b), cfg.sdr_eps)
    bound = math.log2(1 + pt_w * (value + float(np.vdot(c, c).real)) / noise_w)
    candidates = gaussian_randomization(V, cfg.randomizations, rng)
    gains = np.linalg.norm(c[None, :] + candidates @ Q, axis=-1)
    theta = candidates[int(np.argmax(gains))]

    def rate(h: np.ndarray) -> float:
        return math.log2(1 + pt_w * float(np.vdot(h, h).real) / noise_w)

    h = c + theta @ Q
    history = [rate(h)]
    for _ in range(cfg.refinements):
        f = math.sqrt(pt_w) * h.conj() / np.linalg.norm(h)
        theta_new = np.exp(1j * (np.angle(c @ f) - np.angle(Q @ f)))
        h_new = c + theta_new @ Q
        if rate(h_new) <= history[-1] * (1 + cfg.tolerance):
            if rate(h_new) > history[-1]:
                theta, h = theta_new, h_new
                history.append(rate(h))
            break
        theta, h = theta_new, h_new
        history.append(rate(h))
    f = math.sqrt(pt_w) * h.conj() / np.linalg.norm(h)
    return theta, f[:, None], bound, history


def _rates(
    c: torch.Tensor, D: torch.Tensor, U: torch.Tensor, thetas: torch.Tensor, F: torch.Tensor, noise_w: float
) -> torch.Tensor:
    """Sum rates [S] of phase candidates thetas [S, N] for one realization (c [K, M], D [K, N], U [N, M])."""
    h = c[None] + (D[None] * thetas[:, None, :]) @ U[None]
    return sum_rate(h, F[None].expand(thetas.shape[0], -1, -1), noise_w)


def _multi_user(
    c: torch.Tensor,
    D: torch.Tensor,
    U: torch.Tensor,
    theta: torch.Tensor,
    pt_w: float,
    noise_w: float,
    cfg: AoConfig,
    rng: np.random.Generator,
) -> tuple[torch.Tensor, torch.Tensor, list[float]]:
    """K > 1, on torch complex128 tensors of one realization: returns (theta [N], F [M, K], history)."""
    h = c + (D * theta) @ U
    F = wmmse(h[None], rzf_precoder(h[None], pt_w, noise_w), pt_w, noise_w, cfg.wmmse_steps)[0]
    history = [float(sum_rate(h[None], F[None], noise_w))]
    for _ in range(cfg.max_iterations):
        gains = h @ F
        signal = torch.diagonal(gains)
        total = gains.abs().square().sum(-1) + noise_w
        u = signal.conj() / total
        w = 1.0 / (1.0 - signal.abs().square() / total).clamp_min(1e-12)
        alpha = w * u.abs().square()
        q = D[:, None, :] * (U @ F).T[None, :, :]  # q[k, j, n] = D_kn (U f_j)_n
        a = c @ F  # a[k, j] = c_k f_j
        Psi = torch.einsum("k,kjn,kjm->nm", alpha, q.conj(), q)
        beta = torch.einsum("k,kj,kjn->n", alpha, a.conj(), q) - torch.einsum("k,k,kkn->n", w, u, q)
        P = -_homogenise(Psi.resolve_conj().numpy(), beta.conj().resolve_conj().numpy())
        V, _ = solve_sdr(P, cfg.surrogate_eps, cfg.surrogate_max_iters)
        candidates = torch.as_tensor(gaussian_randomization(V, cfg.randomizations, rng))
        candidates = torch.cat([theta[None], candidates])  # keeping the current phases: never worse
        theta = candidates[int(torch.argmax(_rates(c, D, U, candidates, F, noise_w)))]
        h = c + (D * theta) @ U
        F = wmmse(h[None], F[None], pt_w, noise_w, cfg.wmmse_steps)[0]
        history.append(float(sum_rate(h[None], F[None], noise_w)))
        if history[-1] - history[-2] < cfg.tolerance * abs(history[-2]):
            break
    K, M = h.shape
    if K <= M:
        F_zf = zf_precoder(h[None], pt_w, noise_w)[0]
        if float(sum_rate(h[None], F_zf[None], noise_w)) > history[-1]:
            F = F_zf
            history[-1] = float(sum_rate(h[None], F[None], noise_w))
    return theta, F, history


@register("ao")
def solve_ao(cfg: AoConfig, channels: Channels, generator: torch.Generator) -> Solution:
    if channels.hop != 1:
        raise RistoolError(
            f"method=ao: Wu & Zhang's alternating optimisation is single-hop, got hop={channels.hop}; "
            "use method=manifold for a chain of RISs"
        )
    if channels.G[0] is None:
        raise RistoolError("method=ao: RIS 1 reaches no user (G1 is absent), so there is nothing to optimise")
    R, K, M = channels.shape
    rng = np.random.default_rng(int(torch.randint(0, 2**31 - 1, (1,), generator=generator)))
    start = random_phases(R, [channels.H[0].shape[1]], generator, channels.W)[0]
    dtype, device = channels.W.dtype, channels.W.device
    W, G, H = (x.to(torch.complex128).cpu() for x in (channels.W, channels.G[0], channels.H[0]))
    thetas: list[torch.Tensor] = []
    precoders: list[torch.Tensor] = []
    bounds: list[float] = []
    histories: list[list[float]] = []
    for r in tqdm(range(R), desc="ao", unit="realization", leave=False, disable=None if R >= 4 else True):
        if K == 1:
            Q = (G[r, 0][:, None] * H[r]).numpy()
            phases, f, bound, history = _single_user(W[r, 0].numpy(), Q, channels.pt_w, channels.noise_w, cfg, rng)
            thetas.append(torch.as_tensor(phases))
            precoders.append(torch.as_tensor(f))
            bounds.append(bound)
        else:
            theta, F, history = _multi_user(
                W[r], G[r], H[r], start[r].to(torch.complex128).cpu(), channels.pt_w, channels.noise_w, cfg, rng
            )
            thetas.append(theta)
            precoders.append(F)
            bounds.append(float("nan"))
        histories.append(history)
    length = max(len(h) for h in histories)
    trace = torch.tensor([h + [h[-1]] * (length - len(h)) for h in histories], dtype=torch.float64)
    return Solution(
        F=torch.stack(precoders).to(device=device, dtype=dtype),
        thetas=[torch.stack(thetas).to(device=device, dtype=dtype)],
        history=trace,
        extras={
            "sdr_bound_bps_hz": np.asarray(bounds),
            "iterations": np.asarray([len(h) - 1 for h in histories], dtype=float),
        },
    )
