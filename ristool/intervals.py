r"""Confidence intervals on what ristool reports, the realizations (or a learner's seeds) the resampled unit.

    mean_interval(x)         the mean of x [n]: Student's t interval, mean +- t_{n-1} s / sqrt(n)
    nonnegative_interval(x)  the mean of a quantity >= 0 (a rate): the t interval intersected with [0, inf), none
                             from fewer than `MIN_DRAWS` draws (what the summaries print)
    ratio_interval(a, b)     mean(a) / mean(b) on the same draws: from `FEW` draws on a paired BCa bootstrap (draw
                             i resampled with a_i and b_i together), `scipy.stats.bootstrap`; from fewer, the
                             ratio estimator's Student interval R +- t_{n-1} s(a - R b) / (sqrt(n) mean(b))
    statistic_interval(...)  any statistic of one or more paired samples (a reach of a mean curve, ...): a paired
                             bootstrap, BCa where the statistic is smooth enough for its jackknife, else percentile
    difference_interval(a, b) mean(a) - mean(b) of two independent samples (a learner's seeds at two powers):
                             Welch's t interval
    coverage(method, n)      the measured share of synthetic samples of n draws whose interval of that method holds
                             the truth: what an interval from fewer than `FEW` draws is worth, stated beside it

Why the mean's interval is Student's t and not a bootstrap: measured on synthetic draws of known mean (400
repetitions each), at 8 draws the t interval holds the mean in 0.95 of normal samples and 0.86 of exponential
ones against BCa's 0.89 and 0.85 and the percentile bootstrap's 0.87 and 0.85; at 32-64 draws all three reach
0.92-0.96. A bootstrap of n draws knows only n values and under-covers when n is small; the t interval does not
(0.94 at 8-64 draws of a gamma of skewness 1, `mean_coverage`). The same holds for a ratio of two methods' means
on the same draws (`coverage("ratio", n)`, 2,000 synthetic samples, pairs correlated as two methods' rates are):
the paired BCa bootstrap holds the true ratio in 0.78 / 0.84 / 0.88 / 0.90 of samples of 4 / 6 / 8 / 16 draws
and 0.92 at 32, the ratio estimator's t interval in 0.93-0.94 / 0.93-0.94 / 0.94-0.95 / 0.94 and 0.94-0.95 at 31.
So a ratio from fewer than `FEW` draws takes the t interval, and from more the bootstrap, which needs no normal
approximation where there are draws enough to resample.

Every function takes the level (`ci.level`, 0.95 by default), the resamples (`ci.resamples`, 9,999) and a numpy
Generator (from the config's `seed`), and returns an `Interval` (NaN ends where fewer than two draws, or a
non-finite draw, leave nothing to say).
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import stats

LEVEL = 0.95  # the defaults of `ci.level` and `ci.resamples`
RESAMPLES = 9_999
RESAMPLING_STREAM = 6  # the resampling's generator: (seed, RESAMPLING_STREAM), apart from every draw's
FEW = 32  # rows from fewer draws than this have their interval's measured coverage stated beside them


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

    def text(self, digits: int = 3) -> str:
        """'[low, high]' to `digits` decimals ('' where the interval is not known), as a table writes it beside
        its mean."""
        if not (math.isfinite(self.low) and math.isfinite(self.high)):
            return ""
        return f"[{self.low:.{digits}f}, {self.high:.{digits}f}]"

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


MIN_DRAWS = 4
"""The fewest draws a summary gives an interval from: Student's quantile t_{n-1, 0.975} is 12.7 at 2 draws and
4.3 at 3, an interval many times the spread that decides nothing; from 4 draws it is 3.2 (2.0 at 64)."""


def few_draws(draws: int) -> str | None:
    """Why a summary of `draws` draws gives no interval, or None where it gives one (`MIN_DRAWS`)."""
    if draws >= MIN_DRAWS:
        return None
    return f"none from {draws} draw{'s' if draws != 1 else ''}: an interval needs at least {MIN_DRAWS}"


def nonnegative_interval(x: np.ndarray, level: float = LEVEL) -> Interval:
    """The interval of the mean of a quantity that is never negative (a rate, a throughput, a ratio of rates) x
    [n]: Student's t interval (`mean_interval`) intersected with [0, inf). The mean lies in [0, inf), so the
    intersection holds it whenever the t interval does: the same coverage, and no end below 0. None (NaN ends)
    from fewer than `MIN_DRAWS` draws (`few_draws`)."""
    return nonnegative(mean_interval(x, level))


def nonnegative(interval: Interval) -> Interval:
    """An interval of a quantity >= 0 as a summary gives it: intersected with [0, inf) (an end NaN stays NaN),
    none (NaN ends) from fewer than `MIN_DRAWS` draws."""
    if interval.draws < MIN_DRAWS:
        return _none(interval.level, interval.draws, interval.method)
    return Interval(max(interval.low, 0.0), max(interval.high, 0.0), interval.level, interval.draws, interval.method)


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


def ratio_t_interval(a: np.ndarray, b: np.ndarray, level: float = LEVEL) -> Interval:
    """The ratio estimator's Student interval of R = mean(a) / mean(b), a and b [n] on the same draws:
    R +- t_{n-1, (1 + level) / 2} s(e) / (sqrt(n) mean(b)), e_i = a_i - R b_i (the delta method's residuals)."""
    a, b = (np.asarray(x, dtype=float).reshape(-1) for x in (a, b))
    n = len(a)
    if n < 2 or not (np.isfinite(a).all() and np.isfinite(b).all()) or not b.mean() > 0:
        return _none(level, n, "ratio t")
    ratio = float(a.mean() / b.mean())
    spread = float((a - ratio * b).std(ddof=1)) / (math.sqrt(n) * float(b.mean()))
    q = float(stats.t.ppf((1 + level) / 2, n - 1))
    return Interval(ratio - q * spread, ratio + q * spread, level, n, "ratio t")


def ratio_method(draws: int) -> str:
    """The method `ratio_interval` takes for a paired ratio of `draws` draws (its `Interval.method`, the
    bootstrap's where BCa is not degenerate): what a table's stored interval ends were made by."""
    return "ratio t" if draws < FEW else "paired bootstrap, BCa"


def ratio_interval(
    a: np.ndarray,
    b: np.ndarray,
    rng: np.random.Generator,
    level: float = LEVEL,
    resamples: int = RESAMPLES,
    paired: bool = True,
) -> Interval:
    """The interval of mean(a) / mean(b): a and b [n] measured on the same draws (`paired`): from `FEW` draws the
    paired bootstrap (`statistic_interval`), from fewer the ratio estimator's t interval (`ratio_t_interval`, the
    better coverage there, module docstring); paired=False, for draws that are not the same: each resampled on
    its own, percentile."""
    if paired:
        if len(np.asarray(a).reshape(-1)) < FEW:
            return ratio_t_interval(a, b, level)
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


def difference_interval(a: np.ndarray, b: np.ndarray, level: float = LEVEL) -> Interval:
    """Welch's t interval of mean(a) - mean(b), a [n] and b [m] independent (no pairing):
    d +- t_nu sqrt(s_a^2 / n + s_b^2 / m), nu the Welch-Satterthwaite degrees of freedom."""
    a, b = (np.asarray(x, dtype=float).reshape(-1) for x in (a, b))
    n, m = len(a), len(b)
    if min(n, m) < 2 or not (np.isfinite(a).all() and np.isfinite(b).all()):
        return _none(level, min(n, m), "Welch t")
    va, vb = a.var(ddof=1) / n, b.var(ddof=1) / m
    d, spread = float(a.mean() - b.mean()), math.sqrt(va + vb)
    if spread == 0:
        return Interval(d, d, level, min(n, m), "Welch t")
    nu = (va + vb) ** 2 / (va**2 / (n - 1) + vb**2 / (m - 1))
    q = float(stats.t.ppf((1 + level) / 2, nu))
    return Interval(d - q * spread, d + q * spread, level, min(n, m), "Welch t")


COVERAGE_REPETITIONS = 2_000  # synthetic samples per measured coverage
COVERAGE_RESAMPLES = 999  # a bootstrap's resamples when its coverage is measured (the interval's own use more)
RATIO = 0.9  # the true ratio of means of the synthetic pairs a = RATIO b u, E[u] = 1


@functools.cache
def coverage(method: str, draws: int, level: float = LEVEL) -> tuple[float, float]:
    """(normal, skewed): the share of `COVERAGE_REPETITIONS` synthetic samples of `draws` draws whose interval
    holds the truth, from one generator seeded by `draws` (the same numbers every call). `method` "t": the
    mean's Student interval (`mean_coverage`); "percentile": the percentile bootstrap of the mean (what the
    resampled reaches' intervals rest on); "ratio": the interval `ratio_interval` takes at `draws` of a ratio
    of means on the same draws, on pairs b ~ |N(1, 0.3^2)| or gamma(4, 1/4), a = RATIO b u with u lognormal of
    mean 1 and spread 0.1 (two methods' rates on the same channels: strongly correlated), the truth RATIO."""
    rng = np.random.default_rng((RESAMPLING_STREAM, draws))
    if method == "t":
        measured = mean_coverage(draws, rng, level, COVERAGE_REPETITIONS)
        return measured["normal"], measured["skewed"]
    if method == "percentile":  # the percentile bootstrap of a mean: what a reach's resampled interval is worth
        out = []
        for x in (rng.normal(1.0, 0.3, shape := (COVERAGE_REPETITIONS, draws)), rng.gamma(4.0, 0.25, shape)):
            index = rng.integers(0, draws, size=(COVERAGE_RESAMPLES, draws))
            hits = 0
            for part in np.array_split(x, 10):  # [repetitions / 10, resamples, draws] at a time
                low, high = np.quantile(part[:, index].mean(-1), [(1 - level) / 2, (1 + level) / 2], axis=-1)
                hits += int(((low <= 1.0) & (1.0 <= high)).sum())
            out.append(hits / COVERAGE_REPETITIONS)
        return out[0], out[1]
    if method != "ratio":
        raise ValueError(f"coverage: no measurement for intervals of method {method!r}")
    shape = (COVERAGE_REPETITIONS, draws)
    out = []
    for b in (np.abs(rng.normal(1.0, 0.3, shape)) + 1e-3, rng.gamma(4.0, 0.25, shape)):
        a = RATIO * b * rng.lognormal(-0.005, 0.1, shape)
        if draws < FEW:
            ratio = a.mean(-1) / b.mean(-1)
            spread = (a - ratio[:, None] * b).std(-1, ddof=1) / (math.sqrt(draws) * b.mean(-1))
            half = float(stats.t.ppf((1 + level) / 2, draws - 1)) * spread
            out.append(float((np.abs(ratio - RATIO) <= half).mean()))
            continue
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", stats.DegenerateDataWarning)
            result = stats.bootstrap(
                (a, b),
                _ratio_of_means,
                paired=True,
                vectorized=True,
                axis=-1,
                n_resamples=COVERAGE_RESAMPLES,
                confidence_level=level,
                method="BCa",
                random_state=rng,
            )
        low, high = result.confidence_interval
        out.append(float(((low <= RATIO) & (RATIO <= high)).mean()))
    return out[0], out[1]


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
