"""What runs inside a launcher's task: a list of sweep jobs, each in its own run folder.

    <sweep_dir>/jobs/<name>/              the job's run folder (config.yaml, metrics.csv or rewards.csv, ...)
    <sweep_dir>/jobs/<name>/result.json   written last, atomically: the job is finished (its spec, its summary,
                                          the draws it holds and their `identity.draw_key`)
    <sweep_dir>/failures/<name>.json      the overrides and the one-line error of a job that failed

A job holds an exclusive lock (`jobs/.<name>.lock`) while it runs, so two sweeps sharing a folder never run the
same job at once: the second waits, then finds it finished. A train job that a kill interrupted resumes from its
checkpoint. A failing job is recorded and the task goes on with its next job.
"""

from __future__ import annotations

import datetime as dt
import fcntl
import json
import shutil
import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ristool.errors import RistoolError
from ristool.io_atomic import atomic_write_text

RESULT = "result.json"
JOB_KINDS = ("evaluate", "train")


@dataclass
class JobSpec:
    name: str  # the run folder's name under jobs/
    job: str  # evaluate | train
    overrides: list[str]  # every override of this job (swept and fixed)
    params: dict[str, str] = field(default_factory=dict)  # key -> value of each override, for the result table
    identity: str = ""  # `sweeps.identity.identity` of its settings
    base: str = ""  # the job's first part's folder name, where this part adds realizations to it ("": itself)


def quoted(text: str) -> str:
    """`text` as a quoted Hydra override value (paths may hold '=', spaces or brackets)."""
    return "'" + text.replace("\\", "\\\\").replace("'", "\\'") + "'"


def job_folder(sweep_dir: Path, name: str) -> Path:
    return Path(sweep_dir) / "jobs" / name


def failure_file(sweep_dir: Path, name: str) -> Path:
    return Path(sweep_dir) / "failures" / f"{name}.json"


def is_finished(sweep_dir: Path, name: str) -> bool:
    return (job_folder(sweep_dir, name) / RESULT).is_file()


@contextmanager
def job_lock(sweep_dir: Path, name: str) -> Iterator[None]:
    path = Path(sweep_dir) / "jobs" / f".{name}.lock"
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _execute(spec: JobSpec, overrides: list[str]) -> dict[str, Any]:
    """Compose the job's config and run it; returns what its record holds beside the spec: its summary, the draws
    it holds (an evaluation's first realization and count; None for a channel file's or a train job) and
    `sweeps.identity.draw_key` of its config."""
    import yaml

    from ristool.config.compose import load_config, to_yaml
    from ristool.sweeps.identity import draw_key

    cfg = load_config(overrides, job=spec.job)
    held: dict[str, Any] = {"draw_key": draw_key(yaml.safe_load(to_yaml(cfg)), spec.job)}
    if spec.job == "evaluate":
        from ristool.jobs.evaluate import evaluate

        drawn = cfg.channel_file is None
        held.update(
            first_realization=cfg.profile.first_realization if drawn else 0,
            realizations=cfg.profile.realizations if drawn else None,
        )
        return {"summary": evaluate(cfg, overrides).summary, **held}
    from ristool.jobs.train import train

    return {"summary": train(cfg, overrides).summary, **held}


def _now() -> str:
    return dt.datetime.now().isoformat(timespec="seconds")


def run_job(sweep_dir: Path, spec: JobSpec, launch: str = "") -> str:
    """Run one job unless it is finished; returns "done", "skipped" or "failed"."""
    sweep_dir = Path(sweep_dir)
    with job_lock(sweep_dir, spec.name):
        if is_finished(sweep_dir, spec.name):
            return "skipped"
        folder = job_folder(sweep_dir, spec.name)
        for stale in folder.parent.glob(f".{spec.name}.*.tmp"):  # a killed attempt's staging folder
            shutil.rmtree(stale, ignore_errors=True)
        overrides = [*spec.overrides, f"output_dir={quoted(str(folder))}"]
        if spec.job == "train" and (folder / "checkpoint.pt").is_file():
            overrides.append("resume=true")
        elif folder.exists():  # an interrupted attempt of this job's own: redone in its folder
            overrides.append("overwrite=true")
        try:
            outcome = _execute(spec, overrides)
        except Exception as error:  # recorded, so that the other jobs go on
            message = " ".join(str(error).split()) or type(error).__name__
            record = {
                "name": spec.name,
                "overrides": spec.overrides,
                "error": message if isinstance(error, RistoolError) else f"{type(error).__name__}: {message}",
                "launch": launch,
                "at": _now(),
                "traceback": None if isinstance(error, RistoolError) else traceback.format_exc(),
            }
            atomic_write_text(failure_file(sweep_dir, spec.name), json.dumps(record, indent=1))
            return "failed"
        result = {**asdict(spec), **outcome, "finished_at": _now()}
        atomic_write_text(folder / RESULT, json.dumps(result, indent=1, default=str))
        failure_file(sweep_dir, spec.name).unlink(missing_ok=True)
        return "done"


def run_chunk(manifest_path: str, chunk: int) -> list[str]:
    """The task function behind Hydra: run the manifest's chunk `chunk`, job after job."""
    manifest = json.loads(Path(manifest_path).read_text())
    if manifest.get("threads_per_job"):
        import torch

        torch.set_num_threads(int(manifest["threads_per_job"]))
    specs = {job["name"]: JobSpec(**job) for job in manifest["jobs"]}
    sweep_dir = Path(manifest["sweep_dir"])
    with _outside_hydra_app():
        return [run_job(sweep_dir, specs[name], manifest["launch"]) for name in manifest["chunks"][chunk]]


@contextmanager
def _outside_hydra_app() -> Iterator[None]:
    """The jobs compose their own configs (Hydra's compose API), which needs Hydra's global state free: set the
    launching app's state aside while they run and put it back for the launcher."""
    from hydra.core.global_hydra import GlobalHydra
    from hydra.initialize import get_gh_backup, restore_gh_from_backup

    backup = get_gh_backup()
    GlobalHydra.instance().clear()
    try:
        yield
    finally:
        restore_gh_from_backup(backup)
