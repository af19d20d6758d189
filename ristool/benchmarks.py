"""The bench.csv contract, declared once: the columns of every benchmark row, where `make bench` and the other bench
targets write their tables, the rows the latency family writes for "the policy", and BENCHMARKS.md's targets that
`ristool report` sets against them. The bench families (`bench/speed.py`, `bench/latency.py`) write rows in these
columns and names; `claims.bench_targets` and `jobs.report` read them.
"""

from __future__ import annotations

import operator
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ristool.io_atomic import atomic_write_text

BENCH_COLUMNS = ("benchmark", "size", "metric", "value", "unit")
BENCH_CSV = Path("results") / "bench" / "bench.csv"
"""`make bench`'s table (`python -m ristool.bench speed`), which `ristool report` reads."""
COMPANIONS = ("quality.csv", "latency.csv")
"""Tables of the same columns that the other bench targets write beside bench.csv (`make bench-quality`, `make
bench-latency`); their rows follow bench.csv's, so that a row they share (a longer budget) is theirs."""

MOTION_TRACKING_CSV = Path("results") / "bench" / "motion" / "tracking_shares.csv"
"""The trackers' shares per channel model (`python -m ristool.bench motion --tracking`), which claim 8's rows per
channel model read (`ristool report --tracking`)."""
MOTION_TRACKING_COLUMNS = (
    "channel",
    "speed_m_s",
    "tracker",
    "warm_start",
    "update_ms",
    "draws",
    "kept",
    "kept_ci_low",
    "kept_ci_high",
    "of_optimum",
    "of_optimum_ci_low",
    "of_optimum_ci_high",
    "of_instant",
    "of_instant_ci_low",
    "of_instant_ci_high",
)
MOTION_TARGETS: dict[tuple[str, float], float] = {
    ("multiray (eq. 1)", 1.0): 0.95,
    ("los, K = 15 dB", 1.0): 0.95,
    ("los, pure LOS", 1.0): 0.95,
    ("street canyon (ray-traced)", 1.0): 0.95,
    ("los, K = 7 dB", 1.0): 0.90,
    ("rayleigh", 1.0): 0.85,
    ("multiray (eq. 1)", 3.0): 0.90,
    ("los, K = 15 dB", 3.0): 0.90,
}
"""The share of the static optimum (manifold's static rate on the same draws) that the best tracker, each update
after its own measured latency, is to keep, by channel model (`bench.motion.CHANNEL_MODELS`' names) and speed
(m/s)."""

Row = dict[str, object]


def row(benchmark: str, size: str, metric: str, value: object, unit: str) -> Row:
    """One bench.csv row (`BENCH_COLUMNS`)."""
    return dict(zip(BENCH_COLUMNS, (benchmark, size, metric, value, unit), strict=True))


def write_rows(rows: Iterable[Row], path: Path) -> pd.DataFrame:
    """`rows` as a table of `BENCH_COLUMNS`, written to `path` (CSV, atomically); the table."""
    table = pd.DataFrame(list(rows), columns=list(BENCH_COLUMNS))
    atomic_write_text(path, table.to_csv(index=False))
    return table


POLICY = "unfolded_policy"
"""The benchmark of "the policy": per setting, the fastest trained unfolded depth at `POLICY_QUALITY`."""
POLICY_SIZES = {"fig3 20 W": "fig3_20w", "fig2 2 hops 10 m": "fig2_hop2_10m"}
"""The latency family's settings whose policy rows bench.csv holds, and each one's size there."""
POLICY_QUALITY = (0.95, 0.90)  # the policy's targets: the mean and the worst draw's fraction of manifold
POLICY_UNITS = {
    "layers": "layers",
    "decision_ms_median": "ms",
    "decision_ms_worst": "ms",
    "fraction_mean": "of manifold",
    "fraction_worst": "of manifold",
    "batched_decisions_per_s": "1/s",
}
"""The policy's metrics, each with its unit."""


