"""Fig. 3: the agents' reward versus training step for each transmit power, or versus the reward evaluations
spent, to compare the learners at equal evaluations.

Input: the rows of a Fig. 3 training sweep (`rewards.parquet`), columns pt_w, seed, step, reward, average_reward
and, where present, method (the agent: `ddpg`, Table I, where absent), evaluations (reward evaluations in the
episode so far), reference_bps_hz (`method.reference`'s sum rate on the episode's channel) and
`method.reference` (its name, where the sweep set it; else the schema's default, manifold).

`x="step"`: one row of panels per agent, a line per transmit power. Left: the instant reward; right: the running
average reward of the episode. Lines are means over seeds at each step of the run, bands the mean's interval over the seeds
(Student's t at `intervals.LEVEL`); the dashed lines are the reference on the same channels.

`x="evaluations"`: one column of panels per transmit power, every learner in each panel on one logarithmic axis
of reward evaluations shared by all panels (a DDPG step spends one evaluation, an ES step a population's), so
that the learners are read off at equal evaluations. Top: the instant reward; bottom: the running average reward
of the episode. Lines are means over the seeds (and episodes) at each evaluation count, bands the mean's interval
over them; dashed, the reference on the same channels (grey where every learner ran on the same channels, else
one line per learner in its colour).

`make reproduce` trains one episode per seed, so a curve is one run's steps, not episodes glued end to end.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ristool import intervals
from ristool.config.schema import METHODS, TRAIN_METHOD, DdpgConfig
from ristool.figures.styles import method_colours
from ristool.methods.base import fraction_of

COLUMNS = ("pt_w", "seed", "step", "reward", "average_reward")


def with_episodes(table: pd.DataFrame) -> pd.DataFrame:
    """`table` with its `episode` and `episode_step` columns; a table without them is one episode per seed."""
    if {"episode", "episode_step"} <= set(table.columns):
        return table
    return table.assign(episode=0, episode_step=table["step"])


def with_evaluations(table: pd.DataFrame) -> pd.DataFrame:
    """`table` with its `evaluations` column (reward evaluations in the episode up to each step); a table of a
    DDPG run made before rows carried it has one per step after its initial action's."""
    table = with_episodes(table)
    one_a_step = table["episode_step"] + 2
    if "evaluations" in table.columns:  # rows of older runs beside newer ones have it empty
        return table.assign(evaluations=table["evaluations"].fillna(one_a_step))
    return table.assign(evaluations=one_a_step)


def steps_to_settle(table: pd.DataFrame, fraction: float = 0.9, column: str = "episode_step") -> float:
    """Mean over the (seed, episode) runs of the first episode step (or, with column="evaluations", reward
    evaluation) at which the running average reward reaches `fraction` of its value at the episode's end: how fast
    learning settles within an episode."""
    steps = []
    for _, run in with_evaluations(table).groupby(["seed", "episode"]):
        run = run.sort_values("episode_step")
        final = run["average_reward"].iloc[-1]
        reached = run[column][run["average_reward"] >= fraction * final]
        steps.append(float(reached.iloc[0]) if len(reached) else float("nan"))
    return float(pd.Series(steps).mean())


def agents(table: pd.DataFrame) -> pd.DataFrame:
    """`table` with a `method` column (the Table I agent, train's default, where a row names none) and a
    `reference` column (the name of the method its reference_bps_hz is, `DdpgConfig`'s default where unnamed)."""
    method = table["method"].fillna(TRAIN_METHOD) if "method" in table.columns else TRAIN_METHOD
    default = DdpgConfig.reference
    named = table["method.reference"].fillna(default) if "method.reference" in table.columns else default
    return table.assign(method=method, reference=named)


def _final(group: pd.DataFrame) -> pd.DataFrame:
    """The rows of the last 10 % of steps."""
    return group[group["step"] >= group["step"].max() * 0.9]


def seed_table(table: pd.DataFrame) -> pd.DataFrame:
    """Per agent, transmit power and seed (the resampled unit of a learner's curve): its final reward (mean over
    the last 10 % of steps), its steps and reward evaluations to 90 % of its final average reward, and its
    reference's mean sum rate (NaN where the rows carry none)."""
    rows = []
    for (method, pt_w, seed), group in agents(table).groupby(["method", "pt_w", "seed"]):
        rows.append(
            {
                "method": method,
                "pt_w": pt_w,
                "seed": seed,
                "final_reward": float(_final(group)["reward"].mean()),
                "steps_to_90pct": steps_to_settle(group),
                "evaluations_to_90pct": steps_to_settle(group, column="evaluations"),
                "reference_bps_hz": float(group["reference_bps_hz"].mean())
                if "reference_bps_hz" in group
                else math.nan,
            }
        )
    return pd.DataFrame(rows)


