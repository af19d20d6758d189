r"""`method=manifold`'s ascent compiled (numba) for one channel at a time: the same algorithm, keys and steps as the
torch reference (`methods.manifold`, batched over realizations x restarts), each draw and each of its restarts
solved alone, so that a draw's result is the same to the bit whichever draws it is solved among. The chain's
products are the compiled policy's (`compiled_chain`); the arrays travel in named seams (`Chain`, `ChainBuffers`,
`Settings`, `Starts`, `AscentBuffers`, `Outputs`).

In units of the noise (W, G scaled by 1 / sigma, noise power 1), for restart s of draw r:

    theta  = by `Starts.kinds[s]`: spectral phases (manifold's s = 0; RIS by RIS from method=random's,
             `_spectral`), a warm start's (s = 0 with `start=`), method=random's (s = 1) or further random draws
    F      = RZF on h(theta) (`_rzf`), or the warm start's F
    repeat `max_iterations` times, until an iteration raises the rate by less than `tolerance` of itself:
        F <- exact WMMSE step(s) (`_wmmse_step`: eigh of A, Newton on the multiplier's secular equation)
        for every RIS i: h = c + (D_i ⊙ theta_i) U_i (`_linear_form`), then `phase_steps` Riemannian steps on
            theta_i with Armijo backtracking (`_phase_step`: tangent or aligned), the step size per RIS adapted
            (doubled after an accepted step, at most 3 rad; halved on each backtrack)
    h afresh, F <- the better of F and the closed form (ZF water-filling for K <= M, RZF above)

The best restart is kept, or method=random's phases with the better of RZF and ZF water-filling where that is
higher. Rates, their gradient and the precoders are computed in closed form (no autograd):

    C = sum_k log2(T_k / I_k),  T_k = sum_j |h_k f_j|^2 + 1,  I_k = T_k - |h_k f_k|^2
    dC/dh_k^* = (h_k F F^H / T_k - (h_k F F^H - (h_k f_k) f_k^H) / I_k) / ln 2   [K, M]
    torch's gradient of theta_i = 2 dC/d theta_i^* (`compiled_chain.ris_gradient`)

The precoders and the spectral eigenvectors are computed in complex128, the ascent in the channels' precision.
"""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np
from threadpoolctl import ThreadpoolController

from ristool.beamforming.compiled_chain import (
    Chain,
    ChainBuffers,
    cascade,
    chain_buffers,
    compiled,
    downstream,
    ris_gradient,
    upstream_step,
)

ARMIJO = 1e-4  # the sufficient increase of a phase step, per radian of slope (as methods.manifold)
BACKTRACKS = 8
LARGEST_STEP_RAD = 3.0
SMALLEST_STEP_RAD = 1e-6
NEWTON_STEPS = 8  # beamforming.wmmse's
LN2 = math.log(2.0)


class Settings(NamedTuple):
    """The keys of `ManifoldConfig` the ascent reads, and P_t (W)."""

    pt_w: float
    restarts: int
    max_iterations: int
    tolerance: float
    phase_steps: int
    wmmse_steps: int
    step_rad: float
    aligned: bool


WARM, SPECTRAL, DRAWN = 0, 1, 2
"""How a restart starts (`Starts.kinds`): from slot 0's phases and the warm F; from the spectral phases (built RIS by
RIS over slot 1's, with RZF); from its own slot's random draw (slot s for restart s >= 1, with RZF)."""


class Starts(NamedTuple):
    """Each restart's phases: thetas[i] [R, S', N_i] with slot 0 a warm start's phases, slot 1 method=random's (the
    spectral start's beginning, restart 1 and the floor) and slots 2.. the further random draws (S' = max(S, 2));
    F [R, M, K] the warm start's precoder; kinds [S] how restart s starts (`WARM`, `SPECTRAL` or `DRAWN`):
    manifold's own are [SPECTRAL, DRAWN, ...], or [WARM, DRAWN, ...] from a previous decision."""

    thetas: tuple[np.ndarray, ...]
    F: np.ndarray
    kinds: np.ndarray


def start_kinds(restarts: int, first: int = SPECTRAL) -> np.ndarray:
    """`Starts.kinds` of `restarts` restarts: `first` (manifold's SPECTRAL, or WARM from a previous decision),
    then random draws."""
    return np.array([first] + [DRAWN] * (max(restarts, 1) - 1), np.int64)


