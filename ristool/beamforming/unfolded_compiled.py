r"""The unfolded ascent of `beamforming.unfolded_layers.decide`, compiled (numba) for one channel at a time: the
same steps in the same order, in the channels' precision (as the numpy path), the chain's products shared with the compiled
manifold ascent (`compiled_chain`), by BLAS into buffers allocated once per channel set, none per decision, the
arrays in named seams (`compiled_chain.Chain`, `ChainBuffers`; `PolicyBuffers`, `Start`, `Decisions`). `decide`
(numpy) stays the reference; a test holds the two equal to float tolerance.

One decision of channel r (W [R, K, M], H[i] [R, N_i, N_(i-1)], G[i] [R, K, N_i], noise power sigma^2):

    scale W, G by 1 / sigma;  theta = 1 (or the start's);  `start_sweeps` Gauss-Seidel alignments on sum ||h_k||^2
    F = h^H scaled to P_t;  z = log10(P_t ||h||^2 / K) / 10
    layer l = 0..L:  F, a, b <- regularised WMMSE step (kappa_l, gamma_l)      (`_wmmse_step`)
                     l = L: stop
                     dh = b ⊙ F^H - a ⊙ (h F F^H) (+ lambda_l ||dh|| / ||h|| h)
                     theta_i <- align(g_i + nu_l mean|g_i| theta_i) for every RIS (`phase_gradients`)

The solve of (A + mu I) F = B is a Cholesky factorisation (A + mu I is Hermitian positive definite for mu > 0)
where numpy's path calls LAPACK's LU; both are exact to rounding. A RIS with no user link after it (D_i = 0) keeps
its phases, as `align` does with no gradient.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from ristool.beamforming.compiled_chain import (
    cascade,
    chain_buffers,
    chain_of,
    compiled,
    phase_gradients,
    users_cascade,
    users_gradients,
)
from ristool.beamforming.unfolded_layers import LOG_BOUND, Decision


class Start(NamedTuple):
    """The phases a decision starts its sweeps from: thetas[i] [R, N_i] where `warm`, else theta = 1."""

    thetas: tuple[np.ndarray, ...]
    warm: bool


class PolicyBuffers(NamedTuple):
    """What one decision writes besides the chain's products (`compiled_chain.ChainBuffers`): the phases
    thetas[i] [N_i], dh [K, M], F and conj(F) [M, K], F F^H [M, M], the gains h F [K, K], the WMMSE weights a, b
    [K], A + mu I, its Cholesky factor and the forward solve."""

    thetas: tuple[np.ndarray, ...]
    dh: np.ndarray
    F: np.ndarray
    F_conj: np.ndarray
    FF: np.ndarray
    gains: np.ndarray
    a: np.ndarray
    b: np.ndarray
    A: np.ndarray
    L: np.ndarray
    Y: np.ndarray


class Decisions(NamedTuple):
    """Where decision r writes its row: F [R, M, K] and thetas[i] [R, N_i]."""

    F: np.ndarray
    thetas: tuple[np.ndarray, ...]


@compiled
def _bounded_exp(p: float) -> float:
    return math.exp(LOG_BOUND * math.tanh(p / LOG_BOUND))


@compiled
def _align(thetas, gradients, known, inertia):
    """theta_i <- (g_i + nu mean|g_i| theta_i) / |.| for every RIS with a gradient (`align`, `hold_back`)."""
    for i in range(len(thetas)):
        if not known[i]:
            continue
        theta, g = thetas[i], gradients[i]
        n_i = theta.shape[0]
        if inertia != 0.0:
            mean = 0.0
            for n in range(n_i):
                mean += abs(g[n])
            held = inertia * mean / n_i
            for n in range(n_i):
                g[n] += held * theta[n]
        for n in range(n_i):
            theta[n] = g[n] / abs(g[n])


@compiled
def _wmmse_step(h, F, pt_w, kappa, plain, gamma, gains, a, b, A, L, Y):
    """One regularised WMMSE step in place of F [M, K] (`wmmse.regularised_wmmse_step`, noise power 1): a_k, b_k
    from the powers, F = c (A + mu I)^(-1) B by Cholesky, tr(F F^H) = P_t; a and b left in place."""
    K, M = h.shape
    np.dot(h, F, gains)
    top = 0.0  # max_k w_k, by which the weights are divided before their power kappa
    if not plain:
        for k in range(K):
            own = abs(gains[k, k]) ** 2
            total = 1.0
            for j in range(K):
                total += abs(gains[k, j]) ** 2
            top = max(top, total / (total - own))
    for k in range(K):
        own = abs(gains[k, k]) ** 2
        total = 1.0
        for j in range(K):
            total += abs(gains[k, j]) ** 2
        interference = total - own
        weight = 1.0 / interference if plain else (total / interference / top) ** kappa / total
        a[k] = weight * own / total
        b[k] = weight * gains[k, k]
    mu = 0.0
    for k in range(K):
        mu += a[k].real
    mu = gamma * mu / pt_w
    for m in range(M):  # A + mu I = h^H diag(a) h + mu I, lower triangle
        for n in range(m + 1):
            s = 0.0j
            for k in range(K):
                s += np.conj(h[k, m]) * a[k] * h[k, n]
            A[m, n] = s
        A[m, m] += mu
    for j in range(M):  # Cholesky: A = L L^H
        d = A[j, j].real
        for p in range(j):
            d -= abs(L[j, p]) ** 2
        L[j, j] = math.sqrt(d)
        for i in range(j + 1, M):
            s = A[i, j]
            for p in range(j):
                s -= L[i, p] * np.conj(L[j, p])
            L[i, j] = s / L[j, j].real
    for k in range(K):  # L Y = B, B = h^H diag(b); then L^H F = Y
        for m in range(M):
            s = np.conj(h[k, m]) * b[k]
            for p in range(m):
                s -= L[m, p] * Y[p, k]
            Y[m, k] = s / L[m, m].real
        for m in range(M - 1, -1, -1):
            s = Y[m, k]
            for p in range(m + 1, M):
                s -= np.conj(L[p, m]) * F[p, k]
            F[m, k] = s / L[m, m].real
    power = 0.0
    for m in range(M):
        for k in range(K):
            power += abs(F[m, k]) ** 2
    c = math.sqrt(pt_w / power)
    for m in range(M):
        for k in range(K):
            F[m, k] *= c


@compiled
def _cascade(chain, r, thetas, shared, users_side):
    """h at `thetas`, from the users' side where `users_side` (K < M: `compiled_chain.users_cascade`)."""
    if users_side:
        users_cascade(chain, r, thetas, shared)
    else:
        cascade(chain, r, thetas, shared)


