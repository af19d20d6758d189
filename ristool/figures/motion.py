r"""Sum rate against user speed: what each method keeps when its decision lands after its latency on a moving
channel (`ristool evaluate speed_m_s=V`, `evaluation.moving`).

Input: the rows of a sweep over `speed_m_s` (and methods, and settings), columns `COLUMNS`: one row per channel
draw with its time-averaged `sum_rate_bps_hz`, the static rate of the same method on the same draw
(`static_bps_hz`), its latency (`latency_ms`, `latency_measured`) and, where swept, `warm_start`. A setting is one
(users K, distance, P_t) (`SETTING`): one panel each. Per setting, method and speed:

    rate        mean sum rate over the draws (bit/s/Hz)
    kept        rate / the same method's static rate on the same draws
    of_optimum  rate / manifold's static rate on the same draws (the static optimum; NaN without manifold rows)
    zf          ZF's rate at the same speed, which has no RIS (its own latency)

and `falls_below_zf_m_s`: the lowest speed at which the method's rate is below ZF's, found on the swept speeds
and interpolated linearly in log speed between the last speed above and the first below (NaN: never, up to the
fastest swept). Each of rate, kept and of_optimum has its interval at `intervals.LEVEL` (`*_ci_low`,
`*_ci_high`): the rate's Student interval over the draws, kept's and of_optimum's that of a ratio of means on the
same draws (`intervals.ratio_interval`; of_optimum paired with manifold's static rate by seed and realization,
unpaired where the rows carry neither), resampled from a generator seeded 0, so that a table gives the same
intervals every time.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ristool import intervals
from ristool.config.schema import METHODS
from ristool.figures.styles import method_colours

COLUMNS = ("method", "speed_m_s", "sum_rate_bps_hz", "static_bps_hz", "latency_ms", "latency_measured", "users")
SETTING = ("users", "distance_m", "pt_w")
OPTIMUM = "manifold"  # the static optimum's method
NO_RIS = "zf"
LINEAR_BELOW_M_S = 0.1  # the speed axis is logarithmic above this, linear below (to show 0)


def _label(method: str, warm: bool) -> str:
    name = METHODS[method].label if method in METHODS else method
    return f"{name}, warm" if warm else name


def setting_label(users: int, distance_m: float, pt_w: float) -> str:
    return f"K = {int(users)}, {distance_m:g} m, P_t = {pt_w:g} W"


def _truthy(values: pd.Series) -> pd.Series:
    """A boolean column as a results table holds it (bool, or its text after a CSV round trip)."""
    return values.astype(str).str.lower().isin(("true", "1", "1.0"))


def _warm(table: pd.DataFrame) -> pd.Series:
    if "warm_start" not in table.columns:
        return pd.Series(False, index=table.index)
    return _truthy(table["warm_start"])


def crossing_m_s(speeds: np.ndarray, margin: np.ndarray) -> float:
    """The lowest speed where `margin` (rate - ZF's) turns negative, interpolated in log speed (NaN: never)."""
    for i, (speed, value) in enumerate(zip(speeds, margin, strict=True)):
        if value >= 0:
            continue
        if i == 0 or speeds[i - 1] <= 0:
            return float(speed)
        previous, before = float(speeds[i - 1]), float(margin[i - 1])
        share = before / (before - value)
        return float(math.exp(math.log(previous) + share * (math.log(speed) - math.log(previous))))
    return math.nan


DRAW = ("seed", "realization")  # the columns that name a draw, where the rows carry them


def _of_optimum(group: pd.DataFrame, optimum: pd.Series, rng: np.random.Generator) -> intervals.Interval:
    """The interval of mean(rate) / mean(manifold's static rate): paired on the draws both have (`optimum`
    indexed by `DRAW`), unpaired where the rows name no draw."""
    if optimum.empty:
        return intervals.Interval(math.nan, math.nan, intervals.LEVEL, 0, "none")
    if isinstance(optimum.index, pd.MultiIndex):
        both = group.join(optimum.rename("optimum"), on=list(DRAW), how="inner")
        return intervals.ratio_interval(both["sum_rate_bps_hz"].to_numpy(), both["optimum"].to_numpy(), rng)
    return intervals.ratio_interval(group["sum_rate_bps_hz"].to_numpy(), optimum.to_numpy(), rng, paired=False)


def motion_table(table: pd.DataFrame) -> pd.DataFrame:
    """Per (setting, method, warm start, speed): rate, static, kept, of_optimum (each with its interval), zf,
    latency_ms (median), latency (measured | set), draws, and per (setting, method, warm start)
    falls_below_zf_m_s (module docstring)."""
    data = table.assign(warm_start=_warm(table))
    for key in SETTING:
        if key not in data.columns:
            data[key] = np.nan
    paired = all(key in data.columns for key in DRAW)
    rng = np.random.default_rng(0)
    rows = []
    for setting, part in data.groupby(list(SETTING), dropna=False):
        manifold = part[part["method"] == OPTIMUM]
        optimum_rate = float(manifold["static_bps_hz"].mean()) if len(manifold) else math.nan
        optimum = manifold.groupby(list(DRAW))["static_bps_hz"].first() if paired else manifold["static_bps_hz"]
        zf = part[(part["method"] == NO_RIS) & ~part["warm_start"]].groupby("speed_m_s")["sum_rate_bps_hz"].mean()
        for (method, warm, speed), group in part.groupby(["method", "warm_start", "speed_m_s"]):
            rate = float(group["sum_rate_bps_hz"].mean())
            static = float(group["static_bps_hz"].mean())
            measured = _truthy(group["latency_measured"])
            values = group["sum_rate_bps_hz"].to_numpy(float)
            kept = intervals.ratio_interval(values, group["static_bps_hz"].to_numpy(float), rng)
            rows.append(
                {
                    **dict(zip(SETTING, setting, strict=True)),
                    "method": method,
                    "warm_start": bool(warm),
                    "speed_m_s": float(speed),
                    "rate_bps_hz": rate,
                    **intervals.columns("rate_bps_hz", intervals.mean_interval(values)),
                    "static_bps_hz": static,
                    "kept": rate / static if static > 0 else math.nan,
                    **intervals.columns("kept", kept),
                    "of_optimum": rate / optimum_rate if optimum_rate > 0 else math.nan,
                    **intervals.columns("of_optimum", _of_optimum(group, optimum, rng)),
                    "zf_bps_hz": float(zf.get(speed, math.nan)),
                    "latency_ms": float(group["latency_ms"].median()),
                    "latency": "measured" if bool(measured.all()) else "set" if not bool(measured.any()) else "mixed",
                    "draws": len(group),
                }
            )
    out = pd.DataFrame(rows).sort_values([*SETTING, "method", "warm_start", "speed_m_s"], ignore_index=True)
    below = []
    for key, group in out.groupby([*SETTING, "method", "warm_start"], dropna=False, sort=False):
        margin = (group["rate_bps_hz"] - group["zf_bps_hz"]).to_numpy()
        known = ~np.isnan(margin)
        speed = (
            math.nan
            if key[len(SETTING)] == NO_RIS
            else crossing_m_s(group["speed_m_s"].to_numpy()[known], margin[known])
        )
        below.append(pd.Series(speed, index=group.index))
    out["falls_below_zf_m_s"] = pd.concat(below) if below else np.nan
    return out


def render(table: pd.DataFrame) -> tuple[Figure, pd.DataFrame]:
    numbers = motion_table(table)
    settings = list(numbers.groupby(list(SETTING), dropna=False, sort=False))
    figure = Figure(figsize=(6.0 * len(settings), 4.6), layout="constrained")
    axes = np.atleast_1d(figure.subplots(1, len(settings)))
    colours = method_colours(list(numbers["method"]))
    for ax, (setting, part) in zip(axes, settings, strict=True):
        for (method, warm), curve in part.groupby(["method", "warm_start"], sort=False):
            latency = float(curve["latency_ms"].median())
            how = curve["latency"].iloc[0]
            (line,) = ax.plot(
                curve["speed_m_s"],
                curve["rate_bps_hz"],
                marker="o",
                markersize=3,
                color=colours[method],
                linestyle="--" if warm else "-",
                label=f"{_label(method, bool(warm))} ({latency:.3g} ms, {how})",
            )
            low = curve["rate_bps_hz_ci_low"].clip(lower=1e-3 * curve["rate_bps_hz"])
            ax.fill_between(curve["speed_m_s"], low, curve["rate_bps_hz_ci_high"], color=line.get_color(), alpha=0.12)
        optimum = part[part["method"] == OPTIMUM]["static_bps_hz"]
        if len(optimum):
            ax.axhline(float(optimum.mean()), color="k", linestyle=":", linewidth=1, label="static optimum (manifold)")
        ax.set_xscale("symlog", linthresh=LINEAR_BELOW_M_S)
        ax.set_yscale("log")
        ax.set_xlim(left=0)
        ax.set_xlabel("user speed (m/s)")
        ax.set_ylabel("sum rate (bit/s/Hz), decision after its latency")
        ax.set_title(setting_label(*setting), fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    draws = int(numbers["draws"].min())
    figure.suptitle(
        f"Sum rate against user speed at 0.12 THz: each decision in force from its latency until the next lands; "
        f"means over {draws}+ draws, bands their {intervals.LEVEL:.0%} intervals",
        fontsize=9,
    )
    return figure, numbers


WALKING_M_S = 1.0  # the speed whose shares `speed_table` gives


def with_interval(row: pd.Series, name: str) -> str:
    """'v [low, high]': a motion table's value and its interval, three decimals."""
    low, high = row[f"{name}_ci_low"], row[f"{name}_ci_high"]
    span = f" [{low:.3f}, {high:.3f}]" if math.isfinite(low) and math.isfinite(high) else ""
    return f"{row[name]:.3f}{span}"


def speed_table(numbers: pd.DataFrame) -> pd.DataFrame:
    """The figure's numbers (`motion_table`) one row per (setting, method, warm start): its latency, its rate
    (bit/s/Hz) at each speed swept, its share of its static rate and of the static optimum at `WALKING_M_S`
    with their intervals (`intervals.LEVEL`), the draws, and the speed where it falls below ZF (empty: never, up
    to the fastest swept)."""
    rows = []
    for key, group in numbers.groupby([*SETTING, "method", "warm_start"], sort=False, dropna=False):
        users, distance_m, pt_w, method, warm = key
        group = group.set_index("speed_m_s")
        walking = group.loc[WALKING_M_S] if WALKING_M_S in group.index else None
        below = float(group["falls_below_zf_m_s"].iloc[0])
        row = {
            "setting": setting_label(users, distance_m, pt_w),
            "method": _label(method, bool(warm)),
            "latency (ms)": f"{group['latency_ms'].median():.3g} ({group['latency'].iloc[0]})",
            **{f"{speed:g} m/s": f"{rate:.3f}" for speed, rate in group["rate_bps_hz"].items()},
            f"kept at {WALKING_M_S:g} m/s": "" if walking is None else with_interval(walking, "kept"),
            f"of optimum at {WALKING_M_S:g} m/s": "" if walking is None else with_interval(walking, "of_optimum"),
            "below ZF from (m/s)": "" if not math.isfinite(below) else f"{below:.3g}",
            "draws": int(group["draws"].min()),
        }
        rows.append(row)
    return pd.DataFrame(rows)


def channels_figure(table: pd.DataFrame, share: float) -> Figure:
    """The motion study across channel models (`bench.motion.run_channels`'s rows: channel, speed_m_s,
    latency_ms, kept and its interval): a panel per speed, the kept share against the latency (log), a line per
    channel model, its interval shaded, `share` dotted."""
    speeds = sorted(table["speed_m_s"].unique())
    figure = Figure(figsize=(4.6 * len(speeds), 4.2), layout="constrained")
    axes = np.atleast_1d(figure.subplots(1, len(speeds), sharey=True))
    for ax, speed in zip(axes, speeds, strict=True):
        for i, (name, group) in enumerate(table[table["speed_m_s"] == speed].groupby("channel", sort=False)):
            group = group.sort_values("latency_ms")
            style = "--" if "spherical" in str(name) else "-"
            (line,) = ax.plot(group["latency_ms"], group["kept"], style, marker="o", markersize=3, label=name,
                              color=f"C{i % 10}")  # fmt: skip
            ax.fill_between(group["latency_ms"], group["kept_ci_low"], group["kept_ci_high"], color=line.get_color(),
                            alpha=0.12, linewidth=0)  # fmt: skip
        ax.axhline(share, color="0.4", linestyle=":", linewidth=1)
        ax.set_xscale("log")
        ax.set_ylim(0.0, 1.05)
        ax.set_xlabel("latency: decision lands after its channel (ms)")
        ax.set_title(f"users at {speed:g} m/s", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("share of its static rate kept (manifold)")
    axes[-1].legend(fontsize=7)
    figure.suptitle(
        f"Fig. 3 setting (two hops, 10 m, 5 W): what a decision keeps by channel model; bands: "
        f"{intervals.LEVEL:.0%} intervals; dotted: {share:g}",
        fontsize=9,
    )
    return figure