class AscentBuffers(NamedTuple):
    """One draw's working arrays beside the chain's: the phases, a trial and the best restart's per RIS [N_i],
    each phase step's direction [N_i] (real angles for the aligned step), the step sizes [I] (rad), the affine
    form's c and a trial channel [K, M], dh [K, M], F, the best F and F F^H, the gains h F [K, K], and each
    restart's rate after each iteration [S, max_iterations + 1]."""

    thetas: tuple[np.ndarray, ...]
    trial: tuple[np.ndarray, ...]
    best: tuple[np.ndarray, ...]
    direction: tuple[np.ndarray, ...]
    steps: np.ndarray
    c: np.ndarray
    h_trial: np.ndarray
    dh: np.ndarray
    F: np.ndarray
    F_best: np.ndarray
    FF: np.ndarray
    gains: np.ndarray
    history: np.ndarray


class Outputs(NamedTuple):
    """Where draw r's result goes: F [R, M, K], thetas[i] [R, N_i], the kept restart's rate after each iteration
    history [R, max_iterations + 1] (padded with its last value), its iterations [R], the draw's longest trace
    lengths [R] (1 + the most iterations of any restart), every restart's final rate restart_rates [R, S] (after
    its closed-form refit) and the floor's, method=random's phases with the better closed form, floor_rates [R]."""

    F: np.ndarray
    thetas: tuple[np.ndarray, ...]
    history: np.ndarray
    iterations: np.ndarray
    lengths: np.ndarray
    restart_rates: np.ndarray
    floor_rates: np.ndarray


@compiled
def _gains(h, F, gains):
    """gains = h F [K, K] (explicit loops: at these sizes a BLAS call costs more than its arithmetic)."""
    K, M = h.shape
    for k in range(K):
        for j in range(F.shape[1]):
            s = 0.0j
            for m in range(M):
                s += h[k, m] * F[m, j]
            gains[k, j] = s


@compiled
def _sum_rate(h, F, gains):
    """C = sum_k log2(1 + |h_k f_k|^2 / (sum_(j != k) |h_k f_j|^2 + 1)) (noise power 1); gains = h F left."""
    _gains(h, F, gains)
    total = 0.0
    for k in range(h.shape[0]):
        power = 0.0
        for j in range(gains.shape[1]):
            power += abs(gains[k, j]) ** 2
        own = abs(gains[k, k]) ** 2
        total += math.log2(1.0 + own / (power - own + 1.0))
    return total


@compiled
def _rate_gradient(h, F, FF, gains, dh):
    """dh = dC/dh^* [K, M] (the module docstring's), gains = h F and FF = F F^H given."""
    K, M = h.shape
    for k in range(K):
        power = 0.0
        for j in range(K):
            power += abs(gains[k, j]) ** 2
        s = gains[k, k]
        total = power + 1.0
        interference = total - abs(s) ** 2
        for m in range(M):
            hff = 0.0j  # (h F F^H)_km
            for p in range(M):
                hff += h[k, p] * FF[p, m]
            dh[k, m] = (hff / total - (hff - s * np.conj(F[m, k])) / interference) / LN2


@compiled
def _rms_normalised(h):
    """(h / rms(h), rms(h)) of h in complex128: the scaling the precoders solve in (`precoding._rms`)."""
    scale = math.sqrt(max((np.abs(h) ** 2).mean(), 1e-300))
    return h / scale, scale


@compiled
def _scaled_to_power(F, pt_w):
    """F scaled so that tr(F F^H) = P_t."""
    return F * math.sqrt(pt_w / (np.abs(F) ** 2).sum())


@compiled
def _rzf(h, pt_w):
    """Regularised ZF F [M, K] = c h^H (h h^H + K / P_t I)^(-1) with tr(F F^H) = P_t (`precoding.rzf_precoder`,
    noise power 1); h and F in complex128 (so that one compilation serves both precisions)."""
    K = h.shape[0]
    hn, scale = _rms_normalised(h)
    gram = hn @ np.conj(hn).T + (K / pt_w / scale**2) * np.eye(K, dtype=np.complex128)
    return _scaled_to_power(np.conj(np.linalg.solve(gram, hn)).T.copy(), pt_w)


