"""One tidy table from every finished job of a sweep folder.

    results.parquet / results.csv   evaluate jobs: one row per (job, realization), the job's metrics.csv;
                                    train jobs: one row per job, its final and best reward
    rewards.parquet / rewards.csv   train jobs: one row per (job, step), the job's rewards.csv

Each row carries the job's name and its settings as columns (`distance`, `method.max_iterations`, ...), except
where the job's own file already holds that column (`method`, `hop`, `seed`: the resolved values win). Every
finished job in `jobs/` is read, whichever sweep ran it, so sweeps that share a folder share one table, and every
draw is in it once (`Draws`): a realization of one setting (`sweeps.identity.draw_key`) held by two folders (an
earlier version's, or jobs whose overrides differ but resolve to one config) is one row. The tables are written
atomically under a lock.
"""

from __future__ import annotations

import fcntl
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ristool import intervals
from ristool.config.schema import TRAIN_METHOD
from ristool.errors import RistoolError
from ristool.io_atomic import atomic_write
from ristool.sweeps.records import finished_jobs
from ristool.sweeps.runner import RESULT
from ristool.tables import read_table

RESULTS, REWARDS = "results", "rewards"
REQUIRED = {  # the columns a finished job's table must hold
    "metrics.csv": ("realization", "method", "sum_rate_bps_hz", "throughput_bps"),
    "rewards.csv": ("step", "reward", "average_reward"),
}


@dataclass
class Aggregate:
    results: pd.DataFrame
    rewards: pd.DataFrame | None
    files: list[Path]


def _read_job_table(folder: Path, name: str) -> pd.DataFrame:
    table = read_table(folder / name)
    missing = [column for column in REQUIRED[name] if column not in table.columns]
    if missing:
        raise RistoolError(
            f"{folder / name}: corrupted (no {', '.join(missing)} column); delete {folder / RESULT} to rerun the job"
        )
    return table


def _typed(values: pd.Series) -> pd.Series:
    numeric = pd.to_numeric(values, errors="coerce")
    return numeric if numeric.notna().all() else values.astype(str)


def _with_params(table: pd.DataFrame, result: dict, name: str) -> pd.DataFrame:
    table = table.copy()
    table.insert(0, "job", name)
    for key, value in result["params"].items():
        if key not in table.columns:
            table[key] = value
    return table


SAME_DRAW_RTOL = 1e-4
"""How closely two folders' rows of one draw must agree to be one draw: a draw solved among other realizations
keeps its rate to 1e-4 of itself (es's perturbations and stopping are per realization, in torch's batched kernels;
tests/test_draws.py), and a draw solved alone or in the same batch is the same to the bit."""


class Draws:
    """The draws read so far, each once: (`records.FinishedJob.draw_key`, realization) -> (its value, the folder
    that holds it). A draw held again is left out; held again with another value, it is a `RistoolError` that
    names both folders."""

    def __init__(self) -> None:
        self.seen: dict[tuple[str, int], tuple[float, Path]] = {}

    def new(self, key: str, numbers: list[int], values: list[float], folder: Path, what: str) -> list[bool]:
        """Per row, whether it is a draw not read before."""
        fresh = []
        for number, value in zip(numbers, values, strict=True):
            if (key, number) not in self.seen:
                self.seen[(key, number)] = (value, folder)
                fresh.append(True)
                continue
            before, other = self.seen[(key, number)]
            if not np.isclose(value, before, rtol=SAME_DRAW_RTOL, atol=0.0, equal_nan=True):
                raise RistoolError(
                    f"{other} and {folder} hold {what} {number} of the same setting with different results "
                    f"({before:.6g} and {value:.6g}); delete the folder whose run is not wanted, then aggregate again"
                )
            fresh.append(False)
        return fresh


def _concat(tables: list[pd.DataFrame], param_keys: set[str]) -> pd.DataFrame:
    table = pd.concat(tables, ignore_index=True, sort=False)
    for key in param_keys & set(table.columns):
        table[key] = _typed(table[key])
    return table


