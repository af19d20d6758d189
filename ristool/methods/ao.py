r"""`method=ao`: alternating optimisation after Wu & Zhang, "Intelligent Reflecting Surface Enhanced Wireless
Network via Joint Active and Passive Beamforming", IEEE TWC 2019. Single hop only.

With h = c + (D ⊙ theta) U (`system_model.affine_channel`; c = W [K, M], D = G_1 [K, N], U = H_1 [N, M]), i.e.
h_k = c_k + theta^T Q_k for user k with Q_k = diag(D_k) U [N, M]:

K = 1 (their single-user problem, exactly). With MRT f = sqrt(P_t) h^H / ||h||, maximise ||c + theta^T Q||^2:
    ||c + z^T Q||^2 = z^H Psi z + 2 Re(b^H z) + ||c||^2,  Psi = conj(Q) Q^T,  b = conj(Q c^H)
    (`beamforming.spectral.total_gain_quadratic`, which writes them as Psi = (D^H D) ⊙ conj(U U^H),
    b_n = sum_k conj(D_kn) (c U^H)_kn), homogenised with v = [z; t] (`homogenised_quadratic`) and relaxed
    (`sdr.solve_sdr`); the relaxation gives the upper bound log2(1 + P_t (value + ||c||^2) / sigma^2), reported
    as `sdr_bound_bps_hz`; Gaussian randomisation picks theta, then closed-form phases
    theta_n = exp(j(arg(c f) - arg((Q f)_n))) (`aligned_phases`) alternate with MRT until the rate stops rising.

K > 1 (a sum-rate adaptation: their multi-user problem is power minimisation), in two stages.

1. Start: the SDR of the total channel gain sum_k ||h_k||^2 = z^H Psi z + 2 Re(b^H z) + sum_k ||c_k||^2 (the
   single-user problem summed over users, `total_gain_quadratic`), with Gaussian randomisation; every candidate (and
   the phases `method=random` draws) is scored by its true sum rate with a closed-form precoder (the better of
   RZF and ZF water-filling), and the best is the start.
2. Alternations (block coordinate descent on the weighted MSE of Shi et al.). With the WMMSE receivers u_k and
   weights w_k of the current F fixed, the weighted MSE is a convex quadratic in theta,
       sum_k w_k (|u_k|^2 sum_j |a_kj + q_kj^T z|^2 - 2 Re(u_k (a_kk + q_kk^T z))) + const
         = z^H Psi z + 2 Re(beta^H z) + const,    a_kj = c_k f_j, q_kj = Q_k f_j  (`weighted_mse_quadratic`),
   and each phase has the closed-form minimiser theta_n = -(s_n + beta_n) / |s_n + beta_n|,
   s_n = sum_(m != n) Psi_nm theta_m (`elementwise_phases`, Wu & Zhang's element-wise update). Then F takes
   `wmmse_steps` WMMSE updates. Each half-step never lowers the sum rate; the alternations stop after
   `max_iterations` or when one raises the sum rate by less than `tolerance` (relative).

Why not the SDR in every alternation (measured, docs/model.md): with F fixed the current phases already come
within 0.1% of the weighted-MSE relaxation's value, while randomised candidates from the (non-tight, rank-one
share about 0.6-0.7) relaxation are 1-2% worse; none of 100 raised the sum rate, so the phase step never moved.
The climb needs many cheap alternations, which the element-wise update gives. `sdr_bound_bps_hz` is NaN for
K > 1 (no relaxation bounds the sum rate).

Everything runs on torch complex128 tensors, on the CPU. numpy only where the work needs it: the SDR and its
Gaussian randomisation (`sdr.py`: cvxpy and SCS, with a np.random.Generator per realization from its own
stream), and the loop of the element-wise update (`_elementwise_sweeps_numpy`): a sequential pass over N scalars, where
one numpy operation costs about a tenth of a torch operation's dispatch (1.7 us against 9-25 us an element).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from tqdm import tqdm

from ristool.beamforming.precoding import best_closed_form_precoder, keep_better_precoder, rzf_precoder
from ristool.beamforming.spectral import homogenised_quadratic, total_gain_quadratic
from ristool.beamforming.wmmse import mmse_receivers, wmmse
from ristool.channels.channel_set import Channels
from ristool.config.schema import AoConfig
from ristool.errors import RistoolError
from ristool.methods.base import Solution, realization_generators
from ristool.methods.random import random_phases
from ristool.methods.sdr import MAX_ITERS, gaussian_randomization, solve_sdr
from ristool.system_model import affine_channel, sum_rate


def total_gain_sdr(
    c: torch.Tensor,
    D: torch.Tensor,
    U: torch.Tensor,
    eps: float,
    max_iters: int,
    draws: int,
    rng: np.random.Generator,
) -> tuple[torch.Tensor, float]:
    """(candidates [draws + 1, N], value): Gaussian randomisation of the SDR of max sum_k ||h_k||^2 over |z_n| = 1,
    h = c + (D ⊙ z) U (c [K, M], D [K, N], U [N, M]), and the relaxation's value, an upper bound on the largest
    z^H Psi z + 2 Re(b^H z) (`total_gain_quadratic`; add ||c||^2 for the gain itself)."""
    V, value = solve_sdr(homogenised_quadratic(*total_gain_quadratic(c, D, U)), eps, max_iters)
    return gaussian_randomization(V, draws, rng), value


def _mrt(h: torch.Tensor, pt_w: float) -> torch.Tensor:
    """MRT f [M, 1] = sqrt(P_t) h^H / ||h|| for the one user h [1, M]."""
    return math.sqrt(pt_w) * h.mH / torch.linalg.vector_norm(h)


def _mrt_rate(h: torch.Tensor, pt_w: float, noise_w: float) -> float:
    """log2(1 + P_t ||h||^2 / sigma^2): the rate of the one user h [1, M] with MRT."""
    return math.log2(1 + pt_w * float(h.abs().square().sum()) / noise_w)


def aligned_phases(c: torch.Tensor, D: torch.Tensor, U: torch.Tensor, f: torch.Tensor) -> torch.Tensor:
    """theta [N], theta_n = exp(j(arg(c f) - arg((Q f)_n))) with (Q f)_n = D_n (U f)_n: every cascaded term of
    h f = c f + sum_n theta_n (Q f)_n in phase with the direct one (c [1, M], D [1, N], U [N, M], f [M, 1])."""
    return torch.exp(1j * ((c @ f).angle() - (D * (U @ f).mT).angle()))[0]


def _single_user(
    c: torch.Tensor,
    D: torch.Tensor,
    U: torch.Tensor,
    pt_w: float,
    noise_w: float,
    cfg: AoConfig,
    rng: np.random.Generator,
) -> tuple[torch.Tensor, torch.Tensor, float, list[float]]:
    """K = 1, on torch complex128 tensors of one realization (c [1, M], D [1, N], U [N, M]): returns
    (theta [N], f [M, 1], bound, history list)."""
    candidates, value = total_gain_sdr(c, D, U, cfg.sdr_eps, MAX_ITERS, cfg.randomizations, rng)
    bound = math.log2(1 + pt_w * (value + float(c.abs().square().sum())) / noise_w)
    gains = affine_channel(c, D, U, candidates).abs().square().sum((-2, -1))
    theta = candidates[int(torch.argmax(gains))]
    h = affine_channel(c, D, U, theta)
    history = [_mrt_rate(h, pt_w, noise_w)]
    for _ in range(cfg.refinements):
        theta_new = aligned_phases(c, D, U, _mrt(h, pt_w))
        h_new = affine_channel(c, D, U, theta_new)
        rate = _mrt_rate(h_new, pt_w, noise_w)
        if rate <= history[-1] * (1 + cfg.tolerance):
            if rate > history[-1]:
                theta, h = theta_new, h_new
                history.append(rate)
            break
        theta, h = theta_new, h_new
        history.append(rate)
    return theta, _mrt(h, pt_w), bound, history


def sdr_start(
    c: torch.Tensor,
    D: torch.Tensor,
    U: torch.Tensor,
    start: torch.Tensor,
    pt_w: float,
    noise_w: float,
    cfg: AoConfig,
    rng: np.random.Generator,
) -> torch.Tensor:
    """Stage 1, the starting phases theta [N]: Gaussian randomisation of the total-gain SDR, with `start` (the
    phases `method=random` draws) as one more candidate, each scored by its sum rate with `best_closed_form_precoder`."""
    drawn, _ = total_gain_sdr(c, D, U, cfg.gain_sdr_eps, cfg.gain_sdr_max_iters, cfg.randomizations, rng)
    candidates = torch.cat([start[None], drawn])
    h = affine_channel(c, D, U, candidates)
    rates = sum_rate(h, best_closed_form_precoder(h, pt_w, noise_w), noise_w)
    return candidates[int(torch.argmax(rates))]


def weighted_mse_quadratic(
    c: torch.Tensor, D: torch.Tensor, U: torch.Tensor, h: torch.Tensor, F: torch.Tensor, noise_w: float
) -> tuple[torch.Tensor, torch.Tensor]:
    r"""(Psi [N, N], beta [N]): the weighted MSE at F [M, K] as z^H Psi z + 2 Re(beta^H z) + const in the phases.

    With T_k = sum_j |h_k f_j|^2 + sigma^2, u_k = (h_k f_k)^* / T_k, w_k = 1 / (1 - |h_k f_k|^2 / T_k) taken at the
    current h [K, M], alpha_k = w_k |u_k|^2, q_kj = D_k ⊙ (U f_j) [N], a_kj = c_k f_j:
        Psi = sum_kj alpha_k conj(q_kj) q_kj^T,   beta = sum_kj alpha_k a_kj conj(q_kj) - sum_k w_k conj(u_k q_kk)."""
    u, w = mmse_receivers(h, F, noise_w)
    alpha = w * u.abs().square()
    q = D[:, None, :] * (U @ F).T[None, :, :]  # q[k, j, n] = D_kn (U f_j)_n
    a = c @ F  # a[k, j] = c_k f_j
    X = (alpha.sqrt()[:, None, None] * q).reshape(-1, q.shape[-1])  # rows sqrt(alpha_k) q_kj^T: [K K, N]
    Psi = X.conj().T @ X
    beta = torch.einsum("k,kj,kjn->n", alpha, a, q.conj()) - torch.einsum("k,k,kkn->n", w, u.conj(), q.conj())
    return Psi, beta


def elementwise_phases(Psi: torch.Tensor, beta: torch.Tensor, theta: torch.Tensor, sweeps: int) -> torch.Tensor:
    """`sweeps` passes of theta_n <- -(s_n + beta_n) / |s_n + beta_n|, s_n = sum_(m != n) Psi_nm theta_m, n = 1..N:
    each exactly minimises z^H Psi z + 2 Re(beta^H z) over theta_n with the others fixed (never raises it).

    Psi [N, N], beta [N], theta [N] (complex128, CPU); the loop runs on numpy (`_elementwise_sweeps_numpy`)."""
    phases = _elementwise_sweeps_numpy(Psi.numpy(force=True), beta.numpy(force=True), theta.numpy(force=True), sweeps)
    return torch.from_numpy(phases)


def _elementwise_sweeps_numpy(Psi: np.ndarray, beta: np.ndarray, theta: np.ndarray, sweeps: int) -> np.ndarray:
    """`elementwise_phases` on numpy arrays, a deliberate boundary: the Gauss-Seidel pass is sequential, one complex
    scalar at a time, and numpy's scalar and length-N operations cost 1.5-1.7 us an element, torch's 9-25 us
    (measured at N = 16..128, one thread). s is kept up to date by rank-one column updates, O(N) an element."""
    theta = theta.copy()
    s = Psi @ theta - np.diag(Psi) * theta  # s_n for the current theta
    for _ in range(sweeps):
        for n in range(theta.shape[0]):
            x = s[n] + beta[n]
            if abs(x) == 0.0:
                continue
            new = -x / abs(x)
            step = new - theta[n]
            s += Psi[:, n] * step
            s[n] -= Psi[n, n] * step  # s_n excludes theta_n itself
            theta[n] = new
    return theta


def _multi_user(
    c: torch.Tensor,
    D: torch.Tensor,
    U: torch.Tensor,
    start: torch.Tensor,
    pt_w: float,
    noise_w: float,
    cfg: AoConfig,
    rng: np.random.Generator,
) -> tuple[torch.Tensor, torch.Tensor, list[float]]:
    """K > 1, on torch complex128 tensors of one realization: returns (theta [N], F [M, K], history), history[t]
    the sum rate after t alternations (t = 0: the SDR start with `wmmse_start_steps` WMMSE updates from RZF)."""
    theta = sdr_start(c, D, U, start, pt_w, noise_w, cfg, rng)
    h = affine_channel(c, D, U, theta)
    F = wmmse(h[None], rzf_precoder(h[None], pt_w, noise_w), pt_w, noise_w, cfg.wmmse_start_steps)[0]
    history = [float(sum_rate(h[None], F[None], noise_w))]
    for _ in range(cfg.max_iterations):
        Psi, beta = weighted_mse_quadratic(c, D, U, h, F, noise_w)
        theta_new = elementwise_phases(Psi, beta, theta, cfg.phase_sweeps)
        h_new = affine_channel(c, D, U, theta_new)
        F_new = wmmse(h_new[None], F[None], pt_w, noise_w, cfg.wmmse_steps)[0]
        rate = float(sum_rate(h_new[None], F_new[None], noise_w))
        if rate < history[-1]:  # only by rounding: both half-steps are monotone
            break
        theta, h, F = theta_new, h_new, F_new
        history.append(rate)
        if history[-1] - history[-2] < cfg.tolerance * abs(history[-2]):
            break
    F = keep_better_precoder(h[None], F[None], pt_w, noise_w)[0]
    history[-1] = float(sum_rate(h[None], F[None], noise_w))
    return theta, F, history


MAX_ELEMENTS = 256
"""The largest RIS `method=ao` takes: its SDR is an (N + 1) x (N + 1) semidefinite program, and cvxpy's SCS form of
it took 74 s and 17.6 GB for one realization at N = 256; at N = 512 it asks for 259 GiB."""


def solve_ao(cfg: AoConfig, channels: Channels, generator: torch.Generator) -> Solution:
    elements = channels.H[0].shape[1] if channels.H else 0
    if elements > MAX_ELEMENTS:
        raise RistoolError(
            f"method=ao: its SDR is (N + 1) x (N + 1) and would not fit in memory at elements={elements} "
            f"(at most {MAX_ELEMENTS}); use method=manifold"
        )
    if channels.hop != 1:
        raise RistoolError(
            f"method=ao: Wu & Zhang's alternating optimisation is single-hop, got hop={channels.hop}; "
            "use method=manifold for a chain of RISs"
        )
    if channels.G[0] is None:
        raise RistoolError("method=ao: RIS 1 reaches no user (G1 is absent), so there is nothing to optimise")
    R, K, M = channels.shape
    generators = realization_generators(generator, channels)  # realization r's draws from its own stream
    start = random_phases(generators, [channels.H[0].shape[1]], channels.W)[0]
    rngs = [np.random.default_rng(int(torch.randint(0, 2**31 - 1, (1,), generator=g))) for g in generators]
    dtype, device = channels.W.dtype, channels.W.device
    W, G, H = (x.to(torch.complex128).cpu() for x in (channels.W, channels.G[0], channels.H[0]))
    thetas: list[torch.Tensor] = []
    precoders: list[torch.Tensor] = []
    bounds: list[float] = []
    histories: list[list[float]] = []
    for r in tqdm(range(R), desc="ao", unit="realization", leave=False, disable=None if R >= 4 else True):
        if K == 1:
            theta, F, bound, history = _single_user(W[r], G[r], H[r], channels.pt_w, channels.noise_w, cfg, rngs[r])
        else:
            theta, F, history = _multi_user(
                W[r], G[r], H[r], start[r].to(torch.complex128).cpu(), channels.pt_w, channels.noise_w, cfg, rngs[r]
            )
            bound = float("nan")
        thetas.append(theta)
        precoders.append(F)
        bounds.append(bound)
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
            # the last alternation's gain: how far from convergence the run stopped
            "last_gain_bps_hz": np.asarray([h[-1] - h[-2] if len(h) > 1 else 0.0 for h in histories]),
        },
    )