@compiled
def _zf_waterfilling(h, pt_w):
    """ZF directions u_k = v_k / ||v_k||, V = h^H (h h^H)^(-1), with water-filled powers p_k = max(mu - 1 / g_k, 0),
    g_k = 1 / ||v_k||^2 (`precoding.zf_precoder`, noise power 1), complex128; K <= M."""
    K = h.shape[0]
    hn, scale = _rms_normalised(h)
    V = np.conj(np.linalg.solve(hn @ np.conj(hn).T, hn)).T.copy()  # [M, K]
    norms = np.sqrt((np.abs(V) ** 2).sum(0))
    gains = (scale / norms) ** 2
    for k in range(K):
        if not (np.isfinite(gains[k]) and gains[k] > 0):
            raise ValueError("inseparable")
    floors = 1.0 / gains
    ordered = np.sort(floors)
    levels = (pt_w + np.cumsum(ordered)) / np.arange(1, K + 1)
    active = 0
    for k in range(K):
        if levels[k] > ordered[k]:
            active += 1
    mu = levels[max(active, 1) - 1]
    F = np.empty_like(V)
    for k in range(K):
        power = max(mu - floors[k], 0.0)
        for m in range(V.shape[0]):
            F[m, k] = V[m, k] / norms[k] * math.sqrt(power)
    return F


@compiled
def _closed_form(h, pt_w):
    """ZF with water-filling for K <= M, RZF otherwise (`precoding.closed_form_precoder`)."""
    return _zf_waterfilling(h, pt_w) if h.shape[0] <= h.shape[1] else _rzf(h, pt_w)


@compiled
def _keep_better(h, F, pt_w, gains):
    """F (in place) replaced by the closed form on h where that gives the higher sum rate
    (`precoding.keep_better_precoder`); returns the rate kept."""
    fresh = _closed_form(h.astype(np.complex128), pt_w).astype(F.dtype)
    kept, other = _sum_rate(h, F, gains), _sum_rate(h, fresh, gains)
    if other > kept:
        F[:, :] = fresh
        return other
    return kept


@compiled
def _wmmse_step(h, F, pt_w):
    """One exact WMMSE update of F [M, K] (`wmmse.wmmse_step`), returned: the MMSE receivers and weights, A and
    B, then (A + mu I)^+ B on A's range with the smallest mu >= 0 that meets tr(F F^H) <= P_t (Newton on
    p(mu)^(-1/2)), on h / rms(h); h, F and the result in complex128."""
    K, M = h.shape
    hn, scale = _rms_normalised(h)
    noise = 1.0 / scale**2
    gains = np.empty((K, K), np.complex128)
    _gains(hn, F, gains)
    alpha = np.empty(K)
    coefficient = np.empty(K, np.complex128)  # w_k u_k^*: B = h^H diag(this)
    for k in range(K):
        power = 0.0
        for j in range(K):
            power += abs(gains[k, j]) ** 2
        s = gains[k, k]
        own = abs(s) ** 2
        interference = power - own + noise
        total = interference + own
        u = np.conj(s) / total
        w = total / interference
        alpha[k] = w * abs(u) ** 2
        coefficient[k] = w * np.conj(u)
    A = np.empty((M, M), np.complex128)
    for m in range(M):
        for n in range(M):
            a = 0.0j
            for k in range(K):
                a += np.conj(hn[k, m]) * alpha[k] * hn[k, n]
            A[m, n] = a
    eigenvalues, V = np.linalg.eigh(A)
    eigenvalues = np.maximum(eigenvalues, 0.0)
    VB = np.zeros((M, K), np.complex128)  # V^H B
    for q in range(M):
        for k in range(K):
            v = 0.0j
            for m in range(M):
                v += np.conj(V[m, q]) * np.conj(hn[k, m])
            VB[q, k] = v * coefficient[k]
    tiny = 1e-12 * max(eigenvalues.max(), 1e-300)
    weights = np.zeros(M)
    for m in range(M):
        if eigenvalues[m] > tiny:
            weights[m] = (np.abs(VB[m]) ** 2).sum()
    inverse = np.zeros(M)
    mu = 0.0
    for _ in range(NEWTON_STEPS):
        for m in range(M):
            inverse[m] = 1.0 / max(eigenvalues[m] + mu, 1e-300) if eigenvalues[m] > tiny else 0.0
        power = (weights * inverse**2).sum()
        slope = 2.0 * (weights * inverse**3).sum()
        if power > pt_w:
            mu += (pt_w**-0.5 - power**-0.5) * 2.0 * power**1.5 / max(slope, 1e-300)
    for m in range(M):
        inverse[m] = 1.0 / max(eigenvalues[m] + mu, 1e-300) if eigenvalues[m] > tiny else 0.0
    F_new = np.zeros((M, K), np.complex128)
    total_power = 0.0
    for m in range(M):
        for k in range(K):
            f = 0.0j
            for q in range(M):
                f += V[m, q] * inverse[q] * VB[q, k]
            F_new[m, k] = f
            total_power += abs(f) ** 2
    return F_new / math.sqrt(max(total_power / pt_w, 1.0))


