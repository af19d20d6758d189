"""Run folders: `output_dir` or `results/<job>/<timestamp>`, holding `config.yaml` and the job's files.

The folder is assembled under a hidden temporary name beside its final place (`io_atomic`'s `.NAME.XXXX.tmp`)
and renamed only when every file is written, so a failed or killed job leaves no partial run folder. An
`output_dir` that already holds a run (any of `RUN_FILES`) is refused before any work (`run_dir_of`), unless
`overwrite=true` asks for its files to be replaced, one by one, each atomically; a folder without a run's files
(made by hand, holding a user's own files) is written into.
"""

from __future__ import annotations

import datetime as dt
import os
import platform
import shutil
import subprocess
from functools import lru_cache
from importlib import metadata
from pathlib import Path

import yaml

from ristool import __version__
from ristool.config.compose import to_yaml
from ristool.config.schema import RootConfig
from ristool.errors import RistoolError
from ristool.io_atomic import Write, atomic_write, check_writable_dir, staging_dir, text_writer


def default_run_dir(job: str, now: dt.datetime | None = None) -> Path:
    stamp = (now or dt.datetime.now()).strftime("%Y-%m-%d_%H-%M-%S")
    base = Path("results") / job / stamp
    candidate, n = base, 1
    while candidate.exists():
        candidate = base.with_name(f"{stamp}_{n}")
        n += 1
    return candidate


RUN_FILES = {  # the files of a run folder, each with the run it says the folder holds (config.yaml: any run's)
    "checkpoint.pt": "a training run",
    "rewards.csv": "a training run",
    "metrics.csv": "an evaluation",
    "solution.npz": "an evaluation",
    "channels.npz": "generated channels",
    "config.yaml": "a run",
}


def run_files(run_dir: Path) -> list[str]:
    """The files of `RUN_FILES` that `run_dir` holds (none: no folder, or one without a run's files)."""
    return [name for name in RUN_FILES if (Path(run_dir) / name).exists()]


def run_dir_of(cfg: RootConfig, job: str) -> Path:
    """The run folder a new `job` run writes: `output_dir`, checked before any work (a folder ristool can write
    into, and one that holds no run unless `overwrite=true`), or a new `results/<job>/<timestamp>`."""
    if not cfg.output_dir:
        return default_run_dir(job)
    run_dir = Path(cfg.output_dir)
    check_writable_dir(run_dir, "output_dir")
    held = run_files(run_dir)
    if held and not cfg.overwrite:
        hint = "use resume=true, " if job == "train" and "checkpoint.pt" in held else ""
        raise RistoolError(
            f"output_dir {run_dir} already holds {RUN_FILES[held[0]]} ({', '.join(held)}); {hint}use another "
            "output_dir, or overwrite=true to replace its files"
        )
    return run_dir


PACKAGES = ("numpy", "scipy", "torch", "pandas", "hydra-core", "omegaconf", "cvxpy", "scs", "itur")


@lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The commit of the checkout ristool runs from (with "-dirty" if it has uncommitted changes), else None."""
    source = Path(__file__).resolve().parents[2]
    if not (source / ".git").exists():
        return None
    try:
        head = subprocess.run(
            ["git", "-C", str(source), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(source), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{head}-dirty" if dirty else head


def provenance(device: str) -> dict[str, object]:
    """What a run ran with: ristool's version and commit, Python, the key packages' versions, the device."""
    versions = {}
    for package in PACKAGES:
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = "absent"
    return {
        "ristool_version": __version__,
        "git_commit": git_commit(),
        "python": platform.python_version(),
        "packages": versions,
        "device": device,
        "host": platform.node(),
    }


def config_document(cfg: RootConfig, overrides: list[str], device: str) -> str:
    """config.yaml: the resolved config, then the overrides and the versions it ran with."""
    extra = {"overrides": list(overrides), "provenance": provenance(device)}
    return to_yaml(cfg) + yaml.safe_dump(extra, sort_keys=False)


def write_run_folder(run_dir: Path, files: dict[str, Write], config_text: str) -> Path:
    """Write `config.yaml` and `files` (name -> `Write`) into `run_dir`; all or nothing for a new folder."""
    run_dir = Path(run_dir)
    files = {"config.yaml": text_writer(config_text), **files}
    if run_dir.exists():
        for name, write in files.items():
            atomic_write(run_dir / name, write)
        return run_dir
    staging = staging_dir(run_dir)
    try:
        for name, write in files.items():
            atomic_write(staging / name, write)
        os.replace(staging, run_dir)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return run_dir
