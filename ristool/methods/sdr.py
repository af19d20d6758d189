r"""Semidefinite relaxation of unit-modulus quadratic programs, with cvxpy and the SCS solver.

    maximise v^H P v  s.t. |v_n| = 1   ->   maximise tr(P V)  s.t. V ⪰ 0, V_nn = 1      (V: n x n Hermitian)

The relaxation's value bounds the original problem from above. Gaussian randomisation (draw r ~ CN(0, V), keep
its phases) turns V into feasible unit-modulus vectors. One compiled cvxpy problem per size n is reused across
realizations and iterations (P is a parameter), with SCS started afresh on each solve.

Both functions take and return torch tensors (complex128, on the CPU); cvxpy, SCS and the randomisation's
np.random.Generator need numpy, so the conversion happens here, at that boundary.
"""

from __future__ import annotations

import warnings
from functools import lru_cache
from typing import Any

import numpy as np
import torch

from ristool.errors import RistoolError

MAX_ITERS = 100_000  # SCS's iteration cap unless a caller sets one


@lru_cache(maxsize=8)
def _problem(n: int) -> tuple[Any, Any, Any]:
    import cvxpy as cp

    P = cp.Parameter((n, n), hermitian=True)
    V = cp.Variable((n, n), hermitian=True)
    problem = cp.Problem(cp.Maximize(cp.real(cp.trace(P @ V))), [V >> 0, cp.real(cp.diag(V)) == 1])
    return problem, P, V


def solve_sdr(P: torch.Tensor, eps: float, max_iters: int = MAX_ITERS) -> tuple[torch.Tensor, float]:
    """(V [n, n], value) of the relaxation of max v^H P v over |v_n| = 1; P is [n, n] Hermitian.

    eps: SCS's eps_abs and eps_rel (on P scaled to spectral norm 1); max_iters caps SCS's iterations (the result
    is then SCS's inaccurate solution, still a useful start for randomisation)."""
    V, value = _solve_sdr_numpy(P.numpy(force=True), eps, max_iters)
    return torch.from_numpy(V), value


def _solve_sdr_numpy(P: np.ndarray, eps: float, max_iters: int) -> tuple[np.ndarray, float]:
    """`solve_sdr` on numpy arrays, as cvxpy takes them."""
    import cvxpy as cp

    n = P.shape[0]
    scale = (
        float(np.abs(np.linalg.eigvalsh((P + P.conj().T) / 2)).max()) or 1.0
    )  # spectral norm: eigenvalues in [-1, 1]
    problem, parameter, variable = _problem(n)
    parameter.value = (P + P.conj().T) / (2 * scale)
    try:
        with warnings.catch_warnings():  # an iteration-capped solve is expected to be "inaccurate"
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            # no warm start: the result must not depend on which problems this process solved before
            problem.solve(solver=cp.SCS, warm_start=False, eps_abs=eps, eps_rel=eps, max_iters=max_iters)
    except cp.error.SolverError as error:
        raise RistoolError(f"method=ao: the SCS solver failed on the SDR ({error})") from None
    if variable.value is None or problem.status not in ("optimal", "optimal_inaccurate", "user_limit"):
        raise RistoolError(f"method=ao: the SDR could not be solved (SCS status {problem.status})")
    return np.asarray(variable.value), float(problem.value) * scale


def gaussian_randomization(V: torch.Tensor, draws: int, rng: np.random.Generator) -> torch.Tensor:
    """Unit-modulus candidates [draws + 1, n - 1] from V ([n, n], the last entry the homogenising one):
    v = U Sigma^(1/2) r with r ~ CN(0, I), z_n = exp(j arg(v_n / v_n_last)); row 0 is V's principal eigenvector.

    The draws come from the numpy generator `rng` (numpy's eigh and phases with them, so that a seed keeps its
    candidates)."""
    return torch.from_numpy(_gaussian_randomization_numpy(V.numpy(force=True), draws, rng))


def _gaussian_randomization_numpy(V: np.ndarray, draws: int, rng: np.random.Generator) -> np.ndarray:
    """`gaussian_randomization` on numpy arrays."""
    eigenvalues, U = np.linalg.eigh((V + V.conj().T) / 2)
    root = U * np.sqrt(np.clip(eigenvalues, 0.0, None))
    n = V.shape[0]
    r = (rng.standard_normal((n, draws)) + 1j * rng.standard_normal((n, draws))) / np.sqrt(2)
    vectors = np.concatenate([U[:, -1:], root @ r], axis=1).T  # [draws + 1, n]
    ratio = vectors[:, :-1] * np.conj(vectors[:, -1:])
    return np.exp(1j * np.angle(ratio))