@compiled
def _principal_vector(c, D, U):
    """The principal eigenvector v [N + 1] of P = [[Psi, b], [b^H, 0]], Psi = (D^H D) ⊙ conj(U U^H),
    b_n = sum_k conj(D_kn) (c U^H)_kn (`spectral.principal_homogenised_vector`: dense where K M + 2 >= N + 1,
    else in the span of P's range); c, D, U and v in complex128."""
    K, N = D.shape
    M = U.shape[1]
    Uh = np.conj(U).T.copy()
    b = (np.conj(D) * (c @ Uh)).sum(0)
    if K * M + 2 >= N + 1:
        P = np.zeros((N + 1, N + 1), np.complex128)
        P[:N, :N] = (np.conj(D).T @ D) * np.conj(U @ Uh)
        P[:N, N] = b
        P[N, :N] = np.conj(b)
        return np.linalg.eigh(P / max(np.abs(P).max(), 1e-300))[1][:, N].copy()
    Y = np.empty((N, K * M), np.complex128)
    for n in range(N):
        for k in range(K):
            for j in range(M):
                Y[n, k * M + j] = np.conj(D[k, n] * U[n, j])
    basis = np.zeros((N + 1, K * M + 2), np.complex128)
    basis[:N, : K * M] = Y
    basis[:N, K * M] = b
    basis[N, K * M + 1] = 1.0
    Q = np.ascontiguousarray(np.linalg.qr(basis)[0])
    z, t = Q[:N].copy(), Q[N:].copy()
    top = Y @ (np.conj(Y).T @ z) + b.reshape(N, 1) * t
    S = np.conj(z).T @ top + np.conj(t).T @ (np.conj(b).reshape(1, N) @ z)
    S = (S + np.conj(S).T) / 2
    y = np.linalg.eigh(S / max(np.abs(S).max(), 1e-300))[1][:, S.shape[0] - 1].copy()
    return Q @ y


@compiled
def _linear_form(chain, r, thetas, i, shared, c, fresh):
    """h = c + (D_i ⊙ theta_i) U_i for RIS i, the others fixed (`system_model.ris_linear_form`): U_i and D_i
    into the chain's buffers, c into `c`, from h afresh (`fresh`) or from shared.h; returns whether RIS i
    reaches a user (D_i != 0)."""
    if fresh:
        cascade(chain, r, thetas, shared)
    else:
        for j in range(i + 1):
            upstream_step(chain, r, thetas, j, shared)
    have = False
    for j in range(len(chain.H) - 1, i - 1, -1):
        have = downstream(chain, r, thetas, j, have, shared)
    held, theta = shared.held[i], thetas[i]
    Di = shared.D[i]
    for k in range(Di.shape[0]):
        for n in range(Di.shape[1]):
            held[k, n] = Di[k, n] * theta[n] if have else 0.0
    np.dot(held, shared.U[i], shared.product)
    for k in range(c.shape[0]):
        for m in range(c.shape[1]):
            c[k, m] = shared.h[k, m] - shared.product[k, m]
    return have


@compiled
def _affine(c, D, U, theta, held, h):
    """h = c + (D ⊙ theta) U (`system_model.affine_channel`), `held` [K, N] for D ⊙ theta."""
    for k in range(D.shape[0]):
        for n in range(D.shape[1]):
            held[k, n] = D[k, n] * theta[n]
    np.dot(held, U, h)
    for k in range(h.shape[0]):
        for m in range(h.shape[1]):
            h[k, m] += c[k, m]


