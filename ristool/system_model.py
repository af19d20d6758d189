r"""The multi-hop RIS system model in torch, batched over realizations (CPU or CUDA).

Shapes: R realizations, M BS antennas, K users, I RISs with N_1..N_I elements.

Effective channel of user k (the paper's eq. 2, with the first hop rightmost):

    h_k = w_k + sum_i g_(k,i)^T Phi_i H_i ... Phi_2 H_2 Phi_1 H_1,     Phi_i = diag(theta_i), |theta_in| = 1

computed as the running cascade C_1 = theta_1 * H_1, C_i = theta_i * (H_i C_(i-1)) ([R, N_i, M]), with the
phases applied element-wise on rows (never as dense N x N matrices): O(M sum_i N_i N_(i-1)) per realization.

SINR (eq. 4, with the interference sum read as sum over j != k of |h_k f_j|^2):

    rho_k = |h_k f_k|^2 / (sum_{j != k} |h_k f_j|^2 + sigma^2)

sum rate C = sum_k log2(1 + rho_k) in bit/s/Hz, throughput B C in bit/s.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from ristool.arrays import Array

DTYPES = {"complex64": torch.complex64, "complex128": torch.complex128}


def resolve_device(name: str) -> torch.device:
    """`auto` -> CUDA when available, else CPU; `cuda` without a GPU is an error."""
    from ristool.errors import RistoolError

    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise RistoolError("device=cuda: no CUDA device is available here (use device=cpu or device=auto)")
    return torch.device(name)


def cascade(
    W: Array, H: Sequence[Array], G: Sequence[Array | None], thetas: Sequence[Array]
) -> tuple[Array, list[Array]]:
    """(h [..., K, M], upstream): the effective channel h = W + sum_i G_i diag(theta_i) H_i ... diag(theta_1) H_1
    and what reaches each RIS before its phases, U_i = H_i diag(theta_(i-1)) H_(i-1) ... diag(theta_1) H_1
    [..., N_i, M] (U_1 = H_1), the factors `phase_gradients` needs. numpy arrays or torch tensors (`arrays`).

    W: [..., K, M]; H[i]: [..., N_i, N_(i-1)] (N_0 = M); G[i]: [..., K, N_i] or None; thetas[i]: [..., N_i].
    Only the first len(thetas) RISs take part (so `thetas=[]` gives h = W).
    """
    h = W
    upstream: list[Array] = []
    reached: Array | None = None  # diag(theta_i) U_i: what leaves RIS i
    for H_i, G_i, theta in zip(H, G, thetas, strict=False):
        U = H_i if reached is None else H_i @ reached
        upstream.append(U)
        reached = theta[..., None] * U
        if G_i is not None:
            h = h + G_i @ reached
    return h, upstream


def effective_channel(
    W: torch.Tensor,
    H: Sequence[torch.Tensor],
    G: Sequence[torch.Tensor | None],
    thetas: Sequence[torch.Tensor],
) -> torch.Tensor:
    """h [R, K, M] = W + sum_i G_i diag(theta_i) H_i ... diag(theta_1) H_1 (`cascade`'s h).

    W: [R, K, M]; H[i]: [R, N_i, N_(i-1)] (N_0 = M); G[i]: [R, K, N_i] or None; thetas[i]: [R, N_i].
    Only the first len(thetas) RISs take part (so `thetas=[]` gives h = W).
    """
    return cascade(W, H, G, thetas)[0]


def phase_gradients(
    dh: Array,
    H: Sequence[Array],
    G: Sequence[Array | None],
    thetas: Sequence[Array],
    upstream: Sequence[Array],
    last: int = 0,
) -> list[Array | None]:
    """The gradient of a real function f(h) with respect to each RIS's phases, from its gradient in h:

        df/d theta_i^* = sum_k conj(D_i)_k ⊙ (dh U_i^H)_k   [..., N_i],     dh = df/dh^* [..., K, M]

    with U_i from `cascade` and D_i [..., K, N_i] how RIS i reaches the users, D_I = G_I,
    D_i = G_i + (D_(i+1) ⊙ theta_(i+1)) H_(i+1) (G_i = 0 where None), computed from the last RIS back. The
    entry is None for a RIS before `last` (not computed) and for one whose signal reaches no user (D_i = 0).
    numpy arrays or torch tensors (`arrays`).
    """
    gradients: list[Array | None] = [None] * len(upstream)
    dh_conj = dh.conj()  # g_i = conj(sum_k D_i ⊙ conj(dh) U_i^T): one conjugate for every RIS
    D: Array | None = None
    for i in range(len(upstream) - 1, last - 1, -1):
        G_i = G[i]
        D = G_i if D is None else (D if G_i is None else D + G_i)
        if D is None:  # nothing after RIS i reaches a user yet
            continue
        gradients[i] = (D * (dh_conj @ upstream[i].swapaxes(-1, -2))).sum(-2).conj()
        if i > last:
            D = (D * thetas[i][..., None, :]) @ H[i]
    return gradients


def effective_channels_of_actions(
    W: torch.Tensor,
    H: Sequence[torch.Tensor],
    G: Sequence[torch.Tensor | None],
    thetas: Sequence[torch.Tensor],
) -> torch.Tensor:
    """h [R, Q, K, M]: `effective_channel` for Q phase settings of each realization, thetas[i] [R, Q, N_i].

    The same cascade, with each link's matrix applied once per realization to all Q settings side by side
    ([R, N_i, N_(i-1)] @ [R, N_(i-1), Q M]) instead of Q times: the cost of a population of actions. With fewer
    users than antennas it runs from the users' end instead (`_actions_from_the_users`), Q K N_i N_(i-1) a link
    rather than Q M N_i N_(i-1).
    """
    R, Q = thetas[0].shape[:2] if thetas else (W.shape[0], 1)
    K, M = W.shape[-2:]
    if thetas and K < M:
        return _actions_from_the_users(W, H[: len(thetas)], G[: len(thetas)], thetas)
    h = W.unsqueeze(1).expand(R, Q, K, M)
    cascade: torch.Tensor | None = None  # [R, N_i, Q, M]
    for H_i, G_i, theta in zip(H, G, thetas, strict=False):
        if cascade is None:
            cascade = H_i.unsqueeze(2) * theta.transpose(1, 2).unsqueeze(-1)  # [R, N_1, Q, M]
        else:
            N_prev = cascade.shape[1]
            cascade = (H_i @ cascade.reshape(R, N_prev, Q * M)).reshape(R, -1, Q, M)
            cascade = cascade * theta.transpose(1, 2).unsqueeze(-1)
        if G_i is not None:
            N_i = cascade.shape[1]
            h = h + (G_i @ cascade.reshape(R, N_i, Q * M)).reshape(R, K, Q, M).transpose(1, 2)
    return h


def _actions_from_the_users(
    W: torch.Tensor,
    H: Sequence[torch.Tensor],
    G: Sequence[torch.Tensor | None],
    thetas: Sequence[torch.Tensor],
) -> torch.Tensor:
    """h [R, Q, K, M] by Horner's rule from the last RIS back, D <- (D + G_i) ⊙ theta_i H_i, D [R, Q K, N_i]
    (`ris_linear_form`'s downstream, for Q settings at once); len(H) = len(G) = len(thetas)."""
    R, Q = thetas[0].shape[:2]
    K, M = W.shape[-2:]
    down: torch.Tensor | None = None  # [R, Q, K, N_i]
    for H_i, G_i, theta in zip(reversed(H), reversed(G), reversed(thetas), strict=True):
        if G_i is not None:
            down = G_i.unsqueeze(1) if down is None else down + G_i.unsqueeze(1)
        if down is None:  # nothing after this RIS reaches a user yet
            continue
        down = down * theta.unsqueeze(2)
        down = (down.reshape(R, Q * K, -1) @ H_i).reshape(R, Q, K, -1)  # [R, Q, K, N_i] since theta's product
    h = W.unsqueeze(1).expand(R, Q, K, M)
    return h if down is None else h + down


def sinr(h: torch.Tensor, F: torch.Tensor, noise_w: float) -> torch.Tensor:
    """rho [R, K]: h [R, K, M] effective channel rows, F [R, M, K] precoder columns f_k, noise power (W)."""
    gains = (h @ F).abs().square()  # [R, K, K], entry (k, j) = |h_k f_j|^2
    signal = torch.diagonal(gains, dim1=-2, dim2=-1)
    interference = gains.sum(-1) - signal
    return signal / (interference + noise_w)


def sum_rate(h: torch.Tensor, F: torch.Tensor, noise_w: float) -> torch.Tensor:
    """C [R] = sum_k log2(1 + rho_k) in bit/s/Hz."""
    return torch.log2(1.0 + sinr(h, F, noise_w)).sum(-1)


def transmit_power(F: torch.Tensor) -> torch.Tensor:
    """tr(F F^H) [R] for F [R, M, K]."""
    return F.abs().square().sum((-2, -1))


def affine_channel(c: torch.Tensor, D: torch.Tensor, U: torch.Tensor, theta: torch.Tensor) -> torch.Tensor:
    """h [..., K, M] = c + (D ⊙ theta) U,  i.e.  h_k = c_k + sum_n D_kn theta_n U_n: the effective channel as the
    affine function of one RIS's phases that `ris_linear_form` returns.

    c [..., K, M], D [..., K, N], U [..., N, M], theta [..., N]; the leading dimensions broadcast (theta [S, N]
    with unbatched c, D, U gives the channels [S, K, M] of S phase settings)."""
    return c + (D * theta.unsqueeze(-2)) @ U


def ris_linear_form(
    W: torch.Tensor,
    H: Sequence[torch.Tensor],
    G: Sequence[torch.Tensor | None],
    thetas: Sequence[torch.Tensor],
    i: int,
    h: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The effective channel as an affine function of RIS i's phases (0-based i), the others held fixed:

        h = c + (D ⊙ theta_i) U,   i.e.  h_k = c_k + sum_n D_kn theta_in U_n

    U [R, N_i, M] = H_i Phi_(i-1) H_(i-1) ... Phi_1 H_1 is what reaches RIS i (upstream),
    D [R, K, N_i] = G_i + sum_(l > i) G_l Phi_l H_l ... Phi_(i+1) H_(i+1) is how RIS i reaches the users (downstream),
    c [R, K, M] collects every term without theta_i. `h`, the effective channel at `thetas` where the caller holds
    it, spares the cascade it is computed from (c = h - (D ⊙ theta_i) U): U and D cost N_i N_(i-1) M and
    K N_(i+1) N_i, the cascade as much again.
    """
    upstream = H[0]
    for H_l, theta in zip(H[1 : i + 1], thetas[:i], strict=True):
        upstream = H_l @ (theta.unsqueeze(-1) * upstream)
    R, K, _ = W.shape
    downstream = torch.zeros((R, K, H[-1].shape[1]), dtype=W.dtype, device=W.device)
    for j in range(len(H) - 1, i, -1):  # from the last RIS back to RIS i + 1
        G_j = G[j]
        if G_j is not None:
            downstream = downstream + G_j
        downstream = (downstream * thetas[j].unsqueeze(-2)) @ H[j]
    G_i = G[i]
    if G_i is not None:
        downstream = downstream + G_i
    if h is None:
        h = effective_channel(W, H, G, thetas)
    c = h - (downstream * thetas[i].unsqueeze(-2)) @ upstream
    return c, downstream, upstream
