"""Fig. 2: total throughput versus BS-user distance, one curve per scheme, and each scheme's 1 Gbit/s reach.

Input: the rows of a Fig. 2 sweep (`results.parquet`), columns method, hop, distance_m, throughput_bps (one row per
channel draw). A curve is the mean over draws; its band is the mean's 95 % interval at each distance (Student's t
over the draws, `intervals.mean_interval`). A reach's interval comes from the draws resampled at every distance
at once and the reach of each resampled mean curve recomputed (`reach_interval`). One colour per method, one line
style per hop count.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ristool import intervals
from ristool.config.schema import METHODS
from ristool.figures.styles import hop_style, method_colours

THRESHOLD_BPS = 1e9
COLUMNS = ("method", "hop", "distance_m", "throughput_bps")


def scheme_label(method: str, hop: int) -> str:
    name = METHODS[method].label if method in METHODS else method
    return name if method == "zf" or hop == 0 else f"{name}, {hop}-hop"


RESAMPLES = 1_999  # a reach's bootstrap: each resample a whole mean curve, its reach found again


def curves(table: pd.DataFrame) -> pd.DataFrame:
    """Per (method, hop, distance_m): draws and mean of the throughput (bit/s), and the mean's interval ci_low,
    ci_high (`intervals.mean_interval`, `intervals.LEVEL`)."""
    grouped = table.groupby(["method", "hop", "distance_m"])["throughput_bps"]
    out = grouped.agg(draws="size", mean="mean")
    bounds = grouped.apply(lambda x: intervals.mean_interval(x.to_numpy()))
    out["ci_low"] = [b.low for b in bounds]
    out["ci_high"] = [b.high for b in bounds]
    return out.reset_index()


def reaches_m(
    distance_m: np.ndarray, throughput_bps: np.ndarray, threshold: float = THRESHOLD_BPS
) -> tuple[np.ndarray, np.ndarray]:
    """For each curve of throughput_bps [B, D] over distance_m [D] (ascending): the distance at which it first
    falls below `threshold`, interpolated linearly in distance and log-throughput between grid points, and
    whether it is censored (never below on the grid: the last distance is given); NaN where it is below already
    at the first distance. ([B] reaches in m, [B] censored.)"""
    d, t = np.asarray(distance_m, float), np.asarray(throughput_bps, float)
    below = t < threshold
    censored: np.ndarray = np.asarray(~below.any(-1))
    i = below.argmax(-1)
    reach = np.where(censored, d[-1], np.nan)
    found = ~censored & (i > 0)
    rows = np.flatnonzero(found)
    y0, y1 = np.log(t[rows, i[rows] - 1]), np.log(np.maximum(t[rows, i[rows]], 1e-300))
    fraction = (y0 - np.log(threshold)) / (y0 - y1)
    reach[rows] = d[i[rows] - 1] + fraction * (d[i[rows]] - d[i[rows] - 1])
    return reach, censored


def reach_m(distance_m: np.ndarray, throughput_bps: np.ndarray, threshold: float = THRESHOLD_BPS) -> tuple[float, bool]:
    """The reach of one curve (`reaches_m`): (distance, censored)."""
    order = np.argsort(distance_m)
    reach, censored = reaches_m(np.asarray(distance_m, float)[order], np.asarray(throughput_bps, float)[order][None])
    return float(reach[0]), bool(censored[0])


def resampled_reaches(
    scheme_rows: pd.DataFrame, rng: np.random.Generator, resamples: int = RESAMPLES
) -> tuple[np.ndarray, np.ndarray]:
    """The reach of `resamples` mean curves, each of the draws resampled at every distance of one scheme's rows
    (distance_m, throughput_bps): ([resamples] reaches, [resamples] censored)."""
    distances = np.sort(scheme_rows["distance_m"].unique())
    means = np.empty((resamples, len(distances)))
    for j, d in enumerate(distances):
        x = scheme_rows.loc[scheme_rows["distance_m"] == d, "throughput_bps"].to_numpy(float)
        means[:, j] = x[rng.integers(0, len(x), size=(resamples, len(x)))].mean(-1)
    return reaches_m(distances, means)


def reach_interval(
    reach: np.ndarray, censored: np.ndarray, level: float = intervals.LEVEL
) -> tuple[float, float, bool]:
    """(low, high, high_censored): the percentile interval of resampled reaches; high_censored where more than
    the upper tail's share of the resamples never fell below the threshold (the interval then runs beyond the
    grid)."""
    tail = (1 - level) / 2
    low, high = np.nanquantile(reach, [tail, 1 - tail]) if np.isfinite(reach).any() else (np.nan, np.nan)
    return float(low), float(high), bool(censored.mean() > tail)


def scheme_resamples(table: pd.DataFrame) -> dict[tuple[str, int], tuple[np.ndarray, np.ndarray]]:
    """Per scheme (method, hop): its resampled reaches (`resampled_reaches`), the schemes in turn from one
    generator seeded 0, so that a table gives the same intervals every time."""
    rng = np.random.default_rng(0)
    keys = sorted({(str(m), int(h)) for m, h in zip(table["method"], table["hop"], strict=True)})
    return {(m, h): resampled_reaches(table[(table["method"] == m) & (table["hop"] == h)], rng) for m, h in keys}


def reach_table(
    table: pd.DataFrame, resamples: dict[tuple[str, int], tuple[np.ndarray, np.ndarray]] | None = None
) -> pd.DataFrame:
    """Per scheme: the 1 Gbit/s reach of its mean curve, its interval (`reach_interval` of `resamples`, from
    `scheme_resamples` where not given), and the draws per point."""
    resamples = scheme_resamples(table) if resamples is None else resamples
    rows = []
    for (method, hop), group in curves(table).groupby(["method", "hop"]):
        reach, censored = reach_m(group["distance_m"].to_numpy(), group["mean"].to_numpy())
        low, high, high_censored = reach_interval(*resamples[(str(method), int(hop))])
        rows.append(
            {
                "scheme": scheme_label(method, int(hop)),
                "method": method,
                "hop": int(hop),
                "reach_1gbps_m": reach,
                "censored": censored,
                "reach_ci_low_m": low,
                "reach_ci_high_m": high,
                "reach_ci_high_censored": high_censored,
                "draws_per_point": int(group["draws"].min()),
            }
        )
    reach = pd.DataFrame(rows)
    order = {name: i for i, name in enumerate(METHODS)}  # the method table's order, then by hop
    return reach.sort_values(["method", "hop"], key=lambda s: s.map(order) if s.name == "method" else s)


def render(table: pd.DataFrame) -> tuple[Figure, pd.DataFrame]:
    figure = Figure(figsize=(7.0, 4.8), layout="constrained")
    ax = figure.add_subplot()
    reach = draw_throughput(ax, table)
    data = curves(table)
    low, high = int(data["draws"].min()), int(data["draws"].max())
    draws = f"{low}" if low == high else f"{low} to {high}"
    ax.set_title(
        f"Throughput versus distance: mean over {draws} channel draws per point, band its "
        f"{intervals.LEVEL:.0%} interval;\n"
        "markers: where the mean falls to 1 Gbit/s (legend: the 1 Gbit/s reach)",
        fontsize=9,
    )
    return figure, reach


def draw_throughput(ax: Axes, table: pd.DataFrame) -> pd.DataFrame:
    """Every scheme's mean throughput against distance on `ax` (a curve, its band, its reach marked) in the
    figures' colours and line styles; the reach table (`reach_table`)."""
    data = curves(table)
    reach = reach_table(table).set_index(["method", "hop"])
    colours = method_colours(list(reach.reset_index()["method"]))
    for _, row in reach.reset_index().iterrows():
        group = data[(data["method"] == row["method"]) & (data["hop"] == row["hop"])].sort_values("distance_m")
        where = "beyond" if row["censored"] else "to"
        reach_text = "n/a" if np.isnan(row["reach_1gbps_m"]) else f"{where} {row['reach_1gbps_m']:.1f} m"
        (line,) = ax.plot(
            group["distance_m"],
            group["mean"] / 1e9,
            marker="o",
            markersize=3,
            color=colours[row["method"]],
            linestyle=hop_style(int(row["hop"])),
            label=f"{row['scheme']} ({reach_text})",
        )
        band = group["ci_low"].clip(lower=1e-3 * group["mean"]) / 1e9, group["ci_high"] / 1e9
        ax.fill_between(group["distance_m"], *band, color=line.get_color(), alpha=0.15)
        if not row["censored"] and np.isfinite(row["reach_1gbps_m"]):
            ax.plot([row["reach_1gbps_m"]], [THRESHOLD_BPS / 1e9], marker="v", color=line.get_color(), markersize=8)
    ax.axhline(THRESHOLD_BPS / 1e9, color="0.4", linestyle=":", linewidth=1)
    ax.set_yscale("log")
    ax.set_xlabel("BS-user distance (m)")
    ax.set_ylabel("total throughput (Gbit/s)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return reach.reset_index()