@compiled
def _spectral(chain, r, thetas, shared, c):
    """Every RIS's phases in turn set to the spectral closed form for the total channel gain, the others as they
    stand (`spectral.spectral_phases`)."""
    for i in range(len(thetas)):
        _linear_form(chain, r, thetas, i, shared, c, True)
        big = np.complex128
        v = _principal_vector(c.astype(big), shared.D[i].astype(big), shared.U[i].astype(big))
        N = v.shape[0] - 1
        theta = thetas[i]
        for n in range(N):
            ratio = v[n] * np.conj(v[N])
            theta[n] = ratio / abs(ratio) if abs(ratio) > 0 else 1.0


@compiled
def _phase_step(i, settings, shared, own, c):
    """One monotone Riemannian step on RIS i's phases (`methods.manifold.riemannian_ascent`), h = c + (D_i ⊙
    theta_i) U_i with F fixed (own.FF = F F^H): the gradient, the tangent (or aligned) direction, then at most
    BACKTRACKS halvings of the step until the rate rises by ARMIJO a slope; the step size adapted in own.steps."""
    theta, trial, direction = own.thetas[i], own.trial[i], own.direction[i]
    D, U, held, h, gains = shared.D[i], shared.U[i], shared.held[i], own.h_trial, own.gains
    _affine(c, D, U, theta, held, h)
    rate = _sum_rate(h, own.F, gains)
    _rate_gradient(h, own.F, own.FF, gains, own.dh)
    for k in range(h.shape[0]):
        for m in range(h.shape[1]):
            shared.dh_conj[k, m] = np.conj(own.dh[k, m])
    ris_gradient(i, shared)
    g = shared.gradients[i]
    N = theta.shape[0]
    slope = 0.0
    largest = 0.0
    for n in range(N):
        gn = 2.0 * g[n]
        if settings.aligned:
            phi = math.atan2((gn * np.conj(theta[n])).imag, (gn * np.conj(theta[n])).real)
            direction[n] = phi
            slope += abs(gn) * phi * math.sin(phi)
            largest = max(largest, abs(phi))
        else:
            xi = gn - (gn * np.conj(theta[n])).real * theta[n]
            direction[n] = xi
            slope += abs(xi) ** 2
            largest = max(largest, abs(xi))
    largest = max(largest, 1e-30)
    alpha = own.steps[i]
    for _ in range(BACKTRACKS):
        a = alpha / largest
        if settings.aligned:
            a = min(a, 1.0)
            for n in range(N):
                turn = a * direction[n].real
                trial[n] = theta[n] * complex(math.cos(turn), math.sin(turn))
        else:
            for n in range(N):
                moved = theta[n] + a * direction[n]
                trial[n] = moved / abs(moved)
        _affine(c, D, U, trial, held, h)
        if _sum_rate(h, own.F, gains) >= rate + ARMIJO * a * slope:
            theta[:] = trial
            own.steps[i] = min(2.0 * alpha, LARGEST_STEP_RAD)
            return
        alpha = alpha / 2.0
    own.steps[i] = max(alpha, SMALLEST_STEP_RAD)


@compiled
def _ascend(chain, r, settings, shared, own, s):
    """The outer iterations from own.thetas and own.F (the module docstring's loop), restart s's rate after each
    into own.history[s]; returns the iterations made. shared.h holds h(theta) on entry and on return."""
    c, h = own.c, shared.h
    for i in range(len(own.thetas)):
        own.steps[i] = settings.step_rad
    previous = _sum_rate(h, own.F, own.gains)
    own.history[s, 0] = previous
    iterations = 0
    for _ in range(settings.max_iterations):
        for _ in range(settings.wmmse_steps):
            own.F[:, :] = _wmmse_step(h.astype(np.complex128), own.F.astype(np.complex128), settings.pt_w)
        F_conj = np.conj(own.F)
        np.dot(own.F, F_conj.T, own.FF)
        for i in range(len(own.thetas)):
            if _linear_form(chain, r, own.thetas, i, shared, c, False):
                for _ in range(settings.phase_steps):
                    _phase_step(i, settings, shared, own, c)
                _affine(c, shared.D[i], shared.U[i], own.thetas[i], shared.held[i], h)
            else:  # no user after RIS i: a zero gradient, every step accepted in place (as the torch path)
                for _ in range(settings.phase_steps):
                    own.steps[i] = min(2.0 * own.steps[i], LARGEST_STEP_RAD)
        rate = _sum_rate(h, own.F, own.gains)
        iterations += 1
        own.history[s, iterations] = rate
        gain = rate - previous
        if not gain > settings.tolerance * max(abs(previous), 1e-12):
            break
        previous = rate
    return iterations