def policy_rows(table: pd.DataFrame) -> list[Row]:
    """bench.csv rows (`POLICY`) of "the policy" per setting of `POLICY_SIZES` in a latency table (`python -m
    ristool.bench latency --part latency`): the fastest trained unfolded entry whose mean and worst fractions meet
    POLICY_QUALITY, or, where none does, the best one by its mean."""
    rows: list[Row] = []
    for setting, size in POLICY_SIZES.items():
        trained = table[(table["setting"] == setting) & table["method"].str.fullmatch(r"unfolded L\d+ trained")]
        if trained.empty:
            continue
        mean, worst = POLICY_QUALITY
        good = trained[(trained["fraction mean"] >= mean) & (trained["fraction worst"] >= worst)]
        best = (
            good.loc[good["decision ms median"].idxmin()]
            if len(good)
            else trained.loc[trained["fraction mean"].idxmax()]
        )
        values = {
            "layers": int(str(best["method"]).split()[1][1:]),
            "decision_ms_median": best["decision ms median"],
            "decision_ms_worst": best["decision ms worst"],
            "fraction_mean": best["fraction mean"],
            "fraction_worst": best["fraction worst"],
            "batched_decisions_per_s": best["batched decisions/s"],
        }
        rows += [row(POLICY, size, metric, float(value), POLICY_UNITS[metric]) for metric, value in values.items()]
    return rows


COMPARE = {"<": operator.lt, "≤": operator.le, "≥": operator.ge}
LINEAR_SIZES = ("hop2_n128_k8", "hop2_n512_k8")  # the sum-rate cost's range of "linear in the cascade"
LINEAR_SLACK = 1.25  # "linear": the cost per realization and unit of the cascade grows at most this much over it


@dataclass(frozen=True)
class Target:
    """One row of BENCHMARKS.md's targets: bench.csv's value of (benchmark, size, metric), in `unit`, meets it when
    `value <compare> bound`; `also`: (metric, unit) of a second value of the row, shown after the first."""

    label: str
    benchmark: str
    size: str
    metric: str
    unit: str
    compare: str
    bound: float
    target: str
    size_label: str | None = None  # the size as the table shows it; None: `size`
    also: tuple[str, str] | None = None

    def met(self, value: float) -> bool:
        return bool(COMPARE[self.compare](value, self.bound))


FIG3_POLICY, FIG2_POLICY = POLICY_SIZES.values()
TARGETS = (
    Target(
        "ddpg_step (1 env step + 1 minibatch update, widths 256/256)",
        "ddpg_step", "fig3", "steps_per_s", "steps/s", "≥", 100.0, "≥ 100 steps/s",
    ),
    Target("ddpg_step", "ddpg_step", "fig2", "steps_per_s", "steps/s", "≥", 20.0, "≥ 20 steps/s", "fig2 (K = 32)"),
    Target(
        "ddpg_memory (full replay buffer of 100,000)",
        "ddpg_memory", "fig2", "peak_rss_mib", "MiB peak RSS", "<", 2e9 / 2**20, "< 2 GB", "fig2 (K = 32)",
    ),
    Target("`make reproduce`, quick profile", "reproduce", "quick", "total_wall_s", "s", "<", 900.0, "< 15 min", ""),
    Target(
        "es: 0.95 of manifold on one Fig. 3 channel",
        "es_to_quality", "fig3", "seconds_to_0.95_of_manifold", "s", "≤", 5.0, "≤ 5 s on one core",
        also=("evaluations_to_0.95_of_manifold", "reward evaluations"),
    ),
    Target("manifold", "manifold", "fig3", "s_per_realization", "s per realization", "<", 0.5, "< 0.5 s"),
    Target("ao (to convergence)", "ao", "hop1_n128_k8", "s_per_realization", "s per realization", "<", 20.0, "< 20 s"),
    Target(
        "unfolded policy: one decision at >= 0.95 of manifold (median, one thread)",
        POLICY, FIG3_POLICY, "decision_ms_median", "ms", "≤", 1.0, "≤ 1 ms", "fig3, 20 W",
        also=("fraction_mean", "of manifold"),
    ),
    Target(
        "unfolded policy: one decision at >= 0.95 of manifold (median, one thread)",
        POLICY, FIG2_POLICY, "decision_ms_median", "ms", "≤", 2.0, "≤ 2 ms", "fig2, 2 hops, 10 m",
        also=("fraction_mean", "of manifold"),
    ),
    Target(
        "unfolded policy: decisions batched (2 cores)",
        POLICY, FIG3_POLICY, "batched_decisions_per_s", "decisions/s", "≥", 10_000.0, "≥ 10,000/s", "fig3, 20 W",
    ),
)  # fmt: skip
"""BENCHMARKS.md's targets, in the order `ristool report` lists them (the sum-rate cost's row, from
`LINEAR_SIZES`, goes fourth)."""
