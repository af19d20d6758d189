r"""The unfolded ascent of `beamforming.unfolded_layers.decide`, compiled (numba) for one channel at a time: the
same steps in the same order, in the channels' precision (as the numpy path), the matrix products by BLAS into
buffers allocated once per channel set (`Workspace`), none per decision. `decide` (numpy) stays the reference; a test holds the two equal
to float tolerance.

One decision of channel r (W [R, K, M], H[i] [R, N_i, N_(i-1)], G[i] [R, K, N_i], noise power sigma^2):

    scale W, G by 1 / sigma;  theta = 1 (or the start's);  `start_sweeps` Gauss-Seidel alignments on sum ||h_k||^2
    F = h^H scaled to P_t;  z = log10(P_t ||h||^2 / K) / 10
    layer l = 0..L:  F, a, b <- regularised WMMSE step (kappa_l, gamma_l)      (`_wmmse_step`)
                     l = L: stop
                     dh = b ⊙ F^H - a ⊙ (h F F^H) (+ lambda_l ||dh|| / ||h|| h)
                     theta_i <- align(g_i + nu_l mean|g_i| theta_i) for every RIS (`_phase_gradients`)

The solve of (A + mu I) F = B is a Cholesky factorisation (A + mu I is Hermitian positive definite for mu > 0)
where numpy's path calls LAPACK's LU; both are exact to rounding. A RIS with no user link after it (D_i = 0) keeps
its phases, as `align` does with no gradient.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from ristool.beamforming.unfolded_layers import LOG_BOUND, Decision

compiled = njit(cache=True, nogil=True)  # cached on disk beside the module: compiled once per machine and dtype


@compiled
def _bounded_exp(p: float) -> float:
    return math.exp(LOG_BOUND * math.tanh(p / LOG_BOUND))


@compiled
def _cascade(W, H, G, has_g, r, scale, thetas, U, reached, h, product):
    """h [K, M] = W_r / sigma + sum_i G_i,r / sigma diag(theta_i) U_i, with U_1 = H_1,r and
    U_i = H_i,r diag(theta_(i-1)) U_(i-1) (`system_model.cascade`), into h, U and reached (diag(theta_i) U_i);
    the products by BLAS into the buffers (`product` [K, M])."""
    K, M = h.shape
    for k in range(K):
        for m in range(M):
            h[k, m] = W[r, k, m] * scale
    for i in range(len(H)):
        Ui, Ri, theta = U[i], reached[i], thetas[i]
        if i == 0:
            Ui[:, :] = H[0][r]
        else:
            np.dot(H[i][r], reached[i - 1], Ui)
        for n in range(Ui.shape[0]):
            for m in range(M):
                Ri[n, m] = theta[n] * Ui[n, m]
        if has_g[i]:
            np.dot(G[i][r], Ri, product)
            for k in range(K):
                for m in range(M):
                    h[k, m] += product[k, m] * scale


@compiled
def _phase_gradients(dh, H, G, has_g, r, scale, thetas, U, D, held, through, dh_conj, last, gradients, known):
    """g_i = conj(sum_k D_i ⊙ (conj(dh) U_i^T))_k for i = last..I-1 (`system_model.phase_gradients`), D_I = G_I
    and D_i = G_i + (D_(i+1) ⊙ theta_(i+1)) H_(i+1) (`held` the product's left factor, `through` [K, N_i] the
    right one); known[i] False where nothing after RIS i reaches a user."""
    K, M = dh.shape
    for k in range(K):
        for m in range(M):
            dh_conj[k, m] = np.conj(dh[k, m])
    have = False
    for i in range(len(U) - 1, last - 1, -1):
        Di, gi = D[i], gradients[i]
        n_i = Di.shape[1]
        if i < len(U) - 1 and have:
            after, theta = D[i + 1], thetas[i + 1]
            for k in range(K):
                for p in range(after.shape[1]):
                    held[i + 1][k, p] = after[k, p] * theta[p]
            np.dot(held[i + 1], H[i + 1][r], Di)
        elif has_g[i]:
            Di[:, :] = 0.0
        if has_g[i]:
            Gi = G[i][r]
            for k in range(K):
                for n in range(n_i):
                    Di[k, n] += Gi[k, n] * scale
            have = True
        known[i] = have
        if not have:
            continue
        np.dot(dh_conj, U[i].T, through[i])
        for n in range(n_i):
            s = 0.0j
            for k in range(K):
                s += Di[k, n] * through[i][k, n]
            gi[n] = np.conj(s)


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
def _decide(
    W,
    H,
    G,
    has_g,
    r,
    pt_w,
    noise_w,
    coefficients,
    sweeps,
    start,
    warm,
    thetas,
    U,
    reached,
    D,
    held,
    through,
    gradients,
    known,
    h,
    dh,
    dh_conj,
    product,
    F,
    F_conj,
    FF,
    gains,
    a,
    b,
    A,
    L,
    Y,
    F_out,
    thetas_out,
):
    """Channel r's decision into F_out[r] and thetas_out[i][r] (the module docstring's steps)."""
    K, M = h.shape
    scale = 1.0 / math.sqrt(noise_w)
    for i in range(len(thetas)):
        for n in range(thetas[i].shape[0]):
            if warm:
                thetas[i][n] = start[i][r, n]
            else:
                thetas[i][n] = 1.0
    for _ in range(sweeps):
        for i in range(len(thetas)):
            _cascade(W, H, G, has_g, r, scale, thetas, U, reached, h, product)
            _phase_gradients(h, H, G, has_g, r, scale, thetas, U, D, held, through, dh_conj, i, gradients, known)
            theta, g = thetas[i], gradients[i]
            if known[i]:
                for n in range(theta.shape[0]):
                    theta[n] = g[n] / abs(g[n])
    _cascade(W, H, G, has_g, r, scale, thetas, U, reached, h, product)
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
        _wmmse_step(h, F, pt_w, kappa, plain, gamma, gains, a, b, A, L, Y)
        if layer == layers:
            break
        for m in range(M):
            for k in range(K):
                F_conj[m, k] = np.conj(F[m, k])
        np.dot(F, F_conj.T, FF)  # F F^H [M, M]
        np.dot(h, FF, product)  # h F F^H [K, M]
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
        _phase_gradients(dh, H, G, has_g, r, scale, thetas, U, D, held, through, dh_conj, 0, gradients, known)
        inertia = 0.0 if n0 == 0.0 and n1 == 0.0 else n0 + n1 * z
        _align(thetas, gradients, known, inertia)
        _cascade(W, H, G, has_g, r, scale, thetas, U, reached, h, product)
    for m in range(M):
        for k in range(K):
            F_out[r, m, k] = F[m, k]
    for i in range(len(thetas)):
        for n in range(thetas[i].shape[0]):
            thetas_out[i][r, n] = thetas[i][n]


@dataclass
class Workspace:
    """Every buffer of one channel set's decisions, allocated once: the inputs as arrays of their own dtype
    (with G_i = 0 and has_g[i] False where a RIS reaches no user directly), the per-RIS buffers, and the outputs
    F_out [R, M, K] and thetas_out[i] [R, N_i] that decision r writes its row of."""

    W: np.ndarray
    H: tuple[np.ndarray, ...]
    G: tuple[np.ndarray, ...]
    has_g: np.ndarray
    start: tuple[np.ndarray, ...]
    warm: bool
    buffers: tuple[object, ...]
    F_out: np.ndarray
    thetas_out: tuple[np.ndarray, ...]

    @classmethod
    def of(
        cls, W: np.ndarray, H: list[np.ndarray], G: list[np.ndarray | None], start: list[np.ndarray] | None
    ) -> Workspace:
        R, K, M = W.shape
        sizes = [h.shape[1] for h in H]
        G_full = tuple(
            np.zeros((R, K, n), W.dtype) if g is None else np.ascontiguousarray(g)
            for g, n in zip(G, sizes, strict=True)
        )
        has_g = np.array([g is not None for g in G])
        c = W.dtype  # every buffer in the channels' precision, as the numpy path computes
        buffers = (
            tuple(np.ones(n, c) for n in sizes),  # thetas
            tuple(np.zeros((n, M), c) for n in sizes),  # U
            tuple(np.zeros((n, M), c) for n in sizes),  # reached
            tuple(np.zeros((K, n), c) for n in sizes),  # D
            tuple(np.zeros((K, n), c) for n in sizes),  # D ⊙ theta
            tuple(np.zeros((K, n), c) for n in sizes),  # conj(dh) U^T
            tuple(np.zeros(n, c) for n in sizes),  # gradients
            np.zeros(len(sizes), np.bool_),  # known
            np.zeros((K, M), c),  # h
            np.zeros((K, M), c),  # dh
            np.zeros((K, M), c),  # conj(dh)
            np.zeros((K, M), c),  # a [K, M] product
            np.zeros((M, K), c),  # F
            np.zeros((M, K), c),  # conj(F)
            np.zeros((M, M), c),  # F F^H
            np.zeros((K, K), c),  # gains
            np.zeros(K, c),  # a
            np.zeros(K, c),  # b
            np.zeros((M, M), c),  # A + mu I
            np.zeros((M, M), c),  # its Cholesky factor
            np.zeros((M, K), c),  # the forward solve
        )
        warm = start is not None
        starts = (
            tuple(np.ascontiguousarray(t, c) for t in start)
            if start is not None
            else tuple(np.ones((1, n), c) for n in sizes)
        )
        return cls(
            W=np.ascontiguousarray(W),
            H=tuple(np.ascontiguousarray(h) for h in H),
            G=G_full,
            has_g=has_g,
            start=starts,
            warm=warm,
            buffers=buffers,
            F_out=np.zeros((R, M, K), W.dtype),
            thetas_out=tuple(np.zeros((R, n), W.dtype) for n in sizes),
        )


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
    """decide(r): channel r's decision by the compiled ascent, written into the workspace's row r and returned as
    views of it (so the decisions of every r stand side by side); W [R, K, M], H[i] [R, N_i, N_(i-1)], G[i]
    [R, K, N_i] | None, start[i] [R, N_i] (a warm start's phases) | None. Nothing is allocated per decision."""
    space = Workspace.of(W, H, G, start)
    c = np.ascontiguousarray(coefficients, np.float64)
    args = (space.W, space.H, space.G, space.has_g)
    tail = (pt_w, noise_w, c, start_sweeps, space.start, space.warm, *space.buffers, space.F_out, space.thetas_out)

    def one(r: int) -> Decision[np.ndarray]:
        _decide(*args, r, *tail)
        return Decision(space.F_out[r], [t[r] for t in space.thetas_out])

    return one


def decision_macs(
    antennas: int, users: int, elements: list[int], reaches_users: list[bool], layers: int, sweeps: int
) -> int:
    """The complex multiply-adds of one compiled decision (`_decide`'s products, the elementwise steps left out):
    per cascade sum_i (N_i N_(i-1) M [i > 1] + K N_i M [G_i]), per phase-gradient pass from RIS `last` back
    K N_(i+1) N_i (D_i) + K M N_i (conj(dh) U_i^T), per WMMSE step K^2 M + M^2 K (A) + M^3 / 6 (Cholesky) +
    M^2 K (the two solves), and per layer M^2 K (F F^H) + K M^2 (h F F^H). The arithmetic floor of a decision
    is 8 flops a multiply-add times this over the machine's rate."""
    M, K = antennas, users
    sizes = [M, *elements]
    cascade = sum(
        (sizes[i + 1] * sizes[i] * M if i > 0 else 0) + (K * sizes[i + 1] * M if reaches_users[i] else 0)
        for i in range(len(elements))
    )

    def gradients(last: int) -> int:
        total, have = 0, False
        for i in range(len(elements) - 1, last - 1, -1):
            if i < len(elements) - 1 and have:
                total += K * sizes[i + 2] * sizes[i + 1]
            have = have or reaches_users[i]
            total += K * M * sizes[i + 1] if have else 0
        return total

    wmmse = K * K * M + 2 * M * M * K + M**3 // 6
    start = sweeps * sum(cascade + gradients(i) for i in range(len(elements))) + cascade
    return start + layers * (wmmse + 2 * M * M * K + gradients(0) + cascade) + wmmse


def warm_cache() -> list[str]:
    """Compile the kernel for the channels' two precisions and one and two RISs on a tiny chain, so that the
    first decision of a process loads it from numba's on-disk cache instead of compiling (`make install` runs
    this once; a chain of three or more RISs compiles on its first use). Returns what was compiled."""
    rng = np.random.default_rng(0)

    def draw(dtype: type, *shape: int) -> np.ndarray:
        return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)).astype(dtype)

    done = []
    K, M, N = 2, 2, 3
    for dtype in (np.complex64, np.complex128):
        for hops in (1, 2):
            sizes = [M, *[N] * hops]
            W = draw(dtype, 1, K, M)
            H = [draw(dtype, 1, sizes[i + 1], sizes[i]) for i in range(hops)]
            G: list[np.ndarray | None] = [None] * (hops - 1) + [draw(dtype, 1, K, N)]
            compiled_decisions(W, H, G, 1.0, 1.0, np.zeros((2, 4, 2)), 1)(0)
            done.append(f"{np.dtype(dtype).name}, {hops} RIS")
    return done


if __name__ == "__main__":
    print("compiled:", "; ".join(warm_cache()))