@compiled
def solve_draw(chain, r, settings, starts, shared, own, out):
    """Draw r solved from every restart (the module docstring), its result into row r of `out`."""
    S, hops = settings.restarts, len(own.thetas)
    best_rate = -np.inf
    best_iterations = 0
    longest = 0
    best_s = 0
    for s in range(S):
        kind = starts.kinds[s]
        slot = 0 if kind == WARM else (max(s, 1) if kind == SPECTRAL else s)
        for i in range(hops):
            own.thetas[i][:] = starts.thetas[i][r, slot]
        if kind == SPECTRAL:
            _spectral(chain, r, own.thetas, shared, own.c)
        cascade(chain, r, own.thetas, shared)
        if kind == WARM:
            own.F[:, :] = starts.F[r]
        else:
            own.F[:, :] = _rzf(shared.h.astype(np.complex128), settings.pt_w)
        iterations = _ascend(chain, r, settings, shared, own, s)
        longest = max(longest, iterations + 1)
        cascade(chain, r, own.thetas, shared)  # afresh: h was updated RIS by RIS in the loop
        rate = _keep_better(shared.h, own.F, settings.pt_w, own.gains)
        out.restart_rates[r, s] = rate
        if s == 0 or rate > best_rate:
            best_rate, best_iterations, best_s = rate, iterations, s
            own.F_best[:, :] = own.F
            for i in range(hops):
                own.best[i][:] = own.thetas[i]
    # the random start with the better of RZF and ZF water-filling, so that manifold is never below method=random
    for i in range(hops):
        own.thetas[i][:] = starts.thetas[i][r, 1]
    cascade(chain, r, own.thetas, shared)
    own.F[:, :] = _rzf(shared.h.astype(np.complex128), settings.pt_w)
    floor = _keep_better(shared.h, own.F, settings.pt_w, own.gains)
    out.floor_rates[r] = floor
    if floor > best_rate:
        own.F_best[:, :] = own.F
        for i in range(hops):
            own.best[i][:] = own.thetas[i]
    out.F[r] = own.F_best
    for i in range(hops):
        out.thetas[i][r] = own.best[i]
    T = out.history.shape[1]
    for t in range(T):
        out.history[r, t] = own.history[best_s, min(t, best_iterations)]
    out.iterations[r] = best_iterations
    out.lengths[r] = longest


def ascent_buffers(users: int, antennas: int, sizes: list[int], settings: Settings, dtype: np.dtype) -> AscentBuffers:
    """Zeroed `AscentBuffers` for one draw at a time."""
    K, M = users, antennas
    return AscentBuffers(
        thetas=tuple(np.ones(n, dtype) for n in sizes),
        trial=tuple(np.ones(n, dtype) for n in sizes),
        best=tuple(np.ones(n, dtype) for n in sizes),
        direction=tuple(np.zeros(n, dtype) for n in sizes),
        steps=np.zeros(len(sizes)),
        c=np.zeros((K, M), dtype),
        h_trial=np.zeros((K, M), dtype),
        dh=np.zeros((K, M), dtype),
        F=np.zeros((M, K), dtype),
        F_best=np.zeros((M, K), dtype),
        FF=np.zeros((M, M), dtype),
        gains=np.zeros((K, K), dtype),
        history=np.zeros((max(settings.restarts, 1), settings.max_iterations + 1)),
    )


def workspace(chain: Chain, settings: Settings) -> tuple[ChainBuffers, AscentBuffers]:
    """The buffers one worker solves its draws in (a draw at a time)."""
    _, K, M = chain.W.shape
    sizes = [h.shape[1] for h in chain.H]
    dtype = chain.W.dtype
    return chain_buffers(K, M, sizes, dtype), ascent_buffers(K, M, sizes, settings, dtype)