@compiled
def _gradients(dh, chain, r, thetas, last, shared, users_side):
    """The phase gradients of RIS last..I-1 after `_cascade` at the same thetas, from the same side."""
    if users_side:
        users_gradients(dh, chain, r, thetas, last, shared)
    else:
        phase_gradients(dh, chain, r, thetas, last, shared)


@compiled
def _decide(chain, r, pt_w, coefficients, sweeps, start, shared, own, out):
    """Channel r's decision into out.F[r] and out.thetas[i][r] (the module docstring's steps)."""
    thetas, h, dh, F, F_conj = own.thetas, shared.h, own.dh, own.F, own.F_conj
    K, M = h.shape
    users_side = K < M  # the cascade's RIS-to-RIS products K x N rather than N x M (`compiled_chain`)
    for i in range(len(thetas)):
        for n in range(thetas[i].shape[0]):
            thetas[i][n] = start.thetas[i][r, n] if start.warm else 1.0
    for _ in range(sweeps):
        for i in range(len(thetas)):
            _cascade(chain, r, thetas, shared, users_side)
            _gradients(h, chain, r, thetas, i, shared, users_side)
            theta, g = thetas[i], shared.gradients[i]
            if shared.known[i]:
                for n in range(theta.shape[0]):
                    theta[n] = g[n] / abs(g[n])
    _cascade(chain, r, thetas, shared, users_side)
    energy = 0.0
    for k in range(K):
        for m in range(M):
            energy += abs(h[k, m]) ** 2
    c = math.sqrt(pt_w / energy)
    for m in range(M):
        for k in range(K):
            F[m, k] = np.conj(h[k, m]) * c
    z = math.log10(energy * pt_w / K) / 10.0
    layers = coefficients.shape[0] - 1
    for layer in range(layers + 1):
        m0, m1 = coefficients[layer, 0, 0], coefficients[layer, 0, 1]
        k0, k1 = coefficients[layer, 1, 0], coefficients[layer, 1, 1]
        g0, g1 = coefficients[layer, 2, 0], coefficients[layer, 2, 1]
        n0, n1 = coefficients[layer, 3, 0], coefficients[layer, 3, 1]
        plain = k0 == 0.0 and k1 == 0.0
        kappa = 1.0 if plain else _bounded_exp(k0 + k1 * z)
        gamma = 1.0 if g0 == 0.0 and g1 == 0.0 else _bounded_exp(g0 + g1 * z)
        _wmmse_step(h, F, pt_w, kappa, plain, gamma, own.gains, own.a, own.b, own.A, own.L, own.Y)
        if layer == layers:
            break
        a, b, product = own.a, own.b, shared.product
        for m in range(M):
            for k in range(K):
                F_conj[m, k] = np.conj(F[m, k])
        np.dot(F, F_conj.T, own.FF)  # F F^H [M, M]
        np.dot(h, own.FF, product)  # h F F^H [K, M]
        for k in range(K):  # dh = b F^H - a h F F^H
            for m in range(M):
                dh[k, m] = b[k] * F_conj[m, k] - a[k] * product[k, m]
        if not (m0 == 0.0 and m1 == 0.0):
            num = 0.0
            den = 0.0
            for k in range(K):
                for m in range(M):
                    num += abs(dh[k, m]) ** 2
                    den += abs(h[k, m]) ** 2
            mix = (m0 + m1 * z) * math.sqrt(num / den)
            for k in range(K):
                for m in range(M):
                    dh[k, m] += mix * h[k, m]
        _gradients(dh, chain, r, thetas, 0, shared, users_side)
        inertia = 0.0 if n0 == 0.0 and n1 == 0.0 else n0 + n1 * z
        _align(thetas, shared.gradients, shared.known, inertia)
        _cascade(chain, r, thetas, shared, users_side)
    for m in range(M):
        for k in range(K):
            out.F[r, m, k] = F[m, k]
    for i in range(len(thetas)):
        for n in range(thetas[i].shape[0]):
            out.thetas[i][r, n] = thetas[i][n]


