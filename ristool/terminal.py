"""What the command line prints on the terminal: a job's summary and a sweep's (the jobs return data; this module
only formats it, with rich). Every key and value can be read in an 80-column terminal: an interval is printed
beside its mean ("25.2 [13.0, 37.5]"), long values fold, and a sweep's table that is wider than the terminal is
printed stacked, a block per row."""

from __future__ import annotations

import math
from typing import Any

import pandas as pd
from rich.console import Console
from rich.table import Table

from ristool import intervals

LOW, HIGH = "_ci_low", "_ci_high"  # the columns of an interval (`intervals.columns`)


def _fmt(value: Any) -> str:
    """A value as a cell: a float to 4 significant digits, anything else as it prints."""
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _with_interval(mean: Any, low: Any, high: Any) -> str:
    """'mean [low, high]' ('[low, high]' without a mean, None), or the mean alone where the interval is not known
    (NaN ends)."""
    known = all(isinstance(end, float) and math.isfinite(end) for end in (low, high))
    interval = f"[{_fmt(low)}, {_fmt(high)}]" if known else ""
    return " ".join(part for part in ("" if mean is None else _fmt(mean), interval) if part) or "nan"


def _mean_of(name: str, keys: list[str]) -> str:
    """The key an interval `name_ci_low` / `name_ci_high` belongs to: `name` itself, else the first key that
    starts with `name_` and is not an interval's end (`sum_rate` -> `sum_rate_bps_hz`); `name` where none does."""
    if name in keys:
        return name
    return next((k for k in keys if k.startswith(f"{name}_") and not k.endswith((LOW, HIGH))), name)


def merged(values: dict[str, Any]) -> dict[str, str]:
    """`values` as printed cells: each interval's two ends written beside its mean, in the mean's place (an
    interval without a mean, alone in the place of its low end)."""
    keys = list(values)
    names = [k.removesuffix(LOW) for k in keys if k.endswith(LOW) and k.removesuffix(LOW) + HIGH in values]
    owner = {name: _mean_of(name, keys) for name in names}  # the key each interval is printed beside
    beside = {mean: name for name, mean in owner.items()}
    ends = {name + end for name in names for end in (LOW, HIGH)}
    cells = {}
    for key in keys:
        if key in ends:
            name = key.removesuffix(LOW)
            if key.endswith(LOW) and owner[name] not in values:  # no mean: in its low end's place
                cells[name] = _with_interval(None, values[key], values[name + HIGH])
        elif key in beside:
            cells[key] = _with_interval(values[key], values[beside[key] + LOW], values[beside[key] + HIGH])
        else:
            cells[key] = _fmt(values[key])
    return cells


def print_summary(summary: dict[str, Any], title: str) -> None:
    """Print `summary` as a two-column table (quantity, value) under `title`, each interval beside its mean."""
    table = Table(title=title, show_header=True, header_style="bold")
    table.add_column("quantity", overflow="fold")
    table.add_column("value", justify="right", overflow="fold")
    for key, value in merged(summary).items():
        table.add_row(key, value)
    Console().print(table)


MAX_ROWS = 40


def _sweep_table(rows: list[dict[str, str]], left: set[str]) -> Table:
    table = Table(header_style="bold")
    for column in rows[0]:
        table.add_column(column, justify="left" if column in left else "right", overflow="fold")
    for row in rows:
        table.add_row(*row.values())
    return table


def print_sweep(result: Any) -> None:
    """Print a sweep's summary table (its first `MAX_ROWS` rows, stacked a block per row where the table is wider
    than the terminal), its tables' files, the job counts and each failure with its overrides."""
    console = Console()
    summary: pd.DataFrame | None = result.summary
    if summary is not None:
        keys = list(summary.columns[: list(summary.columns).index("rows")])  # the swept keys (`sweep_summary`)
        rows = [
            merged(dict(zip(summary.columns, row, strict=True))) for row in summary.head(MAX_ROWS).itertuples(False)
        ]
        table = _sweep_table(rows, {c for c in summary.columns if summary[c].dtype == object})
        console.print(f"sweep: {result.sweep_dir}", style="italic", markup=False, soft_wrap=True)
        if console.measure(table, options=console.options.update(max_width=10**4)).maximum <= console.width:
            console.print(table)
        else:  # stacked: a heading of the swept keys' values per row, then each of its values on a line
            for row in rows:
                heading = ", ".join(f"{k}={row[k]}" for k in keys if k in row) + f" ({row['rows']} rows)"
                console.print(heading, style="bold", markup=False, soft_wrap=True)
                for key, value in row.items():
                    if key not in keys and key != "rows":
                        console.print(f"  {key}: {value}", markup=False, soft_wrap=True)
        if len(summary) > MAX_ROWS:
            console.print(f"... {len(summary) - MAX_ROWS} more rows")
        fewest = int(summary["rows"].min())
        if fewest >= intervals.MIN_DRAWS:
            console.print(f"[low, high]: the mean's {intervals.LEVEL:.0%} interval over the rows", markup=False)
        else:
            console.print(f"intervals where rows < {intervals.MIN_DRAWS}: {intervals.few_draws(fewest)}", markup=False)
        console.print("tables: " + ", ".join(str(path) for path in result.tables.files), soft_wrap=True)
    extended = f" ({result.extended} only for their new realizations)" if getattr(result, "extended", 0) else ""
    console.print(
        f"{result.jobs} jobs: {result.done} run{extended}, {result.skipped} already finished, "
        f"{len(result.failures)} failed"
    )
    for failure in result.failures:
        console.print(f"failed: {' '.join(failure.overrides)}: {failure.error}", soft_wrap=True, markup=False)