def outputs(chain: Chain, settings: Settings) -> Outputs:
    """Zeroed `Outputs` for the chain's R draws."""
    R, K, M = chain.W.shape
    return Outputs(
        F=np.zeros((R, M, K), chain.W.dtype),
        thetas=tuple(np.zeros((R, h.shape[1]), chain.W.dtype) for h in chain.H),
        history=np.zeros((R, settings.max_iterations + 1)),
        iterations=np.zeros(R, np.int64),
        lengths=np.zeros(R, np.int64),
        restart_rates=np.zeros((R, max(settings.restarts, 1))),
        floor_rates=np.zeros(R),
    )


@functools.cache
def _blas() -> ThreadpoolController:
    """The process's BLAS libraries (scipy's, which the kernels' products call), found once."""
    return ThreadpoolController()


def draw_solver(chain: Chain, settings: Settings, starts: Starts, out: Outputs) -> Callable[[int], None]:
    """solve(r): draw r solved alone (`solve_draw`) into row r of `out`, in buffers of its own (allocated once
    here): what one worker of `solve_draws` calls, and a single decision's whole compiled work."""
    shared, own = workspace(chain, settings)

    def solve(r: int) -> None:
        solve_draw(chain, r, settings, starts, shared, own, out)

    return solve


def solve_draws(chain: Chain, settings: Settings, starts: Starts, workers: int = 1) -> Outputs:
    """Every draw of the chain solved alone (`draw_solver`), spread over `workers` threads (the kernel releases
    the GIL), each with buffers of its own: a draw's result does not depend on the others or on `workers`.
    BLAS runs on one thread meanwhile: its own threads, woken for each of the kernels' small products, held two
    workers to the speed of one (64 Fig. 3 draws: 0.72 s on two workers, 0.70 s on one; 0.40 s with BLAS on one
    thread). A channel that zero forcing cannot separate raises `ValueError`."""
    R = chain.W.shape[0]
    out = outputs(chain, settings)
    workers = max(1, min(workers, R))

    def share(w: int) -> None:
        solve = draw_solver(chain, settings, starts, out)
        for r in range(w, R, workers):
            solve(r)

    with one_blas_thread():
        if workers == 1:
            share(0)
        else:
            with ThreadPoolExecutor(workers) as pool:
                list(pool.map(share, range(workers)))
    return out


def one_blas_thread() -> contextlib.AbstractContextManager[object]:
    """BLAS held to one thread (`solve_draws`: the kernels' products are small)."""
    return _blas().limit(limits=1, user_api="blas")


def warm_cache(dtypes: tuple[type, ...] = (np.complex64, np.complex128)) -> list[str]:
    """Compile the ascent for the channels' two precisions and one and two RISs (and three in complex128) on a
    tiny chain, so that a process's first solve loads it from numba's on-disk cache (`python -m ristool.beamforming.kernel_cache`,
    which `make install` runs; a longer chain
    compiles on its first use). Returns what was compiled."""
    from ristool.beamforming.compiled_chain import chain_of

    rng = np.random.default_rng(0)

    def draw(dtype: type, *shape: int) -> np.ndarray:
        return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)).astype(dtype)

    done = []
    K, M, N = 2, 3, 4
    settings = Settings(1.0, 2, 2, 1e-5, 1, 1, 0.5, False)
    for dtype in dtypes:
        for hops in (1, 2, 3) if dtype == np.complex128 else (1, 2):  # the tests' three hops are complex128
            sizes = [M, *[N] * hops]
            H = [draw(dtype, 1, sizes[i + 1], sizes[i]) for i in range(hops)]
            G: list[np.ndarray | None] = [None] * (hops - 1) + [draw(dtype, 1, K, N)]
            chain = chain_of(draw(dtype, 1, K, M), H, G, 1.0)
            phases = tuple(np.exp(1j * rng.uniform(0, 6, (1, 2, N))).astype(dtype) for _ in range(hops))
            solve_draws(chain, settings, Starts(phases, np.zeros((1, M, K), dtype), start_kinds(2)))
            done.append(f"{np.dtype(dtype).name}, {hops} RIS")
    return done
