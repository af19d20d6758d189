"""`ristool sweep`: a grid of jobs over any keys, run through a Hydra launcher, aggregated into one table.

    ristool sweep method=zf,ao,ddpg hop=1,2 distance=1:20 seed=0:4 output_dir=results/mysweep
    ristool sweep job=train pt=5,20,30 seed=0:2 system=fig3 launcher=slurm launcher.partition=gpu device=cuda

Keys of the sweep itself: `job` (evaluate | train), `launcher` (basic | joblib | submitit_local | slurm) with its
settings `launcher.KEY=VALUE`, and `output_dir` (the sweep folder, default results/sweep/<timestamp>). Every
other override is a job override; `a:b`, `a:b:step` and `x,y,z` values make the grid (their product).

Before anything is written, each value of each swept key is composed once and checked, so an unknown key or a
bad value is a one-line error; the same compositions give each value as the config holds it, from which a job's
identity and folder name come (`sweeps.identity`: however its overrides are ordered or written, one job is one
folder). Jobs whose folders hold every draw they ask for are skipped; a job asked for more realizations than its
folders hold runs only the new ones, in a folder beside its first (`pending_specs`); interrupted ones are redone
(a train job resumes from its checkpoint). The launch runs as a Hydra multirun in a child process while this
process draws a progress bar from the jobs' result files.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from itertools import product
from pathlib import Path
from typing import Any

import pandas as pd
import yaml
from tqdm import tqdm

from ristool import __version__
from ristool.config.compose import CONF_ENV, config_dir, current_name, group_options, load_config, to_yaml
from ristool.config.schema import DEFAULT_LAUNCHER
from ristool.errors import RistoolError
from ristool.io_atomic import atomic_write_text
from ristool.sweeps import launchers
from ristool.sweeps.aggregate import Aggregate, aggregate, sweep_summary
from ristool.sweeps.identity import (
    REALIZATION_KEYS,
    as_text,
    folder_name,
    identity,
    job_settings,
    setting_key,
    setting_value,
)
from ristool.sweeps.ranges import expand_values
from ristool.sweeps.records import finished_jobs
from ristool.sweeps.runner import JOB_KINDS, JobSpec, failure_file, is_finished, quoted

POLL_S = 0.5


class LaunchError(Exception):
    """The launcher itself failed (not a job): exit code 1, with the log's path."""


@dataclass
class SweepRequest:
    job: str
    launcher: Any  # one of LAUNCHER_SCHEMAS
    sweep_dir: Path
    grid: dict[str, list[str]]  # key -> its values, in command-line order

    @property
    def swept(self) -> list[str]:
        return [key for key, values in self.grid.items() if len(values) > 1]


@dataclass
class Failure:
    name: str
    overrides: list[str]
    error: str
    base: str = ""  # the grid job it is a part of


@dataclass
class SweepResult:
    sweep_dir: Path
    jobs: int
    done: int
    skipped: int
    failures: list[Failure] = field(default_factory=list)
    tables: Aggregate | None = None
    swept: list[str] = field(default_factory=list)  # keys with more than one value
    extended: int = 0  # jobs run only for the realizations their folders did not hold yet

    @property
    def summary(self) -> pd.DataFrame | None:
        """The results per combination of the swept keys (`aggregate.sweep_summary`); None if nothing finished."""
        return None if self.tables is None else sweep_summary(self.tables.results, self.swept)


def _key(item: str) -> str:
    return item.partition("=")[0]


