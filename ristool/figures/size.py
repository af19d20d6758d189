"""Reach against surface size: each scheme's 1 Gbit/s reach, and its throughput at 10 m and 20 m, against the
number of elements N of every RIS, plane against spherical wavefronts (`channel.wavefront`) side by side.

Input: the rows of a sweep over `elements` (and `distance`, and optionally `channel.wavefront`), columns method,
hop, distance_m, throughput_bps, elements. Per (wavefront, scheme, N) the reach of the mean curve over distance is
found as in Fig. 2 (`throughput.reach_m`); rows without a `channel.wavefront` column are plane-wave (or Rayleigh)
draws. Where both wavefronts were swept, `spherical_over_plane` compares them on the same draws (the two forms
share every random number, `channels.draw`):

    reach_ratio = reach(spherical) / reach(plane),   at_10m_ratio, at_20m_ratio  likewise for the throughput

(no reach ratio where either reach lies beyond the distance grid). `ratio_intervals` gives each ratio's interval
at `intervals.LEVEL` on the same draws: the throughputs' paired by seed and realization
(`intervals.ratio_interval`), the reaches' from the two wavefronts' mean curves resampled at the same draws (one
generator seeded 0 for each, so that both take the same indices) and the percentile interval of their ratio.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import FixedLocator, NullFormatter

from ristool import intervals
from ristool.figures.styles import method_colours
from ristool.figures.throughput import (
    THRESHOLD_BPS,
    curves,
    reach_interval,
    reach_m,
    resampled_reaches,
    scheme_label,
)

COLUMNS = ("method", "hop", "distance_m", "throughput_bps", "elements")
WAVEFRONT = "channel.wavefront"
AT_M = (10.0, 20.0)  # the distances whose throughput the figure also draws
KEYS = ("scheme", "method", "hop", "elements")


def _with_wavefront(table: pd.DataFrame) -> pd.DataFrame:
    """The rows with a `wavefront` column (plane where the sweep did not set one) and ZF's hop as 0."""
    wavefront = table[WAVEFRONT].fillna("plane") if WAVEFRONT in table.columns else "plane"
    return table.assign(wavefront=wavefront, hop=np.where(table["method"] == "zf", 0, table["hop"]))


def size_table(table: pd.DataFrame) -> pd.DataFrame:
    """Per (wavefront, method, hop, elements): the 1 Gbit/s reach (m), whether it is censored (beyond the
    distance grid), the mean throughput (Gbit/s) at 10 m and 20 m (NaN off the grid), and the draws per point;
    each with its interval at `intervals.LEVEL` (the reach's from the draws resampled at every distance at once,
    `throughput.reach_interval`, a generator seeded 0; the throughputs' Student intervals)."""
    rows = []
    data = _with_wavefront(table)
    rng = np.random.default_rng(0)
    for (wavefront, elements), part in data.groupby(["wavefront", "elements"]):
        for (method, hop), curve in curves(part).groupby(["method", "hop"]):
            curve = curve.sort_values("distance_m")
            reach, censored = reach_m(curve["distance_m"].to_numpy(), curve["mean"].to_numpy())
            scheme_rows = part[(part["method"] == method) & (part["hop"] == hop)]
            low, high, high_censored = reach_interval(*resampled_reaches(scheme_rows, rng))
            at = dict(zip(curve["distance_m"].astype(float), curve["mean"] / 1e9, strict=True))
            spans = {
                float(d): (lo / 1e9, hi / 1e9)
                for d, lo, hi in zip(curve["distance_m"], curve["ci_low"], curve["ci_high"], strict=True)
            }
            rows.append(
                {
                    "wavefront": wavefront,
                    "scheme": scheme_label(method, int(hop)),
                    "method": method,
                    "hop": int(hop),
                    "elements": int(elements),
                    "reach_1gbps_m": reach,
                    "censored": censored,
                    "reach_ci_low_m": low,
                    "reach_ci_high_m": high,
                    "reach_ci_high_censored": high_censored,
                    **{f"at_{d:g}m_gbps": at.get(d, np.nan) for d in AT_M},
                    **{f"at_{d:g}m_gbps_ci_low": spans.get(d, (np.nan, np.nan))[0] for d in AT_M},
                    **{f"at_{d:g}m_gbps_ci_high": spans.get(d, (np.nan, np.nan))[1] for d in AT_M},
                    "draws_per_point": int(curve["draws"].min()),
                }
            )
    return pd.DataFrame(rows).sort_values(["wavefront", "method", "hop", "elements"], ignore_index=True)


def spherical_over_plane(sizes: pd.DataFrame) -> pd.DataFrame:
    """Per (scheme, elements) swept with both wavefronts: spherical's reach and throughputs over plane's."""
    keys = list(KEYS)
    columns = ["reach_1gbps_m", *(f"at_{d:g}m_gbps" for d in AT_M)]
    plane = sizes[sizes["wavefront"] == "plane"].set_index(keys)
    spherical = sizes[sizes["wavefront"] == "spherical"].set_index(keys)
    both = plane.index.intersection(spherical.index)
    ratio = spherical.loc[both, columns] / plane.loc[both, columns]
    censored = plane.loc[both, "censored"].astype(bool) | spherical.loc[both, "censored"].astype(bool)
    ratio.loc[censored, "reach_1gbps_m"] = np.nan  # a reach beyond the grid has no ratio
    ratio.columns = ["reach_ratio", *(f"at_{d:g}m_ratio" for d in AT_M)]
    return ratio.reset_index()


