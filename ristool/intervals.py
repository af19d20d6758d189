r"""Confidence intervals on what ristool reports, the realizations (or a learner's seeds) the resampled unit.

    mean_interval(x)         the mean of x [n]: Student's t interval, mean +- t_{n-1} s / sqrt(n)
    ratio_interval(a, b)     mean(a) / mean(b) on the same draws: a paired BCa bootstrap (draw i resampled with
                             a_i and b_i together), `scipy.stats.bootstrap`
    statistic_interval(...)  any statistic of one or more paired samples (a reach of a mean curve, ...): a paired
                             bootstrap, BCa where the statistic is smooth enough for its jackknife, else percentile

Why the mean's interval is Student's t and not a bootstrap: measured on synthetic draws of known mean (400
repetitions each), at 8 draws the t interval holds the mean in 0.95 of normal samples and 0.86 of exponential
ones against BCa's 0.89 and 0.85 and the percentile bootstrap's 0.87 and 0.85; at 32-64 draws all three reach
0.92-0.96. A bootstrap of n draws knows only n values and under-covers when n is small; the t interval does not
(0.94 at 8-64 draws of a gamma of skewness 1, `mean_coverage`). The ratio of two means has no such closed form, so
it is bootstrapped, paired.

Every function takes the level (`ci.level`, 0.95 by default), the resamples (`ci.resamples`, 9,999) and a numpy
Generator (from the config's `seed`), and returns an `Interval` (NaN ends where fewer than two draws, or a
non-finite draw, leave nothing to say).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import stats

LEVEL = 0.95  # the defaults of `ci.level` and `ci.resamples`
RESAMPLES = 9_999
RESAMPLING_STREAM = 6  # the resampling's generator: (seed, RESAMPLING_STREAM), apart from every draw's


@dataclass(frozen=True)
class Interval:
    """[low, high] at `level` from `draws` draws, by `method`."""

    low: float
    high: float
    level: float
    draws: int
    method: str

    @property
    def half_width(self) -> float:
        return (self.high - self.low) / 2

    def contains(self, value: float) -> bool:
        return self.low <= value <= self.high

    def draws_for(self, width: float) -> int:
        """The draws that would bring the half-width to `width`, the spread shrinking as 1 / sqrt(n)."""
        if not (self.half_width > 0 and width > 0):
            return self.draws
        return max(self.draws, math.ceil(self.draws * (self.half_width / width) ** 2 - 1e-9))


def resampling_rng(seed: int) -> np.random.Generator:
    """The bootstrap's generator for a run of seed `seed`: the same resamples, so the same interval, every run."""
    return np.random.default_rng((seed, RESAMPLING_STREAM))


def columns(name: str, interval: Interval) -> dict[str, float]:
    """{name_ci_low, name_ci_high}: an interval as a summary's or a table's two columns."""
    return {f"{name}_ci_low": interval.low, f"{name}_ci_high": interval.high}


def _none(level: float, draws: int, method: str) -> Interval:
    return Interval(math.nan, math.nan, level, draws, method)


def mean_interval(x: np.ndarray, level: float = LEVEL) -> Interval:
    """Student's t interval of the mean of x [n]: mean +- t_{n-1, (1 + level) / 2} s / sqrt(n)."""
    x = np.asarray(x, dtype=float).reshape(-1)
    n = len(x)
    if n < 2 or not np.isfinite(x).all():
        return _none(level, n, "t")
    mean, spread = float(x.mean()), float(x.std(ddof=1)) / math.sqrt(n)
    q = float(stats.t.ppf((1 + level) / 2, n - 1))
    return Interval(mean - q * spread, mean + q * spread, level, n, "t")


def statistic_interval(
    samples: tuple[np.ndarray, ...],
    statistic: Callable[..., np.ndarray],
    rng: np.random.Generator,
    level: float = LEVEL,
    resamples: int = RESAMPLES,
) -> Interval:
    """A paired bootstrap interval of `statistic(*samples, axis=-1)`: every sample [n] resampled at the same draws.
    BCa, or the percentile interval where BCa's jackknife is degenerate (a statistic constant over the draws left
    out one at a time, or infinite for one of them)."""
    arrays = tuple(np.asarray(s, dtype=float).reshape(-1) for s in samples)
    n = len(arrays[0])
    if n < 2 or any(not np.isfinite(a).all() for a in arrays):
        return _none(level, n, "bootstrap")
    for method in ("BCa", "percentile"):
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", stats.DegenerateDataWarning)
            try:
                result = stats.bootstrap(
                    arrays,
                    statistic,
                    paired=True,
                    vectorized=True,
                    n_resamples=resamples,
                    confidence_level=level,
                    method=method,
                    random_state=rng,
                )
            except (ValueError, FloatingPointError):
                continue
        low, high = (float(v) for v in result.confidence_interval)
        if math.isfinite(low) and math.isfinite(high):
            return Interval(low, high, level, n, f"paired bootstrap, {method}")
    return _none(level, n, "bootstrap")


