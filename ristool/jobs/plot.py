"""`ristool plot fig2|fig3|sensitivity`: read a sweep's saved table, draw the figure, write PNG and PDF (and the figure's
numbers as a CSV beside them). Nothing is recomputed; a missing or malformed table is a one-line error and
nothing is written.
"""

from __future__ import annotations

from pathlib import Path
from typing import IO

import pandas as pd

from ristool.errors import RistoolError
from ristool.figures import rewards, sensitivity, throughput
from ristool.io_atomic import atomic_write
from ristool.io_tables import read_table

FIGURES = {
    "fig2": ("results", throughput.COLUMNS, throughput.render, "fig2_reach.csv", "job=evaluate (the default)"),
    "fig3": ("rewards", rewards.COLUMNS, rewards.render, "fig3_rewards.csv", "job=train"),
    "sensitivity": (
        "results",
        sensitivity.COLUMNS,
        sensitivity.render,
        "sensitivity_reach.csv",
        "the sweeps of make sensitivity",
    ),
}


def latest_train_run(root: Path = Path("results") / "train") -> Path | None:
    """The newest `ristool train` run folder under `root` that holds rewards.csv, if any."""
    runs = [p.parent for p in root.glob("*/rewards.csv")] if root.is_dir() else []
    return max(runs, key=lambda p: p.stat().st_mtime, default=None)


def load_table(folder: Path, stem: str, hint: str = "") -> pd.DataFrame:
    """`stem.parquet` in `folder`, else `stem.csv`."""
    for path in (folder / f"{stem}.parquet", folder / f"{stem}.csv"):
        if path.is_file():
            return read_table(path)
    raise RistoolError(f"{folder}: no {stem}.parquet or {stem}.csv yet; run the figure's sweep first{hint}")


def plot(figure: str, results_dir: str | None, figures_dir: str, x: str = "step") -> list[Path]:
    """Draw `figure` from its table; `x` (fig3 only): `step` or `evaluations` on the horizontal axis."""
    if figure not in FIGURES:
        raise RistoolError(f"figure {figure!r}: expected one of {', '.join(FIGURES)}")
    if x not in rewards.X_AXES or (x != "step" and figure != "fig3"):
        raise RistoolError(f"--x {x}: expected step or evaluations (fig3 only)")
    stem, columns, render, numbers_name, job = FIGURES[figure]
    folder = Path(results_dir) if results_dir else Path("results") / figure
    latest = latest_train_run() if figure == "fig3" and not results_dir else None
    hint = f", or draw one training run with --results {latest}" if latest else ""
    table = load_table(folder, stem, hint)
    missing = [column for column in columns if column not in table.columns]
    if missing or table.empty:
        what = f"lacks the columns {', '.join(missing)}" if missing else "has no rows"
        raise RistoolError(f"{folder / stem}: {what}; is it a {figure} sweep ({job})?")
    drawn, numbers = rewards.render(table, x) if figure == "fig3" else render(table)
    out = Path(figures_dir)
    written = []
    for suffix in ("png", "pdf"):
        path = out / f"{figure}.{suffix}"

        def save(f: IO[bytes], file_format: str = suffix) -> None:
            drawn.savefig(f, format=file_format, dpi=150)

        written.append(atomic_write(path, save))
    written.append(atomic_write(out / numbers_name, lambda f: f.write(numbers.to_csv(index=False).encode())))
    return written
