"""Fig. 2: total throughput versus BS-user distance, one curve per scheme, and each scheme's 1 Gbit/s reach.

Input: the rows of a Fig. 2 sweep (`results.parquet`), columns method, hop, distance_m, throughput_bps (one row per
channel draw). A curve is the mean over draws; its band spans the 10th to 90th percentile of the draws.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ristool.config.schema import METHODS

THRESHOLD_BPS = 1e9
COLUMNS = ("method", "hop", "distance_m", "throughput_bps")


def scheme_label(method: str, hop: int) -> str:
    name = METHODS[method].label if method in METHODS else method
    return name if method == "zf" or hop == 0 else f"{name}, {hop}-hop"


def curves(table: pd.DataFrame) -> pd.DataFrame:
    """Per (method, hop, distance_m): draws, mean, p10 and p90 of the throughput (bit/s)."""
    grouped = table.groupby(["method", "hop", "distance_m"])["throughput_bps"]
    out = grouped.agg(draws="size", mean="mean", p10=lambda x: x.quantile(0.1), p90=lambda x: x.quantile(0.9))
    return out.reset_index()


def reach_m(distance_m: np.ndarray, throughput_bps: np.ndarray, threshold: float = THRESHOLD_BPS) -> tuple[float, bool]:
    """The distance at which the curve first falls below `threshold`, interpolated linearly in distance and
    log-throughput between grid points. Returns (distance, censored): censored when it never falls below
    (the last distance is returned); NaN when it is below already at the first distance."""
    order = np.argsort(distance_m)
    d, t = np.asarray(distance_m, float)[order], np.asarray(throughput_bps, float)[order]
    below = np.flatnonzero(t < threshold)
    if below.size == 0:
        return float(d[-1]), True
    i = int(below[0])
    if i == 0:
        return float("nan"), False
    y0, y1 = np.log(t[i - 1]), np.log(max(t[i], 1e-300))
    fraction = (y0 - np.log(threshold)) / (y0 - y1)
    return float(d[i - 1] + fraction * (d[i] - d[i - 1])), False


def reach_table(table: pd.DataFrame) -> pd.DataFrame:
    """Per scheme: the 1 Gbit/s reach of its mean curve, and the draws per point."""
    rows = []
    for (method, hop), group in curves(table).groupby(["method", "hop"]):
        reach, censored = reach_m(group["distance_m"].to_numpy(), group["mean"].to_numpy())
        rows.append(
            {
                "scheme": scheme_label(method, int(hop)),
                "method": method,
                "hop": int(hop),
                "reach_1gbps_m": reach,
                "censored": censored,
                "draws_per_point": int(group["draws"].min()),
            }
        )
    reach = pd.DataFrame(rows)
    order = {name: i for i, name in enumerate(METHODS)}  # the method table's order, then by hop
    return reach.sort_values(["method", "hop"], key=lambda s: s.map(order) if s.name == "method" else s)


def render(table: pd.DataFrame) -> tuple[Figure, pd.DataFrame]:
    data = curves(table)
    reach = reach_table(table).set_index(["method", "hop"])
    figure = Figure(figsize=(7.0, 4.8), layout="constrained")
    ax = figure.add_subplot()
    for _, row in reach.reset_index().iterrows():
        group = data[(data["method"] == row["method"]) & (data["hop"] == row["hop"])].sort_values("distance_m")
        where = "beyond" if row["censored"] else "to"
        reach_text = "n/a" if np.isnan(row["reach_1gbps_m"]) else f"{where} {row['reach_1gbps_m']:.1f} m"
        (line,) = ax.plot(
            group["distance_m"], group["mean"] / 1e9, marker="o", markersize=3, label=f"{row['scheme']} ({reach_text})"
        )
        ax.fill_between(group["distance_m"], group["p10"] / 1e9, group["p90"] / 1e9, color=line.get_color(), alpha=0.15)
        if not row["censored"] and np.isfinite(row["reach_1gbps_m"]):
            ax.plot([row["reach_1gbps_m"]], [THRESHOLD_BPS / 1e9], marker="v", color=line.get_color(), markersize=8)
    ax.axhline(THRESHOLD_BPS / 1e9, color="0.4", linestyle=":", linewidth=1)
    ax.set_yscale("log")
    ax.set_xlabel("BS-user distance (m)")
    ax.set_ylabel("total throughput (Gbit/s)")
    low, high = int(data["draws"].min()), int(data["draws"].max())
    draws = f"{low}" if low == high else f"{low} to {high}"
    ax.set_title(
        f"Throughput versus distance: mean over {draws} channel draws per point, band 10th-90th percentile;\n"
        "markers: where the mean falls to 1 Gbit/s (legend: the 1 Gbit/s reach)",
        fontsize=9,
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return figure, reach.reset_index()
