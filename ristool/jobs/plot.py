"""`ristool plot fig2|fig3|sensitivity|size|motion|raytrace`: read a sweep's saved table, draw the figure, write PNG and PDF (and the figure's
numbers as a CSV beside them). Nothing is recomputed; a missing or malformed table is a one-line error and
nothing is written.
"""

from __future__ import annotations

from pathlib import Path
from typing import IO

import pandas as pd
import pyarrow.parquet as pq

from ristool.errors import RistoolError
from ristool.figures import motion, raytrace, rewards, sensitivity, size, throughput
from ristool.io_atomic import atomic_write
from ristool.tables import read_table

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
    "size": ("results", size.COLUMNS, size.render, "size_reach.csv", "a sweep over elements and distance"),
    "motion": ("results", motion.COLUMNS, motion.render, "motion_speed.csv", "a sweep over speed_m_s"),
    "raytrace": (
        "results",
        raytrace.COLUMNS,
        raytrace.render,
        "raytrace_reach.csv",
        "make raytrace's sweeps (channel=raytraced beside a stochastic model)",
    ),
}


def table_path(folder: Path, stem: str) -> Path | None:
    """`stem.parquet` in `folder`, else `stem.csv`; None where neither is there."""
    paths = [path for path in (folder / f"{stem}.parquet", folder / f"{stem}.csv") if path.is_file()]
    return paths[0] if paths else None


def _has_columns(path: Path, columns: tuple[str, ...]) -> bool:
    """Whether the table at `path` names every one of `columns` (its header only is read); False if unreadable."""
    try:
        names = pq.read_schema(path).names if path.suffix == ".parquet" else list(pd.read_csv(path, nrows=0).columns)
    except Exception:  # a damaged or foreign file does not fit; pyarrow and pandas raise many types
        return False
    return set(columns) <= set(names)


def latest_run(root: Path, stem: str, columns: tuple[str, ...] = ()) -> Path | None:
    """The newest run folder directly under `root` (by its table's modification time) holding a `stem` table
    (`table_path`) whose columns include `columns`; None where there is none."""
    tables = [table_path(folder, stem) for folder in root.iterdir() if folder.is_dir()] if root.is_dir() else []
    fitting = [path for path in tables if path is not None and _has_columns(path, columns)]
    return max(fitting, key=lambda path: path.stat().st_mtime).parent if fitting else None


def latest_train_run(root: Path = Path("results") / "train") -> Path | None:
    """The newest `ristool train` run folder under `root` that holds rewards.csv, if any."""
    return latest_run(root, "rewards")


def load_table(folder: Path, stem: str, hint: str = "") -> pd.DataFrame:
    """`stem.parquet` in `folder`, else `stem.csv`."""
    path = table_path(folder, stem)
    if path is None:
        raise RistoolError(f"{folder}: no {stem}.parquet or {stem}.csv yet; run the figure's sweep first{hint}")
    return read_table(path)


def figure_table(figure: str, folder: Path, hint: str = "") -> pd.DataFrame:
    """`figure`'s table in `folder` (`load_table`), checked for the figure's columns and for rows: a one-line
    `RistoolError` naming the file otherwise."""
    stem, columns, _, _, job = FIGURES[figure]
    table = load_table(folder, stem, hint)
    missing = [column for column in columns if column not in table.columns]
    if missing or table.empty:
        what = f"lacks the columns {', '.join(missing)}" if missing else "has no rows"
        raise RistoolError(f"{folder / stem}: {what}; is it a {figure} sweep ({job})?")
    return table


def _hint(figure: str) -> str:
    """Where the figure's default folder has no table: the latest run that could be drawn instead."""
    if figure == "fig3":
        latest = latest_train_run()
        return f", or draw one training run with --results {latest}" if latest else ""
    stem, columns = FIGURES[figure][:2]
    latest = latest_run(Path("results") / "sweep", stem, columns)
    return f", or draw the latest sweep with --results {latest}" if latest else ""


def plot(figure: str, results_dir: str | None, figures_dir: str, x: str = "step") -> list[Path]:
    """Draw `figure` from its table; `x` (fig3 only): `step` or `evaluations` on the horizontal axis
    (`figures.rewards.render`). Returns the files written: PNG, PDF and the figure's numbers."""
    if figure not in FIGURES:
        raise RistoolError(f"figure {figure!r}: expected one of {', '.join(FIGURES)}")
    if x not in rewards.X_AXES or (x != "step" and figure != "fig3"):
        raise RistoolError(f"--x {x}: expected step or evaluations (fig3 only)")
    _, _, render, numbers_name, _ = FIGURES[figure]
    folder = Path(results_dir) if results_dir else Path("results") / figure
    hint = "" if results_dir or table_path(folder, FIGURES[figure][0]) else _hint(figure)
    table = figure_table(figure, folder, hint)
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
