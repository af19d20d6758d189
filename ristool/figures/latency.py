"""A decision's quality against its latency (docs/latency.png, BENCHMARKS.md): per setting, each method's mean
fraction of manifold's sum rate (a bar down to the worst draw) against one decision's median time (log axis),
the coherence times of walking users marked.

Input: the latency family's table (`python -m ristool.bench latency --part latency`), one row per setting and
method. The numbers: each point drawn, with the group it is drawn in (none: a method drawn alone, as a star).
"""

from __future__ import annotations

from collections.abc import Callable

import pandas as pd
from matplotlib.figure import Figure

from ristool.config.compose import load_config
from ristool.physics.link_budget import coherence_time_s

COLUMNS = ("setting", "method", "draws", "fraction mean", "fraction worst", "decision ms median")
SPEEDS_M_S = (1.0, 3.0)  # the walking users whose coherence times the figure marks
GROUPS: dict[str, Callable[[str], bool]] = {
    "manifold cut at 1-50 iterations": lambda m: m.startswith("manifold,"),
    "unfolded, untrained": lambda m: m.startswith("unfolded") and m.endswith("untrained"),
    "unfolded, trained": lambda m: m.startswith("unfolded") and m.endswith(" trained"),
    "es at 500 / 2,000 / 20,000 evaluations": lambda m: m.startswith("es,"),
}
"""The methods drawn as one line each, by their label in the table's `method` column."""


def group_of(method: str) -> str:
    """The group of `GROUPS` that `method` is drawn in; "" for one drawn alone."""
    return next((label for label, member in GROUPS.items() if member(method)), "")


def render(table: pd.DataFrame) -> tuple[Figure, pd.DataFrame]:
    settings = list(dict.fromkeys(table["setting"]))
    figure = Figure(figsize=(6.0 * len(settings), 4.6), layout="constrained")
    axes = figure.subplots(1, len(settings), squeeze=False)[0]
    frequency_hz = load_config([]).system.frequency_hz
    for ax, setting in zip(axes, settings, strict=True):
        rows = table[table["setting"] == setting]
        placed = pd.Series(False, index=rows.index)
        for (label, member), marker in zip(GROUPS.items(), ("o-", "s-", "D-", "^-"), strict=True):
            chosen = rows[rows["method"].map(member)].sort_values("decision ms median")
            placed |= rows["method"].map(member)
            x, y = chosen["decision ms median"], chosen["fraction mean"]
            ax.semilogx(x, y, marker, label=label, markersize=4)
            ax.vlines(x, chosen["fraction worst"], y, alpha=0.3, color=ax.lines[-1].get_color())
        for _, row in rows[~placed].iterrows():
            ax.semilogx(row["decision ms median"], row["fraction mean"], "k*", markersize=7)
            ax.annotate(row["method"], (row["decision ms median"], row["fraction mean"]), fontsize=6)
        for speed in SPEEDS_M_S:
            t_ms = coherence_time_s(frequency_hz, speed) * 1e3
            ax.axvline(t_ms, color="0.4", linestyle="--", linewidth=0.8)
            ax.annotate(f"coherence time, {speed:g} m/s", (t_ms, 0.05), rotation=90, fontsize=7, color="0.3")
        ax.set_ylim(0.0, 1.05)
        ax.set_xlabel("one decision (ms, one thread, median over the draws)")
        ax.set_ylabel("sum rate / manifold's (mean; bar: down to the worst draw)")
        ax.set_title(f"{setting}: {int(rows['draws'].iloc[0])} unseen draws", fontsize=9)
        ax.grid(True, alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="lower right")
    numbers = table.assign(group=table["method"].map(group_of))
    return figure, numbers[["setting", "group", "method", "decision ms median", "fraction mean", "fraction worst"]]