def parse_request(overrides: list[str]) -> SweepRequest:
    """Split the command line into sweep settings and the job grid; nothing is composed yet."""
    job, launcher_name, launcher_overrides, output_dir = "evaluate", DEFAULT_LAUNCHER, [], None
    grid: dict[str, list[str]] = {}
    for item in overrides:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise RistoolError(f"override {item!r}: expected key=value (for example distance=1:20)")
        if key == "job":
            if value not in JOB_KINDS:
                raise RistoolError(f"job={value}: expected one of {', '.join(JOB_KINDS)}")
            job = value
        elif key == "launcher":
            launcher_name = value
        elif key.startswith("launcher."):
            launcher_overrides.append(f"{key.removeprefix('launcher.')}={value}")
        elif key == "output_dir":
            output_dir = value.strip() or None
        elif key == "resume":
            raise RistoolError("resume: a sweep resumes by itself; run the same command with the same output_dir")
        elif current_name(key) in {current_name(k) for k in grid}:
            # the user's spelling of a renamed key is kept: a sweep folder started with it resumes as it was
            raise RistoolError(f"{key}: given twice; list its values once, e.g. {key}=a,b,c")
        else:
            grid[key] = expand_values(key, value)
    launcher = launchers.load_launcher(launcher_name, launcher_overrides)
    if output_dir is None:
        sweep_dir = Path("results") / "sweep" / dt.datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    else:
        sweep_dir = Path(output_dir)
    return SweepRequest(job=job, launcher=launcher, sweep_dir=sweep_dir, grid=grid)


@dataclass
class GridValues:
    """What the composed probes of a grid say (`check_grid`): each (key, value as given) as the config holds it,
    and the realizations each profile option draws (by its value as given; "" for the default profile)."""

    settings: dict[tuple[str, str], Any]
    realizations: dict[str, int]


@dataclass
class GridJob:
    """One point of the grid: its folder name and identity (from its settings, `sweeps.identity`), its overrides
    as given, the table's columns of its settings and the realizations it asks for (an evaluation's; None for a
    train job or a channel file, which a job holds whole)."""

    name: str
    identity: str
    overrides: list[str]
    params: dict[str, str]
    asked: range | None


def check_grid(request: SweepRequest) -> GridValues:
    """Compose each value of each key once (the other keys at their first value): bad keys and values end here.
    Each composition also says what its values are as the config holds them (`GridValues`)."""
    first = {key: values[0] for key, values in request.grid.items()}
    probes = [first] + [{**first, key: v} for key, values in request.grid.items() for v in values[1:]]
    groups = set(group_options())
    values = GridValues({}, {})
    for probe in probes:
        cfg = load_config([f"{k}={v}" for k, v in probe.items()], job=request.job)
        resolved = yaml.safe_load(to_yaml(cfg))
        for key, raw in probe.items():
            values.settings.setdefault((key, raw), setting_value(resolved, key, raw, groups))
        if not any(setting_key(key) == "profile.realizations" for key in probe):
            profile = next((raw for key, raw in probe.items() if setting_key(key) == "profile"), "")
            values.realizations.setdefault(profile, cfg.profile.realizations)
    return values


def asked_draws(job: str, given: dict[str, str], values: GridValues) -> range | None:
    """The realizations an evaluation at these overrides (`key -> value as given`) asks for: from
    `profile.first_realization` (0), `profile.realizations` or its profile's own count; None for a train job or
    an evaluation of a channel file."""
    typed = {setting_key(key): values.settings[(key, raw)] for key, raw in given.items()}
    if job != "evaluate" or typed.get("channel_file") not in (None, "null"):
        return None
    profile = next((raw for key, raw in given.items() if setting_key(key) == "profile"), "")
    count = typed.get("profile.realizations", values.realizations.get(profile))
    start = int(typed.get("profile.first_realization", 0))
    return range(start, start + int(count)) if count is not None else None


def grid_jobs(request: SweepRequest, values: GridValues) -> list[GridJob]:
    """The grid's product, in command-line order (the last key varies fastest), each point named by its
    settings."""
    keys = list(request.grid)
    jobs = []
    for point in product(*(request.grid[key] for key in keys)):
        given = dict(zip(keys, point, strict=True))
        overrides = [f"{key}={raw}" for key, raw in given.items()]
        settings = job_settings(overrides, lambda key, raw: values.settings[(key, raw)], request.job)
        # the table's columns keep the user's spelling of a renamed key (`channels`), as before identities
        params = {key.lstrip("+~"): as_text(settings[setting_key(key)]) for key in keys if setting_key(key) in settings}
        name, ident = folder_name(request.job, settings), identity(request.job, settings)
        jobs.append(GridJob(name, ident, overrides, params, asked_draws(request.job, given, values)))
    return jobs


