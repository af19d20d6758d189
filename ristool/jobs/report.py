"""`ristool report`: the paper's claims against what the saved sweeps measured, and BENCHMARKS.md's targets
against `make bench`'s numbers, as tables beside the figures, and optionally into the documents' generated blocks.

Reads the aggregated tables of the Fig. 2, Fig. 3, sensitivity, size, motion and ray-traced study folders (results.parquet/csv, rewards.parquet/csv,
as `ristool plot` reads them), the trackers' table of `make motion` (claim 8 per channel model,
`benchmarks.MOTION_TRACKING_CSV`) and `make bench`'s bench.csv; writes `<out>/claims.md` and `claims.csv`
(`claims.claims`) and, where bench.csv is there, `<out>/bench.md` and `bench.csv`
(`claims.bench_targets`), and where the motion folder holds a table, `<out>/motion.md` and `motion.csv` (the speed
figure's numbers, `figures.motion.speed_table`), each atomically (`tables.write_table`). A folder without its table is "not
measured"; a table that is there but unreadable, without its columns or rows, or with a non-numeric column is a
one-line `RistoolError` naming the file, before anything is written. `documents`: their blocks `report/claims`,
`report/bench`, `report/motion`, `report/scene` (claim 9's rows, where the ray-traced study's table is there) and
`report/trackers` (claim 8's rows per channel model, where the trackers' table is there) are filled from those files (`tables.fill_blocks`), the rest of each document left as it is.
Each document must hold a block that this run fills, closed: one with none (no `report/` block at all, or only
`report/bench` while bench.csv is not there, or only `report/motion` without the motion table) or with a begin marker but no end marker is a one-line
`RistoolError` naming it, found before anything is written.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ristool import benchmarks, claims
from ristool.errors import RistoolError
from ristool.figures import motion
from ristool.jobs.plot import FIGURES, figure_table, table_path
from ristool.tables import block_names, fill_blocks, marker, read_table, write_table

FAMILY = "report"
BLOCKS = ("claims", "bench", "motion", "scene", "trackers")
DEFAULT_BENCH = benchmarks.BENCH_CSV


def _numeric(table: pd.DataFrame, columns: tuple[str, ...], path: Path, skip: tuple[str, ...] = ()) -> pd.DataFrame:
    """`table`, after checking that each of `columns` but `skip` holds numbers: a `RistoolError` naming `path`."""
    bad = [c for c in columns if c not in skip and not pd.api.types.is_numeric_dtype(table[c])]
    if bad:
        raise RistoolError(f"{path}: the columns {', '.join(bad)} hold other values than numbers")
    return table


def measured_table(figure: str, folder: Path) -> pd.DataFrame | None:
    """`figure`'s table in `folder` (`jobs.plot.figure_table`), None where the folder holds none."""
    stem, columns = FIGURES[figure][:2]
    path = table_path(folder, stem)
    if path is None:
        return None
    return _numeric(figure_table(figure, folder), columns, path, skip=("method", "channel"))


def bench_table(path: Path) -> pd.DataFrame | None:
    """`make bench`'s rows (`benchmarks.BENCH_COLUMNS`) from `path` and from the `benchmarks.COMPANIONS` beside it
    that are there, None where `path` is not there."""
    if not path.is_file():
        return None
    tables = []
    for part in [path, *(path.with_name(name) for name in benchmarks.COMPANIONS)]:
        if part != path and not part.is_file():
            continue
        table = read_table(part)
        missing = [c for c in benchmarks.BENCH_COLUMNS if c not in table.columns]
        if missing:
            raise RistoolError(f"{part}: lacks the columns {', '.join(missing)}; is it a bench table (make bench)?")
        tables.append(_numeric(table, ("value",), part))
    return pd.concat(tables, ignore_index=True)


