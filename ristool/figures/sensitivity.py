"""Where the paper's ranges come from: the 1 Gbit/s reach of ZF, one hop and two hops as the knobs the paper
leaves open vary, one at a time around the Fig. 2 defaults.

Input: the rows of the sensitivity sweeps (`make sensitivity`, one folder), columns method, hop, distance_m,
throughput_bps and the swept knob's key. A row belongs to the knob whose column it fills (the more specific,
`scenario.last_ris_x_m`, where it fills two). Per (knob, value) the reach of each scheme's mean curve is found as
in Fig. 2 (`throughput.reach_m`), and the paper's two range claims become two ratios:

    two_hop_over_zf      = reach(2 hops) / reach(ZF)        the paper: about 1.5 (+50 %)
    two_hop_over_one_hop = reach(2 hops) / reach(1 hop)     the paper: about 1.14 (+14 %)

A setting reads as the paper's regime when both ratios are within `TOLERANCE` of the paper's. Claim 3 ("two hops
best over nearly all of 1-20 m") is the share of the grid's distances in 1-20 m where two hops' mean throughput is
at least one hop's.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

from ristool.figures.throughput import curves, reach_m, scheme_label

COLUMNS = ("method", "hop", "distance_m", "throughput_bps")
KNOBS = {  # key -> (axis label, the Fig. 2 default's value as the sweep writes it)
    "scenario.user_clutter_db_per_m": ("clutter on the user links (dB/m)", 2.0),
    "scenario.last_ris": ("where the last RIS stands (fixed: 5 m from the BS)", "users"),
    "scenario.last_ris_x_m": ("last RIS at this distance from the BS (m)", None),
    "system.ris_element_gain_dbi": ("RIS element gain (dBi)", 17.0),
    "system.noise_figure_db": ("noise figure (dB)", 10.0),
}
CATEGORIES = {"scenario.last_ris": ["users", "halfway", "fixed"]}  # in this order; numeric knobs by value
PAPER = {"two_hop_over_zf": 1.50, "two_hop_over_one_hop": 1.14}
TOLERANCE = 0.10  # relative: 1.35-1.65 and 1.03-1.25
SCHEMES = {"zf": ("zf", 0), "one_hop": ("manifold", 1), "two_hop": ("manifold", 2)}


def _ordered(knob: str, values: pd.Series) -> list[object]:
    present = set(values.unique())
    if knob in CATEGORIES:
        return [v for v in CATEGORIES[knob] if v in present] + sorted(present - set(CATEGORIES[knob]), key=str)
    return sorted(present, key=float)


def _same(value: object, default: object) -> bool:
    try:
        return float(value) == float(default)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return str(value) == str(default)


def _scheme_rows(table: pd.DataFrame, method: str, hop: int) -> pd.DataFrame:
    rows = table[table["method"] == method]
    return rows if method == "zf" else rows[rows["hop"] == hop]


def reach_by_knob(table: pd.DataFrame) -> pd.DataFrame:
    """Per (knob, value): each scheme's 1 Gbit/s reach (m) and whether it is censored (beyond the grid), the two
    ratios, whether both are near the paper's, the share of 1-20 m where two hops beat one, the draws per point."""
    rows = []
    present = [k for k in KNOBS if k in table.columns]
    for i, knob in enumerate(present):
        # a row belongs to the last knob (in KNOBS' order) whose column it fills: a sweep of
        # scenario.last_ris_x_m also sets scenario.last_ris=fixed, and belongs to the former
        later = present[i + 1 :]
        part = table[table[knob].notna() & ~table[later].notna().any(axis=1)] if later else table[table[knob].notna()]
        for value in _ordered(knob, part[knob]):
            at = part[part[knob] == value]
            row: dict[str, object] = {"knob": knob, "value": value}
            means = {}
            for name, (method, hop) in SCHEMES.items():
                scheme = _scheme_rows(at, method, hop)
                if scheme.empty:
                    row[f"{name}_reach_m"], row[f"{name}_censored"] = np.nan, False
                    continue
                curve = curves(scheme.assign(method=method, hop=hop)).sort_values("distance_m")
                reach, censored = reach_m(curve["distance_m"].to_numpy(), curve["mean"].to_numpy())
                row[f"{name}_reach_m"], row[f"{name}_censored"] = reach, censored
                row["draws_per_point"] = int(curve["draws"].min())
                means[name] = curve.set_index("distance_m")["mean"]
            row["two_hop_over_zf"] = row["two_hop_reach_m"] / row["zf_reach_m"]  # type: ignore[operator]
            row["two_hop_over_one_hop"] = row["two_hop_reach_m"] / row["one_hop_reach_m"]  # type: ignore[operator]
            row["paper_regime"] = all(
                abs(float(row[key]) / target - 1) <= TOLERANCE  # type: ignore[arg-type]
                for key, target in PAPER.items()
            ) and not any(row[f"{n}_censored"] for n in SCHEMES)
            if {"one_hop", "two_hop"} <= set(means):
                both = pd.concat([means["one_hop"], means["two_hop"]], axis=1, keys=["one", "two"]).dropna()
                near = both[(both.index >= 1) & (both.index <= 20)]
                row["two_hop_best_share_1_20m"] = float((near["two"] >= near["one"]).mean()) if len(near) else np.nan
            rows.append(row)
    return pd.DataFrame(rows)


def render(table: pd.DataFrame) -> tuple[Figure, pd.DataFrame]:
    numbers = reach_by_knob(table)
    knobs = list(dict.fromkeys(numbers["knob"]))
    figure = Figure(figsize=(10.0, 3.2 * ((len(knobs) + 1) // 2)), layout="constrained")
    labels = {name: scheme_label(method, hop) for name, (method, hop) in SCHEMES.items()}
    for i, knob in enumerate(knobs):
        ax = figure.add_subplot((len(knobs) + 1) // 2, 2, i + 1)
        rows = numbers[numbers["knob"] == knob]
        x = np.arange(len(rows))
        for name, label in labels.items():
            reach = rows[f"{name}_reach_m"].to_numpy(float)
            censored = rows[f"{name}_censored"].to_numpy(bool)
            (line,) = ax.plot(x, reach, marker="o", label=label)
            ax.plot(x[censored], reach[censored], marker="^", linestyle="none", color=line.get_color(), markersize=9)
        for j, regime in enumerate(rows["paper_regime"]):
            if regime:
                ax.axvspan(j - 0.4, j + 0.4, color="gold", alpha=0.3)
        ticks = [f"{v}{' (default)' if _same(v, KNOBS[knob][1]) else ''}" for v in rows["value"]]
        ax.set_xticks(x, ticks, fontsize=8)
        ax.set_xlabel(KNOBS[knob][0])
        ax.set_ylabel("1 Gbit/s reach (m)")
        ax.set_yscale("log")
        ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        ax.yaxis.set_major_formatter(ScalarFormatter())
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.grid(True, which="both", alpha=0.3)
        if i == 0:
            ax.legend(fontsize=8)
    draws = int(numbers["draws_per_point"].min()) if len(numbers) else 0
    figure.suptitle(
        f"1 Gbit/s reach as one knob varies, the others at the Fig. 2 defaults ({draws} draws per point)\n"
        "triangles: beyond the distance grid; shaded: both range ratios within 10 % of the paper's (1.5 and 1.14)",
        fontsize=9,
    )
    return figure, numbers
