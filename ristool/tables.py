"""The tables ristool reads and writes: reading a saved table (metrics, rewards, aggregated results, bench.csv)
with one error for a damaged file (`read_table`); the one table writer (the benchmarks, the claims report), each
table as CSV and markdown side by side (atomically, after every row where a caller writes as it goes); and the
generated blocks of the documents filled from those markdown files.

A generated block is the text between `<!-- begin generated: NAME -->` and `<!-- end generated: NAME -->` in
a document (BENCHMARKS.md, REPRODUCTION.md, docs/ablation.md, README.md), NAME = FAMILY/TABLE (`learners/ceiling`,
`ddpg/ablation`, `report/claims`, `config/methods`); a measurement's content is the file `<out>/TABLE.md` that
family wrote (`fill_blocks`), the lists read from the code are written by `config/docs.py`. A block whose begin
marker ends its line holds lines of its own (a table); one whose begin marker is followed by text on the same line
holds a list inline (in a sentence or a table cell).
"""

from __future__ import annotations

import math
import re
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
    finished; with `show`, each row printed as it comes too."""

    def __init__(self, out: Path | None = None, name: str = "", show: bool = False) -> None:
        super().__init__()
        self.out, self.name, self.show = out, name, show

    def append(self, row: object) -> None:
        super().append(row)
        if self.out is not None:
            write_table(pd.DataFrame(list(self)), self.out, self.name)
        if self.show:
            print(row, flush=True)


def marker(name: str) -> tuple[str, str]:
    """The begin and end markers of the block `name` (FAMILY/TABLE)."""
    return f"<!-- begin generated: {name} -->", f"<!-- end generated: {name} -->"


MARKER = re.compile(r"<!-- (begin|end) generated: ([\w.-]+)/([\w./-]+) -->")


def _not_closed(where: str, name: str) -> RistoolError:
    """The error of a block `name` of the document `where` whose end marker does not follow its begin marker."""
    return RistoolError(f"{where}: the block {name} is not closed: no '{marker(name)[1]}' after its begin marker")


def block_names(text: str, family: str, where: str) -> list[str]:
    """The names (NAME of FAMILY/NAME) of `family`'s blocks in `text`, in order, each once. A begin marker without
    its end marker after it, or an end marker without its begin marker before it, is a one-line `RistoolError`
    naming `where` (the document) and the block."""
    names: list[str] = []
    opened: str | None = None
    for match in MARKER.finditer(text):
        kind, of, name = match.groups()
        if of != family:
            continue
        if kind == "begin" and opened is None:
            opened = name
        elif kind == "end" and opened == name:
            names.append(name)
            opened = None
        elif kind == "begin":
            raise _not_closed(where, f"{family}/{opened}")
        else:
            raise RistoolError(f"{where}: '{match.group(0)}' without its begin marker before it")
    if opened is not None:
        raise _not_closed(where, f"{family}/{opened}")
    return list(dict.fromkeys(names))


def fill_text(text: str, name: str, content: str) -> str:
    """`text` with every block `name` holding `content`. A block whose begin marker ends its line holds it on lines
    of their own, each indented as the begin marker is (a table in a list item), the end marker on the line after;
    an inline block holds it on its line (`content` then has no newline)."""
    begin, end = marker(name)
    pattern = re.compile(rf"(?P<indent>[ \t]*){re.escape(begin)}(?P<block>\n?).*?{re.escape(end)}", re.DOTALL)

    def filled(match: re.Match[str]) -> str:
        head = match.group("indent")
        if not match.group("block"):
            return f"{head}{begin}{content}{end}"
        indent = head if match.start() == 0 or text[match.start() - 1] == "\n" else ""
        lines = content.splitlines(keepends=True)
        body = "".join(f"{indent}{line}" if line.strip() else line for line in lines)
        if body and not body.endswith("\n"):
            body += "\n"
        return f"{head}{begin}\n{body}{indent}{end}"

    return pattern.sub(filled, text)


def fill_blocks(documents: list[Path], family: str, out: Path, names: tuple[str, ...]) -> list[str]:
    """Replace each block `family/NAME` of `documents` by `<out>/NAME.md`; a block without its file, or a file
    without its block, is left as it stands. A block not closed is a `RistoolError` (`block_names`), found before
    any document is written. Returns the blocks filled, as "document: NAME"."""
    filled, texts = [], {}
    for document in documents:
        text = document.read_text()
        present = block_names(text, family, str(document))
        for name in names:
            table = out / f"{name}.md"
            if name in present and table.is_file():
                text = fill_text(text, f"{family}/{name}", table.read_text())
                filled.append(f"{document}: {name}")
        texts[document] = text
    for document, text in texts.items():
        atomic_write_text(document, text)
    return filled