def tracking_table(path: Path) -> pd.DataFrame | None:
    """The trackers' shares per channel model (`benchmarks.MOTION_TRACKING_COLUMNS`) from `path`, None where it is
    not there; a table without those columns, or with shares that are not numbers, is a `RistoolError` naming it."""
    if not path.is_file():
        return None
    table = read_table(path)
    missing = [c for c in benchmarks.MOTION_TRACKING_COLUMNS if c not in table.columns]
    if missing:
        raise RistoolError(f"{path}: lacks the columns {', '.join(missing)}; is it the trackers' table (make motion)?")
    return _numeric(table, benchmarks.MOTION_TRACKING_COLUMNS, path, skip=("channel", "tracker", "warm_start"))


def check_documents(documents: list[Path], names: list[str], bench_csv: Path, tracking_csv: Path) -> None:
    """Refuse, with a one-line `RistoolError` naming the document, one that is not there, one with a block not
    closed, and one that holds none of the blocks `names` this run fills (`names`: claims, bench where
    `bench_csv` is there, motion where the motion folder holds its table, scene where the ray-traced study's
    does, trackers where `tracking_csv` is there)."""
    for document in documents:
        if not document.is_file():
            raise RistoolError(f"{document}: no such document to update (--update)")
        present = [name for name in block_names(document.read_text(), FAMILY, str(document)) if name in BLOCKS]
        if not present:
            begin, end = marker(f"{FAMILY}/claims")
            raise RistoolError(
                f"{document}: no block {FAMILY}/claims or {FAMILY}/bench to fill (--update fills the lines between "
                f"'{begin}' and '{end}')"
            )
        if not set(present) & set(names):
            needs = {
                "bench": f"{bench_csv} (make bench's table)",
                "motion": "the motion folder's results (make motion)",
                "scene": "the ray-traced study's results (make raytrace)",
                "trackers": f"{tracking_csv} (make motion's trackers)",
            }
            raise RistoolError(
                f"{document}: its block {FAMILY}/{present[0]} needs {needs[present[0]]}, which is not there"
            )


def report(
    fig2_dir: Path,
    fig3_dir: Path,
    sensitivity_dir: Path,
    out: Path,
    documents: list[Path] | None = None,
    bench_csv: Path = DEFAULT_BENCH,
    size_dir: Path = Path("results/size"),
    motion_dir: Path = Path("results/motion"),
    tracking_csv: Path = benchmarks.MOTION_TRACKING_CSV,
    raytrace_dir: Path = Path("results/raytrace"),
) -> list[str]:
    """Write the claims (and, with bench.csv, the targets) into `out`, then fill `documents`' blocks. Returns the
    files written and the blocks filled ("document: NAME"), one line each."""
    documents = documents or []
    names = (
        ["claims"]
        + (["bench"] if bench_csv.is_file() else [])
        + (["motion"] if table_path(motion_dir, "results") else [])
        + (["scene"] if table_path(raytrace_dir, "results") else [])
        + (["trackers"] if tracking_csv.is_file() else [])
    )
    check_documents(documents, names, bench_csv, tracking_csv)
    fig2 = measured_table("fig2", fig2_dir)
    fig3 = measured_table("fig3", fig3_dir)
    sensitivity = measured_table("sensitivity", sensitivity_dir)
    size_rows = measured_table("size", size_dir)
    motion_rows = measured_table("motion", motion_dir)
    tracking = tracking_table(tracking_csv)
    scene = measured_table("raytrace", raytrace_dir)
    bench = bench_table(bench_csv)
    if bench is not None and (out / "bench.csv").resolve() == bench_csv.resolve():
        raise RistoolError(f"{bench_csv}: --out {out} would write the targets over make bench's table")
    table = claims.claims(fig2, fig3, sensitivity, size_rows, motion_rows, tracking, scene)
    write_table(table, out, "claims")
    if scene is not None:
        write_table(table[table["#"] == str(claims.SCENE_CLAIM)], out, "scene")
    if tracking is not None:
        write_table(table[table["claim"].str.startswith(claims.TRACKER_CLAIM)], out, "trackers")
    if bench is not None:
        write_table(claims.bench_targets(bench), out, "bench")
    if motion_rows is not None:
        write_table(motion.speed_table(motion.motion_table(motion_rows)), out, "motion")
    written = [str(out / f"{name}.{suffix}") for name in names for suffix in ("md", "csv")]
    return written + fill_blocks(documents, FAMILY, out, tuple(names))