def missing_draws(asked: range, held: list[range]) -> list[range]:
    """The runs of consecutive realizations of `asked` that no range of `held` holds."""
    have = set().union(*held) if held else set()
    missing = [r for r in asked if r not in have]
    runs: list[range] = []
    for r in missing:
        if runs and runs[-1].stop == r:
            runs[-1] = range(runs[-1].start, r + 1)
        else:
            runs.append(range(r, r + 1))
    return runs


def held_draws(sweep_dir: Path) -> dict[str, list[range | None]]:
    """Per job identity, the draws its finished folders hold (`records.FinishedJob.draws`; None: all of them)."""
    held: dict[str, list[range | None]] = {}
    for finished in finished_jobs(sweep_dir):
        held.setdefault(finished.identity, []).append(finished.draws)
    return held


def pending_specs(job: str, grid: GridJob, held: list[range | None] | None) -> list[JobSpec]:
    """What is left to run of `grid`: nothing where its folders hold every draw it asks for (a train job, a
    channel file: where any folder holds it); else one job per run of missing realizations, the first part in
    the job's own folder with its overrides as given where it is the whole ask, a later one beside it
    (`NAME_r<first>-<last>`) with its range as `profile.first_realization` and `profile.realizations`."""
    if grid.asked is None or held is None:
        return [] if held else [JobSpec(grid.name, job, grid.overrides, grid.params, grid.identity, grid.name)]
    if any(r is None for r in held):
        return []
    parts = missing_draws(grid.asked, [r for r in held if r is not None])
    specs = []
    for part in parts:
        name = grid.name if part.start == 0 else f"{grid.name}_r{part.start}-{part.stop - 1}"
        overrides = grid.overrides
        if part != grid.asked:
            kept = [item for item in grid.overrides if setting_key(_key(item)) not in REALIZATION_KEYS]
            overrides = [*kept, f"profile.first_realization={part.start}", f"profile.realizations={len(part)}"]
        specs.append(JobSpec(name, job, overrides, grid.params, grid.identity, base=grid.name))
    return specs


def _launch_command(plan: launchers.LaunchPlan, manifest: Path, launch_dir: Path) -> list[str]:
    chunk_ids = ",".join(str(i) for i in range(plan.tasks))
    return [
        sys.executable,
        "-m",
        "ristool.sweeps.app",
        "--multirun",
        f"+manifest={quoted(str(manifest))}",
        f"+chunk={chunk_ids}",
        f"hydra.sweep.dir={quoted(str(launch_dir / 'hydra'))}",
        "hydra.sweep.subdir=${hydra.job.num}",
        "hydra.output_subdir=null",
        "hydra/job_logging=disabled",
        "hydra/hydra_logging=disabled",
        "hydra.job.chdir=false",
        *plan.hydra_overrides,
    ]


