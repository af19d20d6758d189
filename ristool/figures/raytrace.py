"""The ray-traced study (`make raytrace`): Fig. 2's throughput against distance in a traced scene beside a
stochastic channel model on the same placements (the users drawn from the same streams, the BS and the RISs where
the scenario puts them): one panel per channel model (the sweep's `channel` column, the traced one first), on
one throughput axis. Its numbers: each scheme's 1 Gbit/s reach and its interval per channel model.

The policy may appear twice in a panel, trained on stochastic channels and trained on the scene's own drops:
`variants` names each by its checkpoint (`TRAINED_IN_SCENE` in its path: trained in the scene).
"""

from __future__ import annotations

import pandas as pd
from matplotlib.figure import Figure

from ristool import intervals
from ristool.figures import throughput

COLUMNS = (*throughput.COLUMNS, "channel")
TRACED = "raytraced"
TRAINED_IN_SCENE = "scene"  # a policy checkpoint whose path holds this was trained on the scene's drops
IN_SCENE = "unfolded, trained in the scene"  # its rows' method name in the study's tables


def variants(table: pd.DataFrame) -> pd.DataFrame:
    """`table` with the policy trained on the scene's drops (its `method.checkpoint` holding
    `TRAINED_IN_SCENE`) named `IN_SCENE`, apart from the policy trained on stochastic channels."""
    if "method.checkpoint" not in table.columns:
        return table
    checkpoint = table["method.checkpoint"].astype(str)
    in_scene = (table["method"] == "unfolded") & checkpoint.str.contains(TRAINED_IN_SCENE, regex=False)
    return table.assign(method=table["method"].where(~in_scene, IN_SCENE))


def panels(table: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """(channel model, its rows) per channel of the study, the traced one first."""
    names = sorted(table["channel"].astype(str).unique(), key=lambda name: (name != TRACED, name))
    return [(name, table[table["channel"].astype(str) == name]) for name in names]


def render(table: pd.DataFrame) -> tuple[Figure, pd.DataFrame]:
    table = variants(table)
    parts = panels(table)
    figure = Figure(figsize=(6.0 * len(parts), 4.8), layout="constrained")
    axes = figure.subplots(1, len(parts), sharey=True, squeeze=False)[0]
    reaches = []
    for ax, (name, part) in zip(axes, parts, strict=True):
        reach = throughput.draw_throughput(ax, part)
        reaches.append(reach.assign(channel=name))
        draws = throughput.curves(part)["draws"]
        where = "ray-traced scene" if name == TRACED else f"stochastic ({name}), the same placements"
        ax.set_title(f"{where}: mean over {int(draws.min())}-{int(draws.max())} draws a point", fontsize=9)
    figure.suptitle(
        f"Throughput versus distance in a traced scene and on a stochastic model; bands: the mean's "
        f"{intervals.LEVEL:.0%} interval",
        fontsize=10,
    )
    return figure, pd.concat(reaches, ignore_index=True)