def reference_table(table: pd.DataFrame) -> pd.DataFrame:
    """Per agent and transmit power: seeds, steps, mean reward over the last 10 % of steps, the first
    episode's mean reward, the steps to 90 % of the episode's final average reward, the reference's mean sum rate,
    and the final reward as a fraction of it; the final reward, the steps and the fraction each with its interval
    over the seeds (`*_ci_low`, `*_ci_high` at `intervals.LEVEL`: Student's t of the seeds' values, the
    fraction's that of a ratio of means on the same seeds, `intervals.ratio_interval`, from a generator seeded
    0)."""
    rows = []
    rng = np.random.default_rng(0)
    per_seed = seed_table(table).groupby(["method", "pt_w"])
    for (method, pt_w), group in agents(table).groupby(["method", "pt_w"]):
        seeds = per_seed.get_group((method, pt_w))
        value = float(group["reference_bps_hz"].mean()) if "reference_bps_hz" in group else math.nan
        final = float(_final(group)["reward"].mean())
        fraction = intervals.ratio_interval(
            seeds["final_reward"].to_numpy(float), seeds["reference_bps_hz"].to_numpy(float), rng
        )
        rows.append(
            {
                "method": method,
                "pt_w": pt_w,
                "seeds": group["seed"].nunique(),
                "steps": int(group["step"].max()) + 1,
                "final_reward": final,
                **intervals.columns("final_reward", intervals.mean_interval(seeds["final_reward"].to_numpy())),
                "first_episode_reward": float(with_episodes(group).query("episode == 0")["reward"].mean()),
                "steps_to_90pct": steps_to_settle(group),
                **intervals.columns("steps_to_90pct", intervals.mean_interval(seeds["steps_to_90pct"].to_numpy())),
                "evaluations": int(with_evaluations(group)["evaluations"].max()),
                "evaluations_to_90pct": steps_to_settle(group, column="evaluations"),
                "reference": " / ".join(sorted(map(str, group["reference"].unique()))),
                "reference_bps_hz": value,
                "final_fraction_of_reference": fraction_of(final, value),
                **intervals.columns("final_fraction_of_reference", fraction),
            }
        )
    return pd.DataFrame(rows)


def seed_band(values: pd.core.groupby.SeriesGroupBy) -> pd.DataFrame:
    """Per x of a curve: the mean over seeds and its Student interval (`intervals.mean_interval`), the band the
    figures shade (`mean`, `low`, `high`; the band collapses to the mean where one seed ran)."""
    out = values.agg(["mean"])
    bounds = values.apply(lambda x: intervals.mean_interval(x.to_numpy()))
    out["low"] = [b.low if math.isfinite(b.low) else m for b, m in zip(bounds, out["mean"], strict=True)]
    out["high"] = [b.high if math.isfinite(b.high) else m for b, m in zip(bounds, out["mean"], strict=True)]
    return out


X_AXES = {"step": ("step", "training step"), "evaluations": ("evaluations", "reward evaluations in the episode")}


def render(table: pd.DataFrame, x: str = "step") -> tuple[Figure, pd.DataFrame]:
    """The figure with `x` on its axis: the training step (a row of panels per agent), or the reward evaluations
    spent (a column of panels per transmit power, every learner on one shared logarithmic axis: method=es side by
    side with DDPG at equal evaluations). Returns the figure and its numbers (`reference_table`, one row per
    agent and transmit power)."""
    x_column, x_label = X_AXES[x]
    table = with_evaluations(agents(table))
    reference = reference_table(table).set_index(["method", "pt_w"])
    figure = _by_evaluations(table, reference) if x == "evaluations" else _by_step(table, reference, x_column, x_label)
    names = " / ".join(sorted(map(str, table["reference"].dropna().unique()))) or "no reference"
    what = "seeds (and episodes) at each evaluation count" if x == "evaluations" else "seeds"
    figure.suptitle(
        f"Lines: mean over {what}; bands: the mean's {intervals.LEVEL:.0%} interval over the seeds; dashed: {names} "
        "on the same channels",
        fontsize=9,
    )
    return figure, reference.reset_index()