def compiled_decisions(
    W: np.ndarray,
    H: list[np.ndarray],
    G: list[np.ndarray | None],
    pt_w: float,
    noise_w: float,
    coefficients: np.ndarray,
    start_sweeps: int,
    start: list[np.ndarray] | None = None,
) -> Callable[[int], Decision[np.ndarray]]:
    """decide(r): channel r's decision by the compiled ascent, written into row r of the outputs and returned as
    views of it (so the decisions of every r stand side by side); W [R, K, M], H[i] [R, N_i, N_(i-1)], G[i]
    [R, K, N_i] | None, start[i] [R, N_i] (a warm start's phases) | None. Every buffer is allocated once, in the
    channels' precision (as the numpy path computes), none per decision."""
    R, K, M = W.shape
    sizes = [h.shape[1] for h in H]
    c = W.dtype
    chain = chain_of(W, H, G, noise_w)
    shared = chain_buffers(K, M, sizes, c)
    own = PolicyBuffers(
        thetas=tuple(np.ones(n, c) for n in sizes),
        dh=np.zeros((K, M), c),
        F=np.zeros((M, K), c),
        F_conj=np.zeros((M, K), c),
        FF=np.zeros((M, M), c),
        gains=np.zeros((K, K), c),
        a=np.zeros(K, c),
        b=np.zeros(K, c),
        A=np.zeros((M, M), c),
        L=np.zeros((M, M), c),
        Y=np.zeros((M, K), c),
    )
    begin = Start(
        thetas=tuple(np.ascontiguousarray(t, c) for t in start)
        if start is not None
        else tuple(np.ones((1, n), c) for n in sizes),
        warm=start is not None,
    )
    out = Decisions(F=np.zeros((R, M, K), c), thetas=tuple(np.zeros((R, n), c) for n in sizes))
    layers = np.ascontiguousarray(coefficients, np.float64)

    def one(r: int) -> Decision[np.ndarray]:
        _decide(chain, r, pt_w, layers, start_sweeps, begin, shared, own, out)
        return Decision(out.F[r], [t[r] for t in out.thetas])

    return one


