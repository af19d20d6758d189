r"""Small-scale fading that moves: CN(0, 1) processes in time with Clarke's autocorrelation J0(2 pi f_D tau).

A sum of S plane waves per entry, each from an angle alpha_s uniform on [0, 2 pi) relative to the user's motion
and with a uniform phase phi_s (Clarke's model):

    x(t) = S^(-1/2) sum_s exp(j (2 pi f_D cos(alpha_s) t + phi_s)),   f_D = v / lambda

Over the draws of (alpha, phi), E[x(t) x(t + tau)^*] = E[exp(-j 2 pi f_D cos(alpha) tau)] = J0(2 pi f_D tau) for
any S, and x(t) tends to CN(0, 1) as S grows. A first-order Gauss-Markov process x_(t+1) = rho x_t +
sqrt(1 - rho^2) e_t with rho = J0(2 pi f_D dt) matches J0 at one interval only: its autocorrelation at k
intervals is rho^k (0.92 against J0's 0.64 at 0.5 ms, f_D = 400 Hz, dt = 0.1 ms), so a sum of sinusoids is what
keeps J0 at every lag. At speed 0 every time step is the first.

`continued_fading` starts such a process at a given draw (a static channel's), so that a moving sequence begins
with the static channel exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import j0

from ristool.channels.streams import Rng

PATHS = 32
"""S, plane waves per entry: the marginal's fourth moment E|x|^4 is 2 - 1/S (2 for CN(0, 1))."""


def clarke_correlation(doppler_hz: float, lag_s: np.ndarray) -> np.ndarray:
    """J0(2 pi f_D tau): the autocorrelation of Clarke's model at lags `lag_s` (s)."""
    return j0(2.0 * math.pi * doppler_hz * np.asarray(lag_s, dtype=float))


@dataclass(frozen=True)
class ClarkeProcess:
    """Independent unit-power Clarke processes, one per entry of `shape`: each entry's S Doppler shifts
    2 pi f_D cos(alpha_s) (rad/s) and phases phi_s, [*shape, S], and the value y(0) [*shape]."""

    shift_rad_s: np.ndarray
    phase_rad: np.ndarray
    start: np.ndarray

    @classmethod
    def draw(cls, rng: Rng, shape: tuple[int, ...], doppler_hz: float, paths: int = PATHS) -> ClarkeProcess:
        """The angles alpha, then the phases phi, from `rng`; `doppler_hz` = f_D = v / lambda >= 0."""
        if doppler_hz < 0:
            raise ValueError(f"doppler_hz: expected a number >= 0, got {doppler_hz}")
        alpha = rng.uniform(0.0, 2.0 * math.pi, (*shape, paths))
        phi = rng.uniform(0.0, 2.0 * math.pi, (*shape, paths))
        return cls(2.0 * math.pi * doppler_hz * np.cos(alpha), phi, np.exp(1j * phi).sum(-1) / math.sqrt(paths))

    def at(self, time_s: float) -> np.ndarray:
        """y(t) [*shape] complex at `time_s` (s)."""
        paths = self.phase_rad.shape[-1]
        return np.exp(1j * (self.shift_rad_s * time_s + self.phase_rad)).sum(-1) / math.sqrt(paths)


def fading_sequence(
    rng: np.random.Generator,
    shape: tuple[int, ...],
    times_s: np.ndarray,
    doppler_hz: float,
    paths: int = PATHS,
) -> np.ndarray:
    """x [T, *shape] complex: independent unit-power Clarke processes, one per entry of `shape`, at `times_s`
    [T] (s) (`ClarkeProcess`, all from `rng`)."""
    process = ClarkeProcess.draw(rng, shape, doppler_hz, paths)
    return np.stack([process.at(float(t)) for t in np.asarray(times_s, dtype=float)])  # one time at a time


def continued_fading(x0: np.ndarray, process: ClarkeProcess, doppler_hz: float, time_s: float) -> np.ndarray:
    r"""x(t) [*shape]: a fading process that starts at the given draw x0 (CN(0, 1) entries) and keeps Clarke's
    autocorrelation, from an independent Clarke process y (`process`):

        x(t) = a(t) x0 + y(t) - a(t) y(0),   a(t) = J0(2 pi f_D t)

    E[x(t) x(s)^*] = a(t) a(s) + J0(2 pi f_D (t - s)) - a(s) a(t) - a(t) a(s) + a(t) a(s) = J0(2 pi f_D (t - s)):
    stationary with Clarke's correlation at every pair of times, and x(0) = x0 exactly, so a static draw is
    the first step of its own moving sequence. At f_D = 0, x(t) = x0 for every t."""
    a = float(clarke_correlation(doppler_hz, np.asarray(time_s)))
    return a * (x0 - process.start) + process.at(time_s)
