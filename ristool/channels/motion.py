r"""Small-scale fading that moves: CN(0, 1) processes in time with Clarke's autocorrelation J0(2 pi f_D tau).

A sum of S plane waves per entry, each from an angle alpha_s uniform on [0, 2 pi) relative to the user's motion
and with a uniform phase phi_s (Clarke's model):

    x(t) = S^(-1/2) sum_s exp(j (2 pi f_D cos(alpha_s) t + phi_s)),   f_D = v / lambda

Over the draws of (alpha, phi), E[x(t) x(t + tau)^*] = E[exp(-j 2 pi f_D cos(alpha) tau)] = J0(2 pi f_D tau) for
any S, and x(t) tends to CN(0, 1) as S grows. A first-order Gauss-Markov process x_(t+1) = rho x_t +
sqrt(1 - rho^2) e_t with rho = J0(2 pi f_D dt) matches J0 at one interval only: its autocorrelation at k
intervals is rho^k (0.92 against J0's 0.64 at 0.5 ms, f_D = 400 Hz, dt = 0.1 ms), so a sum of sinusoids is what
keeps J0 at every lag. At speed 0 every time step is the first.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import j0

PATHS = 32
"""S, plane waves per entry: the marginal's fourth moment E|x|^4 is 2 - 1/S (2 for CN(0, 1))."""


def clarke_correlation(doppler_hz: float, lag_s: np.ndarray) -> np.ndarray:
    """J0(2 pi f_D tau): the autocorrelation of Clarke's model at lags `lag_s` (s)."""
    return j0(2.0 * math.pi * doppler_hz * np.asarray(lag_s, dtype=float))


def fading_sequence(
    rng: np.random.Generator,
    shape: tuple[int, ...],
    times_s: np.ndarray,
    doppler_hz: float,
    paths: int = PATHS,
) -> np.ndarray:
    """x [T, *shape] complex: independent unit-power Clarke processes, one per entry of `shape`, at `times_s`
    [T] (s). `doppler_hz` = f_D = v / lambda >= 0; all from `rng` (angles, then phases)."""
    if doppler_hz < 0:
        raise ValueError(f"doppler_hz: expected a number >= 0, got {doppler_hz}")
    alpha = rng.uniform(0.0, 2.0 * math.pi, (*shape, paths))
    phi = rng.uniform(0.0, 2.0 * math.pi, (*shape, paths))
    shift = 2.0 * math.pi * doppler_hz * np.cos(alpha)  # [*shape, S] rad/s
    times = np.asarray(times_s, dtype=float)
    out = np.empty((len(times), *shape), dtype=np.complex128)
    for t, time in enumerate(times):  # one step at a time: memory of one [*shape, S] array
        out[t] = np.exp(1j * (shift * time + phi)).sum(-1) / math.sqrt(paths)
    return out