def decision_macs(
    antennas: int, users: int, elements: list[int], reaches_users: list[bool], layers: int, sweeps: int
) -> int:
    """The complex multiply-adds of one compiled decision (`_decide`'s products, the elementwise steps left out):
    per WMMSE step K^2 M + M^2 K (A) + M^3 / 6 (Cholesky) + M^2 K (the two solves), per layer M^2 K (F F^H) +
    K M^2 (h F F^H), and the cascade and phase gradients from the side `_decide` takes. From the BS's side (K >=
    M): per cascade sum_i (N_i N_(i-1) M [i > 1] + K N_i M [G_i]), per phase-gradient pass from RIS `last` back
    K N_(i+1) N_i (D_i) + K M N_i (conj(dh) U_i^T). From the users' side (K < M): per cascade sum_(i > 1) K N_i
    N_(i-1) (D_(i-1)) + K N_1 M, per gradient pass K M N_1 + sum_(i > 1) K N_(i-1) N_i (conj(dh) U_i^T carried
    up). The arithmetic floor of a decision is 8 flops a multiply-add times this over the machine's rate."""
    M, K = antennas, users
    sizes = [M, *elements]
    I = len(elements)  # noqa: E741
    if K < M:
        cascade = sum(K * sizes[i + 1] * sizes[i] for i in range(1, I)) + K * sizes[1] * M

        def gradients(last: int) -> int:
            return K * M * sizes[1] + sum(K * sizes[i] * sizes[i + 1] for i in range(1, I))
    else:
        cascade = sum(
            (sizes[i + 1] * sizes[i] * M if i > 0 else 0) + (K * sizes[i + 1] * M if reaches_users[i] else 0)
            for i in range(I)
        )

        def gradients(last: int) -> int:
            total, have = 0, False
            for i in range(I - 1, last - 1, -1):
                if i < I - 1 and have:
                    total += K * sizes[i + 2] * sizes[i + 1]
                have = have or reaches_users[i]
                total += K * M * sizes[i + 1] if have else 0
            return total

    wmmse = K * K * M + 2 * M * M * K + M**3 // 6
    start = sweeps * sum(cascade + gradients(i) for i in range(I)) + cascade
    return start + layers * (wmmse + 2 * M * M * K + gradients(0) + cascade) + wmmse


def warm_cache(dtypes: tuple[type, ...] = (np.complex64, np.complex128)) -> list[str]:
    """Compile the kernel for the channels' two precisions and one and two RISs on a tiny chain, so that the
    first decision of a process loads it from numba's on-disk cache instead of compiling (`python -m
    ristool.beamforming.kernel_cache`, which `make install` runs; a chain of three or more RISs compiles on its first use). Returns what was compiled."""
    rng = np.random.default_rng(0)

    def draw(dtype: type, *shape: int) -> np.ndarray:
        return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)).astype(dtype)

    done = []
    K, M, N = 2, 2, 3
    for dtype in dtypes:
        for hops in (1, 2):
            sizes = [M, *[N] * hops]
            W = draw(dtype, 1, K, M)
            H = [draw(dtype, 1, sizes[i + 1], sizes[i]) for i in range(hops)]
            G: list[np.ndarray | None] = [None] * (hops - 1) + [draw(dtype, 1, K, N)]
            compiled_decisions(W, H, G, 1.0, 1.0, np.zeros((2, 4, 2)), 1)(0)
            done.append(f"{np.dtype(dtype).name}, {hops} RIS")
    return done