COLORS = ("C0", "C1", "C2", "C3", "C4", "C5") * 4
PANELS = (("reward", "instant reward"), ("average_reward", "average reward of the episode"))


def _by_step(table: pd.DataFrame, reference: pd.DataFrame, x_column: str, x_label: str) -> Figure:
    """A row of panels per agent (Table I's first), a line per transmit power: instant and average reward."""
    methods = list(dict.fromkeys(sorted(table["method"].unique(), key=lambda m: (m != TRAIN_METHOD, m))))
    figure = Figure(figsize=(10.0, 3.8 * len(methods)), layout="constrained")
    grid = figure.subplots(len(methods), 2, sharey=True, squeeze=False)
    for axes, method in zip(grid, methods, strict=True):
        rows = table[table["method"] == method]
        for (pt_w, group), color in zip(rows.groupby("pt_w"), COLORS, strict=False):
            per_step = group.groupby(x_column)
            stats_row = reference.loc[(method, pt_w)]
            for ax, column in zip(axes, ("reward", "average_reward"), strict=True):
                stats = seed_band(per_step[column])
                ax.plot(stats.index, stats["mean"], color=color, linewidth=0.8, label=f"Pt = {pt_w:g} W")
                ax.fill_between(stats.index, stats["low"], stats["high"], color=color, alpha=0.15, linewidth=0)
                if pd.notna(stats_row["reference_bps_hz"]):
                    ax.axhline(stats_row["reference_bps_hz"], color=color, linestyle="--", linewidth=1)
        seeds = int(reference.loc[method, "seeds"].min())
        for ax, what in zip(axes, ("instant reward", "average reward of the episode"), strict=True):
            ax.set_xlabel(x_label)
            ax.set_title(f"{method}: {what} ({seeds} seeds)", fontsize=9)
            ax.grid(True, alpha=0.3)
        axes[0].set_ylabel("reward = sum rate (bit/s/Hz)")
        axes[1].legend(fontsize=8)
    return figure


def _by_evaluations(table: pd.DataFrame, reference: pd.DataFrame) -> Figure:
    """A column of panels per transmit power, a line per learner (the method table's order, one colour each),
    every panel on one shared logarithmic axis of reward evaluations: instant reward on top, average below."""
    order = {name: i for i, name in enumerate(METHODS)}
    methods = sorted(table["method"].unique(), key=lambda name: (order.get(name, len(order)), name))
    colors = method_colours(methods)
    powers = sorted(table["pt_w"].unique())
    figure = Figure(figsize=(4.2 * len(powers) + 1.0, 7.2), layout="constrained")
    grid = figure.subplots(2, len(powers), sharex=True, sharey="col", squeeze=False)
    for column, pt_w in enumerate(powers):
        at_power = table[(table["pt_w"] == pt_w) & (table["evaluations"] > 0)]
        for method in methods:
            rows = at_power[at_power["method"] == method]
            if rows.empty:
                continue
            per_count = rows.groupby("evaluations")
            stats_row = reference.loc[(method, pt_w)]
            label = f"{METHODS[method].label if method in METHODS else method} ({int(stats_row['seeds'])} seeds)"
            for ax, (name, _) in zip(grid[:, column], PANELS, strict=True):
                stats = seed_band(per_count[name])
                ax.plot(stats.index, stats["mean"], color=colors[method], linewidth=0.8, label=label)
                ax.fill_between(stats.index, stats["low"], stats["high"], color=colors[method], alpha=0.15, linewidth=0)
        values = {m: reference.loc[(m, pt_w), "reference_bps_hz"] for m in methods if (m, pt_w) in reference.index}
        shared = len({round(float(v), 9) for v in values.values()}) == 1  # every learner on the same channels
        dashed = {"0.3": next(iter(values.values()))} if shared else {colors[m]: v for m, v in values.items()}
        for color, value in dashed.items():
            if pd.notna(value):
                for ax in grid[:, column]:
                    ax.axhline(value, color=color, linestyle="--", linewidth=1)
        for ax, (_, what) in zip(grid[:, column], PANELS, strict=True):
            ax.set_xscale("log")
            ax.set_title(f"Pt = {pt_w:g} W: {what}", fontsize=9)
            ax.grid(True, which="both", alpha=0.3)
        grid[1, column].set_xlabel(X_AXES["evaluations"][1] + " (log)")
        grid[0, column].legend(fontsize=8)
    for ax in grid[:, 0]:
        ax.set_ylabel("reward = sum rate (bit/s/Hz)")
    return figure