def _ratio_of_means(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(a, axis=axis) / np.mean(b, axis=axis)


def ratio_interval(
    a: np.ndarray,
    b: np.ndarray,
    rng: np.random.Generator,
    level: float = LEVEL,
    resamples: int = RESAMPLES,
    paired: bool = True,
) -> Interval:
    """The interval of mean(a) / mean(b): a and b [n] measured on the same draws, resampled together (`paired`),
    or (paired=False, for draws that are not the same) each resampled on its own."""
    if paired:
        return statistic_interval((a, b), _ratio_of_means, rng, level, resamples)
    a, b = (np.asarray(x, dtype=float).reshape(-1) for x in (a, b))
    if min(len(a), len(b)) < 2 or not (np.isfinite(a).all() and np.isfinite(b).all()):
        return _none(level, min(len(a), len(b)), "bootstrap")
    result = stats.bootstrap(
        (a, b),
        _ratio_of_means,
        paired=False,
        vectorized=True,
        n_resamples=resamples,
        confidence_level=level,
        method="percentile",
        random_state=rng,
    )
    low, high = (float(v) for v in result.confidence_interval)
    return Interval(low, high, level, min(len(a), len(b)), "bootstrap, unpaired, percentile")


def mean_coverage(
    draws: int, rng: np.random.Generator, level: float = LEVEL, repetitions: int = 2_000
) -> dict[str, float]:
    """The share of `repetitions` synthetic samples of `draws` draws whose `mean_interval` holds the true mean:
    normal draws N(1, 0.3^2), and skewed ones (gamma of shape 4, mean 1, skewness 1). What an interval from so few
    draws is worth, stated beside it."""
    shape = (repetitions, draws)
    samples = {"normal": rng.normal(1.0, 0.3, shape), "skewed": rng.gamma(4.0, 0.25, shape)}
    q = float(stats.t.ppf((1 + level) / 2, draws - 1))
    out = {}
    for name, x in samples.items():
        half = q * x.std(axis=1, ddof=1) / math.sqrt(draws)
        out[name] = float((np.abs(x.mean(axis=1) - 1.0) <= half).mean())
    return out


def stratified_mean_ratio_interval(
    groups: list[tuple[np.ndarray, np.ndarray]],
    rng: np.random.Generator,
    level: float = LEVEL,
    resamples: int = RESAMPLES,
) -> Interval:
    """The interval of the mean over groups g of mean(a_g) / mean(b_g) (a ratio per distance, averaged over the
    distances): the draws resampled within each group, a_g and b_g together (paired, stratified by group), and the
    percentile interval of the resampled statistic."""
    groups = [(np.asarray(a, dtype=float), np.asarray(b, dtype=float)) for a, b in groups]
    if not groups or any(len(a) < 2 or not (np.isfinite(a).all() and np.isfinite(b).all()) for a, b in groups):
        return _none(level, sum(len(a) for a, _ in groups), "bootstrap")
    total = np.zeros(resamples)
    for a, b in groups:
        index = rng.integers(0, len(a), size=(resamples, len(a)))
        with np.errstate(divide="ignore", invalid="ignore"):
            total += a[index].mean(-1) / b[index].mean(-1)
    low, high = np.quantile(total / len(groups), [(1 - level) / 2, (1 + level) / 2])
    draws = sum(len(a) for a, _ in groups)
    return Interval(float(low), float(high), level, draws, "paired bootstrap stratified by distance, percentile")


def verdict(interval: Interval, low: float = -math.inf, high: float = math.inf) -> str:
    """yes where the whole interval lies within [low, high], no where it lies wholly outside, undecided where it
    straddles an end (or is not known)."""
    if not (math.isfinite(interval.low) and math.isfinite(interval.high)):
        return "undecided"
    if low <= interval.low and interval.high <= high:
        return "yes"
    if interval.high < low or interval.low > high:
        return "no"
    return "undecided"
