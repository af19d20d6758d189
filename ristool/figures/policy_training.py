"""The unfolded policy's training curves (docs/policy_training.png): one panel per model, the running mean of the
minibatch's sum rate against the policy's fraction of manifold on the held-out draws, from the untrained layers'
(step 0) on.

Input: the curves of the latency family's `training` part, one row per model and step: `minibatch` (the
minibatch's mean sum rate over the held-out draws' manifold mean, a running mean over `window` steps) and
`validation` (the held-out fraction). The numbers: each model's steps and its last values.
"""

from __future__ import annotations

import pandas as pd
from matplotlib.figure import Figure

COLUMNS = ("model", "step", "minibatch", "validation")


def render(table: pd.DataFrame, window: int) -> tuple[Figure, pd.DataFrame]:
    """The figure of `table`'s models in their order; `window`: the steps of the minibatch's running mean."""
    models = list(dict.fromkeys(table["model"]))
    figure = Figure(figsize=(3.4 * len(models), 3.4), layout="constrained")
    axes = figure.subplots(1, len(models), squeeze=False, sharey=True)[0]
    for ax, name in zip(axes, models, strict=True):
        curve = table[table["model"] == name]
        ax.plot(curve["step"], curve["minibatch"], label=f"minibatch (mean of {window} steps)", linewidth=0.9)
        ax.step(curve["step"], curve["validation"], where="post", label="held-out draws")
        ax.set_title(name, fontsize=8)
        ax.set_xlabel("training step")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("sum rate / manifold's on the held-out draws")
    axes[0].legend(fontsize=7, loc="lower right")
    numbers = table.groupby("model", sort=False).agg(
        steps=("step", "max"), minibatch=("minibatch", "last"), validation=("validation", "last")
    )
    return figure, numbers.reset_index()
