"""Run folders: `output_dir` or `results/<job>/<timestamp>`, holding `config.yaml` and the job's files.

The folder is assembled under a hidden temporary name beside its final place (`io_atomic`'s `.NAME.XXXX.tmp`)
and renamed only when every file is written, so a failed or killed job leaves no partial run folder. When
`output_dir` names a folder that already exists, its files are replaced one by one, each atomically.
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
from ristool.io_atomic import Write, atomic_write, staging_dir, text_writer


def default_run_dir(job: str, now: dt.datetime | None = None) -> Path:
    stamp = (now or dt.datetime.now()).strftime("%Y-%m-%d_%H-%M-%S")
    base = Path("results") / job / stamp
    candidate, n = base, 1
    while candidate.exists():
        candidate = base.with_name(f"{stamp}_{n}")
        n += 1
    return candidate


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
