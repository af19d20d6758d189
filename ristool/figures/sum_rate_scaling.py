"""The sum-rate evaluation's cost against the cascade (results/bench/sum_rate_scaling.png, beside `make bench`'s
bench.csv): seconds per realization against sum_i N_i N_(i-1) (N_0 = M), log-log, with the line linear in it
through the largest size.

Input: bench.csv's rows (`benchmarks.BENCH_COLUMNS`); its `sum_rate` rows are drawn. The numbers: per size, the
cascade and the seconds per realization.
"""

from __future__ import annotations

import pandas as pd
from matplotlib.figure import Figure

from ristool.benchmarks import BENCH_COLUMNS

COLUMNS = BENCH_COLUMNS


def render(table: pd.DataFrame) -> tuple[Figure, pd.DataFrame]:
    rows = table[table["benchmark"] == "sum_rate"].pivot_table(index="size", columns="metric", values="value")
    rows = rows.dropna(subset=["cascade_size"]).sort_values("cascade_size")
    figure = Figure(figsize=(6, 4), layout="constrained")
    ax = figure.add_subplot()
    x, y = rows["cascade_size"], 1 / rows["realizations_per_s"]
    ax.loglog(x, y, "o")
    for name, xi, yi in zip(rows.index, x, y, strict=True):
        ax.annotate(name, (xi, yi), fontsize=6, xytext=(3, 3), textcoords="offset points")
    linear = y.iloc[-1] / x.iloc[-1]
    ax.loglog(x, linear * x, "--", color="0.5", label="linear in Σ N_i N_(i-1)")
    ax.set_xlabel("Σ_i N_i N_(i-1) (N_0 = M)")
    ax.set_ylabel("seconds per realization")
    ax.set_title("Sum-rate evaluation cost (batched)", fontsize=9)
    ax.legend(fontsize=8)
    numbers = pd.DataFrame({"size": rows.index, "cascade_size": x.to_numpy(), "s_per_realization": y.to_numpy()})
    return figure, numbers
