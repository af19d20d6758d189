"""Run folders: `output_dir` or `results/<job>/<timestamp>`, holding `config.yaml` and the job's files.

The folder is assembled under a hidden temporary name beside its final place and renamed only when every file
is written, so a failed or killed job leaves no partial run folder. When `output_dir` names a folder that already
exists, its files are replaced one by one, each atomically.
"""

from __future__ import annotations

import datetime as dt
import os
import platform
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from functools import lru_cache
from importlib import metadata
from pathlib import Path

import yaml

from ristool import __version__
from ristool.config.compose import to_yaml
from ristool.config.schema import RootConfig
from ristool.io_atomic import atomic_write_text

Writer = Callable[[Path], object]  # writes one file to the given path (its return value is ignored)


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


def _fsync(path: Path) -> None:
    with open(path, "rb") as f:
        os.fsync(f.fileno())


def _replace_file(writer: Writer, target: Path) -> None:
    """Write `target` through a temporary sibling (same suffix, for writers that add one) and rename it."""
    tmp = target.with_name(f".{target.stem}.partial{target.suffix}")
    try:
        writer(tmp)
        _fsync(tmp)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_run_folder(run_dir: Path, files: dict[str, Writer], config_text: str) -> Path:
    """Write `config.yaml` and `files` (name -> writer) into `run_dir`; all or nothing for a new folder."""
    run_dir = Path(run_dir)
    if run_dir.exists():
        atomic_write_text(run_dir / "config.yaml", config_text)
        for name, writer in files.items():
            _replace_file(writer, run_dir / name)
        return run_dir
    run_dir.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{run_dir.name}.", suffix=".tmp", dir=run_dir.parent))
    try:
        atomic_write_text(staging / "config.yaml", config_text)
        for name, writer in files.items():
            writer(staging / name)
            _fsync(staging / name)
        os.replace(staging, run_dir)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return run_dir
