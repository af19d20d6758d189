"""Fig. 3: the agents' reward versus training step for each transmit power.

Input: the rows of a Fig. 3 training sweep (`rewards.parquet`), columns pt_w, seed, step, reward, average_reward
and, where present, method (the agent: `ddpg`, Table I, where absent), reference_bps_hz (`method.reference`'s
sum rate on the episode's channel) and `method.reference` (its name, where the sweep set it; else the schema's
default, manifold). One row of panels per agent. Left: the instant reward; right: the running average reward of
the episode. Lines are means over seeds at each step of the run, bands span the seeds' minimum to maximum; the
dashed lines are the reference on the same channels. `make reproduce` trains one episode
per seed, so a curve is one run's steps, not episodes glued end to end.
"""

from __future__ import annotations

import pandas as pd
from matplotlib.figure import Figure

from ristool.config.schema import TRAIN_METHOD, DdpgConfig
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


def reference_table(table: pd.DataFrame) -> pd.DataFrame:
    """Per agent and transmit power: seeds, steps, mean reward over the last 10 % of steps, the first
    episode's mean reward, the steps to 90 % of the episode's final average reward, the reference's mean sum rate,
    and the final reward as a fraction of it."""
    rows = []
    for (method, pt_w), group in agents(table).groupby(["method", "pt_w"]):
        last = group[group["step"] >= group["step"].max() * 0.9]
        value = float(group["reference_bps_hz"].mean()) if "reference_bps_hz" in group else float("nan")
        final = float(last["reward"].mean())
        rows.append(
            {
                "method": method,
                "pt_w": pt_w,
                "seeds": group["seed"].nunique(),
                "steps": int(group["step"].max()) + 1,
                "final_reward": final,
                "first_episode_reward": float(with_episodes(group).query("episode == 0")["reward"].mean()),
                "steps_to_90pct": steps_to_settle(group),
                "evaluations": int(with_evaluations(group)["evaluations"].max()),
                "evaluations_to_90pct": steps_to_settle(group, column="evaluations"),
                "reference": " / ".join(sorted(map(str, group["reference"].unique()))),
                "reference_bps_hz": value,
                "final_fraction_of_reference": fraction_of(final, value),
            }
        )
    return pd.DataFrame(rows)


X_AXES = {"step": ("step", "training step"), "evaluations": ("evaluations", "reward evaluations in the episode")}


def render(table: pd.DataFrame, x: str = "step") -> tuple[Figure, pd.DataFrame]:
    """The figure with `x` on its axis: the training step, or the reward evaluations spent (learners that
    evaluate many actions a step, method=es, side by side with DDPG at equal evaluations)."""
    x_column, x_label = X_AXES[x]
    table = with_evaluations(agents(table))
    reference = reference_table(table).set_index(["method", "pt_w"])
    methods = list(dict.fromkeys(sorted(table["method"].unique(), key=lambda m: (m != TRAIN_METHOD, m))))
    figure = Figure(figsize=(10.0, 3.8 * len(methods)), layout="constrained")
    grid = figure.subplots(len(methods), 2, sharey=True, squeeze=False)
    for axes, method in zip(grid, methods, strict=True):
        rows = table[table["method"] == method]
        for (pt_w, group), color in zip(rows.groupby("pt_w"), ("C0", "C1", "C2", "C3", "C4", "C5") * 4, strict=False):
            per_step = group.groupby(x_column)
            stats_row = reference.loc[(method, pt_w)]
            for ax, column in zip(axes, ("reward", "average_reward"), strict=True):
                stats = per_step[column].agg(["mean", "min", "max"])
                ax.plot(stats.index, stats["mean"], color=color, linewidth=0.8, label=f"Pt = {pt_w:g} W")
                ax.fill_between(stats.index, stats["min"], stats["max"], color=color, alpha=0.15, linewidth=0)
                if pd.notna(stats_row["reference_bps_hz"]):
                    ax.axhline(stats_row["reference_bps_hz"], color=color, linestyle="--", linewidth=1)
        seeds = int(reference.loc[method, "seeds"].min())
        for ax, what in zip(axes, ("instant reward", "average reward of the episode"), strict=True):
            ax.set_xlabel(x_label)
            ax.set_title(f"{method}: {what} ({seeds} seeds)", fontsize=9)
            ax.grid(True, alpha=0.3)
        axes[0].set_ylabel("reward = sum rate (bit/s/Hz)")
        axes[1].legend(fontsize=8)
    names = " / ".join(sorted(map(str, table["reference"].dropna().unique()))) or "no reference"
    figure.suptitle(f"Lines: mean over seeds; bands: min to max; dashed: {names} on the same channels", fontsize=9)
    return figure, reference.reset_index()