DRAW = ["seed", "realization"]  # the columns that pair the two wavefronts' rows of one draw


def _paired_rows(rows: pd.DataFrame) -> pd.DataFrame:
    """One scheme's rows at one N, ordered so that the two wavefronts' draws line up: by distance and draw."""
    keys = ["distance_m", *[c for c in DRAW if c in rows.columns]]
    return rows.sort_values(keys, kind="stable")


def ratio_intervals(table: pd.DataFrame) -> pd.DataFrame:
    """Per (scheme, elements) swept with both wavefronts: the intervals of `spherical_over_plane`'s ratios
    (`reach_ratio_ci_low`, `_ci_high`, and likewise at each of `AT_M`), on the same draws (module docstring)."""
    data = _with_wavefront(table)
    out = []
    keys = [c for c in DRAW if c in data.columns]
    for (method, hop, elements), rows in data.groupby(["method", "hop", "elements"]):
        plane, spherical = (_paired_rows(rows[rows["wavefront"] == w]) for w in ("plane", "spherical"))
        if plane.empty or spherical.empty:
            continue
        row = {"scheme": scheme_label(method, int(hop)), "method": method, "hop": int(hop), "elements": int(elements)}
        rng = np.random.default_rng(0)
        for d in AT_M:
            top, bottom = (x[np.isclose(x["distance_m"], d)] for x in (spherical, plane))
            if keys:
                both = top.merge(bottom, on=keys, suffixes=("_s", "_p"))
                span = intervals.ratio_interval(both["throughput_bps_s"], both["throughput_bps_p"], rng)
            else:
                span = intervals.ratio_interval(top["throughput_bps"], bottom["throughput_bps"], rng, paired=False)
            row.update(intervals.columns(f"at_{d:g}m_ratio", span))
        (top_reach, top_censored), (bottom_reach, bottom_censored) = (
            resampled_reaches(x, np.random.default_rng(0)) for x in (spherical, plane)
        )
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(top_censored | bottom_censored, np.nan, top_reach / bottom_reach)
        tail = (1 - intervals.LEVEL) / 2
        known = np.isfinite(ratio).mean() > 1 - tail  # censored in more than the tail: no interval
        low, high = np.nanquantile(ratio, [tail, 1 - tail]) if known else (np.nan, np.nan)
        row.update({"reach_ratio_ci_low": float(low), "reach_ratio_ci_high": float(high)})
        out.append(row)
    return pd.DataFrame(out)


def render(table: pd.DataFrame) -> tuple[Figure, pd.DataFrame]:
    sizes = size_table(table)
    figure = Figure(figsize=(12.0, 4.4), layout="constrained")
    axes = figure.subplots(1, 1 + len(AT_M))
    panels = [
        ("reach_1gbps_m", "1 Gbit/s reach (m)"),
        *((f"at_{d:g}m_gbps", f"throughput at {d:g} m (Gbit/s)") for d in AT_M),
    ]
    styles = {"plane": "-", "spherical": "--"}
    hops = {0: "x", 1: "o", 2: "s"}  # the wavefront takes the line style here, so a hop count takes the marker
    colours = method_colours(list(sizes["method"]))
    bands = {"reach_1gbps_m": ("reach_ci_low_m", "reach_ci_high_m")}
    bands.update({f"at_{d:g}m_gbps": (f"at_{d:g}m_gbps_ci_low", f"at_{d:g}m_gbps_ci_high") for d in AT_M})
    for ax, (column, label) in zip(axes, panels, strict=True):
        for (wavefront, scheme), group in sizes.groupby(["wavefront", "scheme"], sort=False):
            group = group.sort_values("elements")
            (line,) = ax.plot(
                group["elements"],
                group[column],
                marker=hops.get(int(group["hop"].iloc[0]), "D"),
                markersize=3,
                linestyle=styles.get(wavefront, ":"),
                color=colours[str(group["method"].iloc[0])],
                label=f"{scheme} ({wavefront})",
            )
            low, high = (group[c] for c in bands[column])
            ax.fill_between(group["elements"], low, high, color=line.get_color(), alpha=0.12, linewidth=0)
            if column == "reach_1gbps_m":
                beyond = group[group["censored"]]
                ax.plot(beyond["elements"], beyond[column], marker="^", linestyle="none", color=line.get_color())
        ax.set_xscale("log", base=2)
        ticks = sorted(sizes["elements"].unique())
        ax.xaxis.set_major_locator(FixedLocator(ticks))
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xticklabels([f"{t:,}" for t in ticks], fontsize=7)
        ax.set_xlabel("elements per RIS, N")
        ax.set_ylabel(label)
        if column != "reach_1gbps_m":
            ax.set_yscale("log")
            ax.axhline(THRESHOLD_BPS / 1e9, color="0.4", linestyle=":", linewidth=1)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    low, high = int(sizes["draws_per_point"].min()), int(sizes["draws_per_point"].max())
    draws = f"{low}" if low == high else f"{low} to {high}"
    figure.suptitle(
        f"Reach against surface size: means over {draws} channel draws per point, bands their "
        f"{intervals.LEVEL:.0%} intervals; solid: plane wave, dashed: spherical wave; ▲: reach beyond the distance "
        "grid",
        fontsize=9,
    )
    ratios = spherical_over_plane(sizes)
    if len(ratios):  # beside the spherical rows, the plane rows' own numbers are the denominators
        sizes = sizes.merge(ratios.assign(wavefront="spherical"), on=["wavefront", *KEYS], how="left")
    return figure, sizes