def _write(table: pd.DataFrame, folder: Path, stem: str) -> list[Path]:
    parquet, csv = folder / f"{stem}.parquet", folder / f"{stem}.csv"
    atomic_write(parquet, lambda f: table.to_parquet(f, index=False))
    atomic_write(csv, lambda f: f.write(table.to_csv(index=False).encode()))
    return [parquet, csv]


def read_job_tables(sweep_dir: Path) -> Aggregate:
    """The tables of every finished job under `sweep_dir/jobs`, without writing anything: every draw once
    (`Draws`), whichever folders hold it: an evaluation's realization, a train job's run."""
    results, rewards, param_keys = [], [], set()
    draws = Draws()
    for finished in finished_jobs(sweep_dir):
        result, folder = finished.record, finished.folder
        param_keys |= set(result["params"])
        if finished.job == "evaluate":
            table = _read_job_table(folder, "metrics.csv")
            numbers = table["realization"].astype(int).tolist()
            fresh = draws.new(finished.draw_key, numbers, table["sum_rate_bps_hz"].tolist(), folder, "realization")
            results.append(_with_params(table[fresh], result, finished.name))
            continue
        # a sweep written before train summaries named their method: method=NAME if swept, else the default
        summary = {"method": result["params"].get("method", TRAIN_METHOD), **result.get("summary", {})}
        reward = float(summary.get("final_average_reward", np.nan))
        if draws.new(finished.draw_key, [0], [reward], folder, "training run")[0]:
            rewards.append(_with_params(_read_job_table(folder, "rewards.csv"), result, finished.name))
            results.append(_with_params(pd.DataFrame([summary]), result, finished.name))
    if not results:
        raise RistoolError(f"{sweep_dir}: no finished jobs to aggregate")
    return Aggregate(
        results=_concat(results, param_keys),
        rewards=_concat(rewards, param_keys) if rewards else None,
        files=[],
    )


def aggregate(sweep_dir: Path) -> Aggregate:
    """Read every finished job and write results.{parquet,csv} (and rewards.{parquet,csv} for train jobs)."""
    sweep_dir = Path(sweep_dir)
    with open(sweep_dir / ".aggregate.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        tables = read_job_tables(sweep_dir)
        tables.files = _write(tables.results, sweep_dir, RESULTS)
        if tables.rewards is not None:
            tables.files += _write(tables.rewards, sweep_dir, REWARDS)
    return tables


def _with_intervals(groups: pd.core.groupby.DataFrameGroupBy, columns: list[str]) -> pd.DataFrame:
    """Per group: each column's mean and its interval over the group's rows (`name_ci_low`, `name_ci_high`,
    `intervals.nonnegative_interval` at `intervals.LEVEL`: every column summed up is a rate, a reward or a ratio
    of them; NaN from fewer than `intervals.MIN_DRAWS` rows)."""
    out = []
    for key, group in groups:
        row: dict[str, object] = {"rows": len(group)}
        for column in columns:
            values = group[column].to_numpy(float)
            row[column] = float(values.mean())
            row.update(intervals.columns(column, intervals.nonnegative_interval(values)))
        out.append(pd.Series(row, name=key))
    return pd.DataFrame(out)


def sweep_summary(results: pd.DataFrame, swept: list[str]) -> pd.DataFrame:
    """Per combination of the swept keys: the mean sum rate and throughput (evaluate: over the realizations) or
    rewards (train: over the jobs, the seeds where seed is not swept), each with its interval (`_with_intervals`)."""
    keys = [key for key in swept if key in results.columns] or ["job"]
    groups = results.groupby(keys, sort=True, dropna=False)
    if "sum_rate_bps_hz" in results.columns:
        table = _with_intervals(groups, ["sum_rate_bps_hz", "throughput_bps"])
        table["throughput_gbps"] = table.pop("throughput_bps") / 1e9
        for end in ("low", "high"):
            table[f"throughput_gbps_ci_{end}"] = table.pop(f"throughput_bps_ci_{end}") / 1e9
    else:
        measured = ("final_average_reward", "best_reward", "final_over_initial", "final_over_reference")
        table = _with_intervals(groups, [c for c in measured if c in results.columns])
    table.index = pd.MultiIndex.from_tuples([k if isinstance(k, tuple) else (k,) for k in table.index], names=keys)
    return table.astype({"rows": int}).reset_index()
