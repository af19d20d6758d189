"""The tables ristool reads and writes: reading a saved table (metrics, rewards, aggregated results, bench.csv)
with one error for a damaged file (`read_table`); the one table writer (the benchmarks, the claims report), each
table as CSV and markdown side by side (atomically, after every row where a caller writes as it goes); and the
generated blocks of the documents filled from those markdown files.

A generated block is the text between `<!-- begin generated: NAME -->` and `<!-- end generated: NAME -->` in
BENCHMARKS.md or docs/ablation.md, NAME = FAMILY/TABLE (`learners/ceiling`, `ddpg/ablation`); its content is the
file `<out>/TABLE.md` that family wrote.
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from ristool.errors import RistoolError
from ristool.io_atomic import atomic_write_text


def read_table(path: Path) -> pd.DataFrame:
    """A .parquet or .csv table; a damaged one is a `RistoolError` naming the file."""
    try:
        return pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    except Exception as error:  # pyarrow and pandas raise many types for a damaged file
        raise RistoolError(f"{path}: unreadable table ({' '.join(str(error).split())[:100]})") from None


def cell(value: object) -> str:
    """A table cell: a float to 3 decimals (none from 10 up), NaN as n/a; anything else as it prints."""
    if isinstance(value, float):
        if math.isnan(value):
            return "n/a"
        return f"{value:.3f}" if abs(value) < 10 else f"{value:.0f}"
    return str(value)


def markdown(table: pd.DataFrame) -> str:
    """`table` as a markdown table, one row per row, its columns as the header."""
    columns = [str(c) for c in table.columns]
    lines = ["| " + " | ".join(columns) + " |", "|" + " --- |" * len(columns)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in table.itertuples(index=False)]
    return "\n".join(lines) + "\n"


def write_table(table: pd.DataFrame, out: Path, name: str) -> None:
    """`<out>/<name>.csv` and `<out>/<name>.md`."""
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / f"{name}.csv", table.to_csv(index=False))
    atomic_write_text(out / f"{name}.md", markdown(table))


class Rows(list):
    """A table's rows, written (`write_table`) after every row, so that a run stopped early leaves the rows it
    finished."""

    def __init__(self, out: Path | None = None, name: str = "") -> None:
        super().__init__()
        self.out, self.name = out, name

    def append(self, row: object) -> None:
        super().append(row)
        if self.out is not None:
            write_table(pd.DataFrame(list(self)), self.out, self.name)


def marker(name: str) -> tuple[str, str]:
    return f"<!-- begin generated: {name} -->", f"<!-- end generated: {name} -->"


def fill_blocks(documents: list[Path], family: str, out: Path, names: tuple[str, ...]) -> list[str]:
    """Replace each block `family/NAME` of `documents` by `<out>/NAME.md`; a block without its file, or a file
    without its block, is left as it stands. Returns the blocks filled, as "document: NAME"."""
    filled = []
    for document in documents:
        text = document.read_text()
        for name in names:
            begin, end = marker(f"{family}/{name}")
            table = out / f"{name}.md"
            if begin in text and end in text and table.is_file():
                head, rest = text.split(begin, 1)
                _, tail = rest.split(end, 1)
                text = f"{head}{begin}\n{table.read_text()}{end}{tail}"
                filled.append(f"{document}: {name}")
        atomic_write_text(document, text)
    return filled
