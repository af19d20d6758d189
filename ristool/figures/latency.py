"""A decision's quality against its latency (docs/latency.png, BENCHMARKS.md): per setting, each method's mean
fraction of manifold's sum rate (a thin bar down to the worst draw; a thick one, the mean's 95 % interval where
the table has `fraction ci low` and `fraction ci high`) against one decision's median time (log axis), the
coherence times of walking users marked. A method drawn alone is a star in its method's colour, its label set
off from its neighbours' so that none overlaps.

Input: the latency family's table (`python -m ristool.bench latency --part latency`), one row per setting and
method. The numbers: each point drawn, with the group it is drawn in (none: a method drawn alone, as a star).
"""

from __future__ import annotations

from collections.abc import Callable

import pandas as pd
from matplotlib.figure import Figure

from ristool.config.compose import load_config
from ristool.figures.styles import method_colours
from ristool.physics.link_budget import coherence_time_s

COLUMNS = ("setting", "method", "draws", "fraction mean", "fraction worst", "decision ms median")
SPEEDS_M_S = (1.0, 3.0)  # the walking users whose coherence times the figure marks
GROUPS: dict[str, Callable[[str], bool]] = {
    "manifold cut at 1-50 iterations": lambda m: m.startswith("manifold,"),
    "unfolded, untrained": lambda m: m.startswith("unfolded") and m.endswith("untrained"),
    "unfolded, trained": lambda m: m.startswith("unfolded") and m.endswith(" trained"),
    "unfolded, trained, numpy reference": lambda m: m.startswith("unfolded") and m.endswith(", numpy"),
    "es at 500 / 2,000 / 20,000 evaluations": lambda m: m.startswith("es,"),
}
"""The methods drawn as one line each, by their label in the table's `method` column."""
GROUP_STYLES = {
    "manifold cut at 1-50 iterations": ("manifold", "o-"),
    "unfolded, untrained": ("unfolded", "s--"),
    "unfolded, trained": ("unfolded", "D-"),
    "unfolded, trained, numpy reference": ("unfolded", "D:"),
    "es at 500 / 2,000 / 20,000 evaluations": ("es", "^-"),
}
"""Each group's method (whose colour it is drawn in) and marker and line."""


def group_of(method: str) -> str:
    """The group of `GROUPS` that `method` is drawn in; "" for one drawn alone."""
    return next((label for label, member in GROUPS.items() if member(method)), "")


INTERVAL = ("fraction ci low", "fraction ci high")
LABEL_STEP_PT = 9  # the vertical step (points) between the labels of stars that stand near each other


def label_offsets(x_ms: pd.Series, y: pd.Series) -> list[float]:
    """The vertical offset (points) of each star's label: stars within a factor 3 in time and 0.1 in fraction of
    one already labelled are stepped down by `LABEL_STEP_PT` each, so that ZF and random phases (both near 0.5 ms
    and low) do not overlap."""
    placed: list[tuple[float, float, float]] = []
    offsets = []
    for t, f in zip(x_ms, y, strict=True):
        near = [o for pt, pf, o in placed if max(t, pt) / max(min(t, pt), 1e-12) < 3 and abs(f - pf) < 0.1]
        offset = min(near) - LABEL_STEP_PT if near else 3.0
        placed.append((t, f, offset))
        offsets.append(offset)
    return offsets


def method_of(label: str) -> str:
    """The method name a row's label starts with ('ZF', 'random phases', 'DDPG ...' by their table labels)."""
    from ristool.config.schema import METHODS

    for name, method in METHODS.items():
        if label.startswith(method.label) or label.startswith(name):
            return name
    return label


def render(table: pd.DataFrame) -> tuple[Figure, pd.DataFrame]:
    settings = list(dict.fromkeys(table["setting"]))
    figure = Figure(figsize=(6.0 * len(settings), 4.6), layout="constrained")
    axes = figure.subplots(1, len(settings), squeeze=False)[0]
    frequency_hz = load_config([]).system.frequency_hz
    colours = method_colours([])
    for ax, setting in zip(axes, settings, strict=True):
        rows = table[table["setting"] == setting]
        placed = pd.Series(False, index=rows.index)
        for label, member in GROUPS.items():
            chosen = rows[rows["method"].map(member)].sort_values("decision ms median")
            placed |= rows["method"].map(member)
            x, y = chosen["decision ms median"], chosen["fraction mean"]
            method, marker = GROUP_STYLES[label]
            colour = colours[method]
            ax.semilogx(x, y, marker, label=label, markersize=4, color=colour)
            ax.vlines(x, chosen["fraction worst"], y, alpha=0.3, color=colour)
            if set(INTERVAL) <= set(chosen.columns):
                ax.vlines(x, chosen[INTERVAL[0]], chosen[INTERVAL[1]], color=colour, linewidth=2.5, alpha=0.6)
        alone = rows[~placed].sort_values(["decision ms median", "fraction mean"])
        offsets = label_offsets(alone["decision ms median"], alone["fraction mean"])
        for (_, row), offset in zip(alone.iterrows(), offsets, strict=True):
            x, y = row["decision ms median"], row["fraction mean"]
            colour = colours.get(method_of(str(row["method"])), "k")
            ax.semilogx(x, y, "*", color=colour, markersize=8)
            ax.vlines([x], [row["fraction worst"]], [y], alpha=0.3, color=colour)
            if set(INTERVAL) <= set(row.index) and pd.notna(row[INTERVAL[0]]):
                ax.vlines([x], [row[INTERVAL[0]]], [row[INTERVAL[1]]], color=colour, linewidth=2.5, alpha=0.6)
            ax.annotate(row["method"], (x, y), xytext=(4, offset), textcoords="offset points", fontsize=6)
        for speed in SPEEDS_M_S:
            t_ms = coherence_time_s(frequency_hz, speed) * 1e3
            ax.axvline(t_ms, color="0.4", linestyle="--", linewidth=0.8)
            ax.annotate(f"coherence time, {speed:g} m/s", (t_ms, 0.05), rotation=90, fontsize=7, color="0.3")
        ax.set_ylim(0.0, 1.05)
        ax.set_xlabel("one decision (ms, one thread, median over the draws)")
        ax.set_ylabel("sum rate / manifold's (mean)")
        ax.set_title(
            f"{setting}: {int(rows['draws'].iloc[0])} unseen draws;\nthick bar: the mean's 95 % interval, thin: "
            "down to the worst draw",
            fontsize=8,
        )
        ax.grid(True, alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="lower right")
    numbers = table.assign(group=table["method"].map(group_of))
    shown = ["setting", "group", "method", "decision ms median", "fraction mean", *INTERVAL, "fraction worst"]
    return figure, numbers[[c for c in shown if c in numbers.columns]]