def _die_with_parent() -> None:
    """In the launcher child (Linux): receive SIGTERM when the sweep process dies, even by SIGKILL, so that a
    killed sweep leaves no launcher running on."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux: Ctrl-C still stops the child (see launch)
        pass


def _log_tail(path: Path) -> str:
    lines = [line for line in path.read_text(errors="replace").splitlines() if line.strip()] if path.exists() else []
    return lines[-1].strip()[:200] if lines else "no output"


def _tally(sweep_dir: Path, pending: list[JobSpec], launch: str) -> tuple[int, list[Failure]]:
    done, failures = 0, []
    for spec in pending:
        if is_finished(sweep_dir, spec.name):
            done += 1
            continue
        path = failure_file(sweep_dir, spec.name)
        if path.is_file():
            try:
                record = json.loads(path.read_text())
            except ValueError:  # being written
                continue
            if record.get("launch") == launch:
                failures.append(Failure(spec.name, spec.overrides, record.get("error", ""), spec.base))
    return done, failures


def launch(request: SweepRequest, pending: list[JobSpec], progress: tqdm) -> tuple[int, list[Failure]]:
    """Run `pending` through the launcher as a Hydra multirun; returns (jobs done, failures)."""
    sweep_dir = request.sweep_dir.resolve()
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    launch_id = f"{stamp}-{os.getpid()}"
    launch_dir = sweep_dir / f".launch-{launch_id}"
    plan = launchers.plan(request.launcher, len(pending))
    task_jobs = launchers.chunks([spec.name for spec in pending], plan.tasks)
    plan.tasks = len(task_jobs)
    manifest = {
        "sweep_dir": str(sweep_dir),
        "launch": launch_id,
        "threads_per_job": plan.threads_per_job,
        "jobs": [asdict(spec) for spec in pending],
        "chunks": task_jobs,
    }
    manifest_path = atomic_write_text(launch_dir / "manifest.json", json.dumps(manifest, indent=1))
    log_path = launch_dir / "launcher.log"
    env = {**os.environ, CONF_ENV: str(config_dir())}
    with open(log_path, "w") as log:
        child = subprocess.Popen(
            _launch_command(plan, manifest_path, launch_dir),
            stdout=log,
            stderr=subprocess.STDOUT,
            env=env,
            start_new_session=True,
            preexec_fn=_die_with_parent,
        )
        try:
            seen = 0
            while child.poll() is None:
                time.sleep(POLL_S)
                done, failures = _tally(sweep_dir, pending, launch_id)
                progress.update(done + len(failures) - seen)
                seen = done + len(failures)
        except BaseException:
            os.killpg(child.pid, signal.SIGTERM)
            child.wait()
            raise
    done, failures = _tally(sweep_dir, pending, launch_id)
    progress.update(done + len(failures) - seen)
    if child.returncode != 0 and done + len(failures) < len(pending):
        raise LaunchError(
            f"launcher={request.launcher.name} stopped with exit code {child.returncode} after {done} of "
            f"{len(pending)} jobs: {_log_tail(log_path)} (log: {log_path})"
        )
    shutil.rmtree(launch_dir, ignore_errors=True)
    return done, failures


def record_sweep(request: SweepRequest, overrides: list[str], jobs: list[GridJob]) -> None:
    """sweep-<time>.yaml in the sweep folder: the command's overrides, the launcher, the jobs."""
    stamp = dt.datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    document = {
        "ristool_version": __version__,
        "job": request.job,
        "overrides": list(overrides),
        "launcher": asdict(request.launcher),
        "jobs": [job.name for job in jobs],
    }
    atomic_write_text(request.sweep_dir / f"sweep-{stamp}-{os.getpid()}.yaml", yaml.safe_dump(document))


ROUNDS = 2
"""Launches of what is left: a second where another sweep into the same folder finished a job's folder with
fewer realizations than this one asked for, while it ran."""


def sweep(overrides: list[str]) -> SweepResult:
    """Run what the grid asks for and its folder does not hold yet (`pending_specs`), then aggregate."""
    request = parse_request(overrides)
    values = check_grid(request)
    jobs = grid_jobs(request, values)
    request.sweep_dir.mkdir(parents=True, exist_ok=True)
    record_sweep(request, overrides, jobs)
    held = held_draws(request.sweep_dir)
    left = {job.name: pending_specs(request.job, job, held.get(job.identity)) for job in jobs}
    to_run = [job for job in jobs if left[job.name]]
    extended = sum(job.identity in held for job in to_run)
    skipped = len(jobs) - len(to_run)
    failures: list[Failure] = []
    first = sum(len(left[job.name]) for job in to_run)  # the jobs' parts that the first round runs
    progress = tqdm(total=skipped + first, initial=skipped, desc="sweep", unit="job", disable=None if first else True)
    with progress:
        for attempt in range(ROUNDS):
            failed = {failure.base for failure in failures}
            specs = [spec for job in to_run if job.name not in failed for spec in left[job.name]]
            if not specs:
                break
            if attempt:
                progress.total += len(specs)
                progress.refresh()
            failures += launch(request, specs, progress)[1]
            held = held_draws(request.sweep_dir)
            left = {job.name: pending_specs(request.job, job, held.get(job.identity)) for job in to_run}
    done = sum(not left[job.name] for job in to_run)
    tables = aggregate(request.sweep_dir) if done + skipped else None
    return SweepResult(request.sweep_dir, len(jobs), done, skipped, failures, tables, request.swept, extended)
