"""`ristool sweep`: a grid of jobs over any keys, run through a Hydra launcher, aggregated into one table.

    ristool sweep method=zf,ao,ddpg hop=1,2 distance=1:20 seed=0:4 output_dir=results/mysweep
    ristool sweep job=train pt=5,20,30 seed=0:2 system=fig3 launcher=slurm launcher.partition=gpu device=cuda

Keys of the sweep itself: `job` (evaluate | train), `launcher` (basic | joblib | submitit_local | slurm) with its
settings `launcher.KEY=VALUE`, and `output_dir` (the sweep folder, default results/sweep/<timestamp>). Every
other override is a job override; `a:b`, `a:b:step` and `x,y,z` values make the grid (their product).

Before anything is written, each value of each swept key is composed once and checked, so an unknown key or a
bad value is a one-line error. Jobs already finished in the folder are skipped; interrupted ones are redone
(a train job resumes from its checkpoint). The launch runs as a Hydra multirun in a child process while this
process draws a progress bar from the jobs' result files.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import os
import re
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
from ristool.config.compose import CONF_ENV, config_dir, current_name, load_config
from ristool.config.schema import DEFAULT_LAUNCHER
from ristool.errors import RistoolError
from ristool.io_atomic import atomic_write_text
from ristool.sweeps import launchers
from ristool.sweeps.aggregate import Aggregate, aggregate, sweep_summary
from ristool.sweeps.ranges import expand_values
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


@dataclass
class SweepResult:
    sweep_dir: Path
    jobs: int
    done: int
    skipped: int
    failures: list[Failure] = field(default_factory=list)
    tables: Aggregate | None = None
    swept: list[str] = field(default_factory=list)  # keys with more than one value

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


_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")


def job_name(overrides: list[str], swept: list[str], job: str) -> str:
    """A folder name: the overrides, swept ones first, readable and cut to 100 characters, then a hash of all of
    them (so that a job with other fixed overrides gets another folder), e.g.
    `distance-3_method-ao_hop-1_1f1cf7983f`. Only [A-Za-z0-9.+_-]: nothing can leave the sweep folder."""
    digest = hashlib.sha256("\n".join([job, *overrides]).encode()).hexdigest()[:10]
    ordered = [o for o in overrides if _key(o) in swept] + [o for o in overrides if _key(o) not in swept]
    readable = "_".join(_UNSAFE.sub("-", item).strip("-.") for item in ordered)
    readable = readable.lstrip("+~-.")[:100].rstrip("-._")
    return f"{readable}_{digest}" if readable else f"{job}_{digest}"


def job_specs(request: SweepRequest) -> list[JobSpec]:
    """The grid's product, in command-line order (the last key varies fastest)."""
    keys = list(request.grid)
    specs = []
    for values in product(*(request.grid[key] for key in keys)):
        overrides = [f"{key}={value}" for key, value in zip(keys, values, strict=True)]
        params = {key.lstrip("+~"): value for key, value in zip(keys, values, strict=True)}
        specs.append(JobSpec(job_name(overrides, request.swept, request.job), request.job, overrides, params))
    return specs


def check_grid(request: SweepRequest) -> None:
    """Compose each value of each key once (the other keys at their first value): bad keys and values end here."""
    first = {key: values[0] for key, values in request.grid.items()}
    probes = [first] + [{**first, key: v} for key, values in request.grid.items() for v in values[1:]]
    for probe in probes:
        load_config([f"{k}={v}" for k, v in probe.items()], job=request.job)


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
                failures.append(Failure(spec.name, spec.overrides, record.get("error", "")))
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


def record_sweep(request: SweepRequest, overrides: list[str], specs: list[JobSpec]) -> None:
    """sweep-<time>.yaml in the sweep folder: the command's overrides, the launcher, the jobs."""
    stamp = dt.datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    document = {
        "ristool_version": __version__,
        "job": request.job,
        "overrides": list(overrides),
        "launcher": asdict(request.launcher),
        "jobs": [spec.name for spec in specs],
    }
    atomic_write_text(request.sweep_dir / f"sweep-{stamp}-{os.getpid()}.yaml", yaml.safe_dump(document))


def sweep(overrides: list[str]) -> SweepResult:
    request = parse_request(overrides)
    specs = job_specs(request)
    check_grid(request)
    request.sweep_dir.mkdir(parents=True, exist_ok=True)
    record_sweep(request, overrides, specs)
    pending = [spec for spec in specs if not is_finished(request.sweep_dir, spec.name)]
    skipped = len(specs) - len(pending)
    failures: list[Failure] = []
    done = 0
    if pending:
        with tqdm(total=len(specs), initial=skipped, desc="sweep", unit="job", disable=None) as progress:
            done, failures = launch(request, pending, progress)
    tables = aggregate(request.sweep_dir) if done + skipped else None
    return SweepResult(request.sweep_dir, len(specs), done, skipped, failures, tables, request.swept)
