r"""The chain's products compiled (numba) for one channel at a time, shared by the compiled policy
(`unfolded_compiled`) and the compiled manifold ascent (`manifold_compiled`): the cascade, what reaches each RIS
(upstream), how each RIS reaches the users (downstream), and the phase gradients through h.

One channel r of a chain (W [R, K, M], H[i] [R, N_i, N_(i-1)], G[i] [R, K, N_i], noise power sigma^2), in units
of the noise (W and G scaled by 1 / sigma, so that the noise power is 1):

    U_1 = H_1,   U_i = H_i diag(theta_(i-1)) U_(i-1)                     (`upstream_step`)
    h = W / sigma + sum_i G_i / sigma diag(theta_i) U_i                  (`cascade`)
    D_I = G_I / sigma,   D_i = G_i / sigma + (D_(i+1) ⊙ theta_(i+1)) H_(i+1)   (`downstream`)
    g_i = conj(sum_k D_i ⊙ (conj(dh) U_i^T))_k = df / d theta_i^*          (`ris_gradient`, dh = df / dh^*)

(`system_model.cascade`, `ris_linear_form`, `phase_gradients`: the same products, batched in torch). The arrays
travel in named seams: `Chain` (the links, read only), `ChainBuffers` (what a product writes). Each
(precision, hop count) is compiled once and cached on disk beside the module.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

compiled = njit(cache=True, nogil=True)  # cached on disk beside the module: compiled once per machine and dtype


class Chain(NamedTuple):
    """The links of R channels: W [R, K, M], H[i] [R, N_i, N_(i-1)], G[i] [R, K, N_i] (zeros where a RIS
    reaches no user directly, has_g[i] False), scale = 1 / sigma (the noise's amplitude)."""

    W: np.ndarray
    H: tuple[np.ndarray, ...]
    G: tuple[np.ndarray, ...]
    has_g: np.ndarray
    scale: float


class ChainBuffers(NamedTuple):
    """What the chain's products write, for one channel: per RIS U_i [N_i, M], reached_i = diag(theta_i) U_i
    [N_i, M], D_i [K, N_i], held_i = D_i ⊙ theta_i [K, N_i], through_i = conj(dh) U_i^T [K, N_i], gradients_i
    [N_i], known[i] (a gradient exists: something after RIS i reaches a user); and h, conj(dh) and a [K, M]
    product."""

    U: tuple[np.ndarray, ...]
    reached: tuple[np.ndarray, ...]
    D: tuple[np.ndarray, ...]
    held: tuple[np.ndarray, ...]
    through: tuple[np.ndarray, ...]
    gradients: tuple[np.ndarray, ...]
    known: np.ndarray
    h: np.ndarray
    dh_conj: np.ndarray
    product: np.ndarray


def chain_of(W: np.ndarray, H: list[np.ndarray], G: list[np.ndarray | None], noise_w: float) -> Chain:
    """The `Chain` of W [R, K, M], H[i] [R, N_i, N_(i-1)], G[i] [R, K, N_i] | None, contiguous, in W's dtype."""
    R, K, _ = W.shape
    G_full = tuple(
        np.zeros((R, K, h.shape[1]), W.dtype) if g is None else np.ascontiguousarray(g, W.dtype)
        for g, h in zip(G, H, strict=True)
    )
    return Chain(
        W=np.ascontiguousarray(W),
        H=tuple(np.ascontiguousarray(h, W.dtype) for h in H),
        G=G_full,
        has_g=np.array([g is not None for g in G], np.bool_),
        scale=1.0 / math.sqrt(noise_w),
    )


def chain_buffers(users: int, antennas: int, sizes: list[int], dtype: np.dtype) -> ChainBuffers:
    """Zeroed `ChainBuffers` for K users, M antennas and RISs of `sizes` elements, in `dtype`."""
    K, M = users, antennas
    return ChainBuffers(
        U=tuple(np.zeros((n, M), dtype) for n in sizes),
        reached=tuple(np.zeros((n, M), dtype) for n in sizes),
        D=tuple(np.zeros((K, n), dtype) for n in sizes),
        held=tuple(np.zeros((K, n), dtype) for n in sizes),
        through=tuple(np.zeros((K, n), dtype) for n in sizes),
        gradients=tuple(np.zeros(n, dtype) for n in sizes),
        known=np.zeros(len(sizes), np.bool_),
        h=np.zeros((K, M), dtype),
        dh_conj=np.zeros((K, M), dtype),
        product=np.zeros((K, M), dtype),
    )


@compiled
def upstream_step(chain, r, thetas, i, buffers):
    """U_i (U_1 = H_1,r; U_i = H_i,r reached_(i-1)) and reached_i = diag(theta_i) U_i, into the buffers."""
    U, reached, theta = buffers.U[i], buffers.reached[i], thetas[i]
    if i == 0:
        U[:, :] = chain.H[0][r]
    else:
        np.dot(chain.H[i][r], buffers.reached[i - 1], U)
    for n in range(U.shape[0]):
        for m in range(U.shape[1]):
            reached[n, m] = theta[n] * U[n, m]


@compiled
def cascade(chain, r, thetas, buffers):
    """h [K, M] = W_r / sigma + sum_i G_i,r / sigma diag(theta_i) U_i into buffers.h, every U_i and reached_i
    on the way (`upstream_step`)."""
    h, product, scale = buffers.h, buffers.product, chain.scale
    K, M = h.shape
    for k in range(K):
        for m in range(M):
            h[k, m] = chain.W[r, k, m] * scale
    for i in range(len(chain.H)):
        upstream_step(chain, r, thetas, i, buffers)
        if chain.has_g[i]:
            np.dot(chain.G[i][r], buffers.reached[i], product)
            for k in range(K):
                for m in range(M):
                    h[k, m] += product[k, m] * scale


@compiled
def downstream(chain, r, thetas, i, have, buffers):
    """D_i into buffers.D[i], from D_(i+1) (already there) when `have` is True (something after RIS i reaches
    a user): D_i = G_i / sigma + (D_(i+1) ⊙ theta_(i+1)) H_(i+1), D_I = G_I / sigma; returns whether D_i
    reaches a user (known[i] too). Called from the last RIS back."""
    Di = buffers.D[i]
    K, n_i = Di.shape
    if i < len(chain.H) - 1 and have:
        after, theta, held = buffers.D[i + 1], thetas[i + 1], buffers.held[i + 1]
        for k in range(K):
            for p in range(after.shape[1]):
                held[k, p] = after[k, p] * theta[p]
        np.dot(held, chain.H[i + 1][r], Di)
    elif chain.has_g[i]:
        Di[:, :] = 0.0
    if chain.has_g[i]:
        Gi, scale = chain.G[i][r], chain.scale
        for k in range(K):
            for n in range(n_i):
                Di[k, n] += Gi[k, n] * scale
        have = True
    buffers.known[i] = have
    return have


@compiled
def ris_gradient(i, buffers):
    """g_i = conj(sum_k D_i ⊙ (conj(dh) U_i^T))_k into buffers.gradients[i], from buffers.dh_conj, D[i], U[i]."""
    Di, gi, through = buffers.D[i], buffers.gradients[i], buffers.through[i]
    np.dot(buffers.dh_conj, buffers.U[i].T, through)
    for n in range(Di.shape[1]):
        s = 0.0j
        for k in range(Di.shape[0]):
            s += Di[k, n] * through[k, n]
        gi[n] = np.conj(s)


@compiled
def phase_gradients(dh, chain, r, thetas, last, buffers):
    """g_i = df / d theta_i^* for i = last..I-1 from dh = df / dh^* [K, M] (`system_model.phase_gradients`),
    into buffers.gradients, with known[i] False where nothing after RIS i reaches a user; the U_i of the
    cascade at these thetas must be in the buffers."""
    K, M = dh.shape
    for k in range(K):
        for m in range(M):
            buffers.dh_conj[k, m] = np.conj(dh[k, m])
    have = False
    for i in range(len(chain.H) - 1, last - 1, -1):
        have = downstream(chain, r, thetas, i, have, buffers)
        if have:
            ris_gradient(i, buffers)


@compiled
def users_cascade(chain, r, thetas, buffers):
    """The cascade from the users' side, for K < M: every D_i (`downstream`, from the last RIS back), then
    h = W / sigma + (D_1 ⊙ theta_1) H_1 into buffers.h. Each RIS-to-RIS product is then K x N_i by N_i x N_(i-1)
    where `cascade`'s is N_i x N_(i-1) by N_(i-1) x M: h is the same sum in another order (a floor of about two
    thirds of the multiply-adds on Fig. 3). Leaves no U_i: `users_gradients` works without them."""
    h, product, scale = buffers.h, buffers.product, chain.scale
    K, M = h.shape
    have = False
    for i in range(len(chain.H) - 1, -1, -1):
        have = downstream(chain, r, thetas, i, have, buffers)
    for k in range(K):
        for m in range(M):
            h[k, m] = chain.W[r, k, m] * scale
    if have:
        held, D, theta = buffers.held[0], buffers.D[0], thetas[0]
        for k in range(K):
            for n in range(D.shape[1]):
                held[k, n] = D[k, n] * theta[n]
        np.dot(held, chain.H[0][r], product)
        for k in range(K):
            for m in range(M):
                h[k, m] += product[k, m]


@compiled
def users_gradients(dh, chain, r, thetas, last, buffers):
    """`phase_gradients` for i = last..I-1 from the D_i that `users_cascade` left at these thetas: conj(dh) U_i^T
    carried up the chain, through_1 = conj(dh) H_1^T and through_i = (through_(i-1) ⊙ theta_(i-1)) H_i^T
    (K x N_(i-1) by N_(i-1) x N_i, no N x M product)."""
    K, M = dh.shape
    for k in range(K):
        for m in range(M):
            buffers.dh_conj[k, m] = np.conj(dh[k, m])
    for i in range(len(chain.H)):
        through = buffers.through[i]
        if i == 0:
            np.dot(buffers.dh_conj, chain.H[0][r].T, through)
        else:
            held, before, theta = buffers.held[i - 1], buffers.through[i - 1], thetas[i - 1]
            for k in range(K):
                for n in range(before.shape[1]):
                    held[k, n] = before[k, n] * theta[n]
            np.dot(held, chain.H[i][r].T, through)
        if i >= last and buffers.known[i]:
            Di, gi = buffers.D[i], buffers.gradients[i]
            for n in range(Di.shape[1]):
                s = 0.0j
                for k in range(K):
                    s += Di[k, n] * through[k, n]
                gi[n] = np.conj(s)
