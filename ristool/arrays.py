"""The few operations that numpy and torch spell differently, for the maths written once for both.

The decision path of a trained policy runs on numpy arrays for one channel at a time (a small numpy operation
costs about a microsecond, a torch one several), and on torch tensors for training (autograd) and for batches
(CPU or GPU). The functions that serve both (`system_model.cascade`, `beamforming.wmmse.regularised_wmmse_step`,
`beamforming.unfolded_layers`) use the operators and methods the two libraries share (`@`, `*`, `.conj()`,
`.swapaxes`, `.sum(axis)`, `abs`) and these helpers for the rest.
"""

from __future__ import annotations

import functools
from typing import TypeVar

import numpy as np
import scipy.linalg.lapack as lapack
import torch

Array = TypeVar("Array", np.ndarray, torch.Tensor)
"""A numpy array or a torch tensor: a function typed with it takes and returns the same kind."""


def conj_t(x: Array) -> Array:
    """x^H over the last two axes."""
    return x.conj().swapaxes(-1, -2)


def amax(x: Array) -> Array:
    """The largest entry along the last axis, kept as an axis of one ([..., 1])."""
    if isinstance(x, torch.Tensor):
        return x.amax(-1, keepdim=True)
    return x.max(-1, keepdims=True)


def eye(like: Array, n: int) -> Array:
    """The n x n identity in the dtype (and on the device) of `like` (numpy: one read-only array per size)."""
    if isinstance(like, torch.Tensor):
        return torch.eye(n, dtype=like.dtype, device=like.device)
    return _numpy_eye(n, like.dtype)


@functools.lru_cache(maxsize=64)
def _numpy_eye(n: int, dtype: np.dtype) -> np.ndarray:
    identity = np.eye(n, dtype=dtype)
    identity.setflags(write=False)
    return identity


def ones(like: Array, shape: tuple[int, ...]) -> Array:
    """Ones of `shape` in the dtype (and on the device) of `like`."""
    if isinstance(like, torch.Tensor):
        return torch.ones(shape, dtype=like.dtype, device=like.device)
    return np.ones(shape, dtype=like.dtype)


_GESV = {np.dtype(np.complex64): lapack.cgesv, np.dtype(np.complex128): lapack.zgesv}


def solve(A: Array, B: Array) -> Array:
    """X with A X = B (A [..., n, n], B [..., n, k]). One numpy system goes straight to LAPACK's gesv, which
    costs a few microseconds where numpy.linalg.solve's checks cost ten."""
    if isinstance(A, torch.Tensor):
        return torch.linalg.solve(A, B)
    if A.ndim == 2 and A.dtype in _GESV and B.dtype == A.dtype:
        _, _, X, info = _GESV[A.dtype](A, B)
        if info == 0:
            return X
    return np.linalg.solve(A, B)
