"""What the command line prints on the terminal: a job's summary and a sweep's (the jobs return data; this module
only formats it, with rich)."""

from __future__ import annotations

from typing import Any

from rich.console import Console
from rich.table import Table


def _fmt(value: Any) -> str:
    """A value as a cell: a float to 4 significant digits, anything else as it prints."""
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def print_summary(summary: dict[str, Any], title: str) -> None:
    """Print `summary` as a two-column table (quantity, value) under `title`."""
    table = Table(title=title, show_header=True, header_style="bold")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for key, value in summary.items():
        table.add_row(key, _fmt(value))
    Console().print(table)


MAX_ROWS = 40


def print_sweep(result: Any) -> None:
    """Print a sweep's summary table (its first `MAX_ROWS` rows), its tables' files, the job counts and each
    failure with its overrides."""
    console = Console()
    summary = result.summary
    if summary is not None:
        table = Table(title=f"sweep: {result.sweep_dir}", header_style="bold")
        for column in summary.columns:
            table.add_column(str(column), justify="left" if summary[column].dtype == object else "right")
        for row in summary.head(MAX_ROWS).itertuples(index=False):
            table.add_row(*(_fmt(value) for value in row))
        console.print(table)
        if len(summary) > MAX_ROWS:
            console.print(f"... {len(summary) - MAX_ROWS} more rows")
        console.print("tables: " + ", ".join(str(path) for path in result.tables.files))
    console.print(
        f"{result.jobs} jobs: {result.done} run, {result.skipped} already finished, {len(result.failures)} failed"
    )
    for failure in result.failures:
        console.print(f"failed: {' '.join(failure.overrides)}: {failure.error}", soft_wrap=True, highlight=False)
