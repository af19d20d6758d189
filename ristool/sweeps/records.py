"""The finished jobs of a sweep folder, each read once: its record (`jobs/<name>/result.json`), its identity, the
draws it holds and what makes its rows the same draws as another job's.

A record written before jobs had identities (an earlier version's sweep) is read through its folder's
config.yaml: its identity from its overrides' values there, its draws from its summary, so that a sweep run again
into an older folder finds what that folder already holds.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

from ristool.config.compose import group_options
from ristool.errors import RistoolError
from ristool.sweeps.identity import draw_key, identity, job_settings, resolved_config, setting_value
from ristool.sweeps.runner import RESULT


def read_record(path: Path) -> dict[str, Any]:
    """A job's result.json; a corrupted one is a `RistoolError` that names it and how to go on."""
    try:
        result = json.loads(Path(path).read_text())
        assert isinstance(result, dict) and {"name", "job", "params"} <= result.keys()
        return result
    except (OSError, ValueError, AssertionError):
        raise RistoolError(f"{path}: corrupted job record (delete it to rerun the job)") from None


@dataclass
class FinishedJob:
    """A finished job's folder and record, with what is derived from them."""

    folder: Path
    record: dict[str, Any]
    groups: set[str] = field(default_factory=set)  # the config groups (a group's setting is its option's name)

    @property
    def job(self) -> str:
        return str(self.record["job"])

    @property
    def name(self) -> str:
        """The job's name in the tables: its first part's folder name (a part adding realizations shares it)."""
        return str(self.record.get("base", self.record["name"]))

    @cached_property
    def resolved(self) -> dict[str, Any]:
        """Its config.yaml, read where needed (`sweeps.identity.resolved_config`)."""
        return resolved_config(self.folder)

    @property
    def identity(self) -> str:
        """`sweeps.identity.identity` of its settings: as recorded, or (an earlier version's record) from its
        overrides' values in its config.yaml."""
        if "identity" in self.record:
            return str(self.record["identity"])
        overrides = self.record.get("overrides", [])
        settings = job_settings(
            overrides, lambda key, raw: setting_value(self.resolved, key, raw, self.groups), self.job
        )
        return identity(self.job, settings)

    @property
    def draws(self) -> range | None:
        """The realizations an evaluation holds (numbers first .. first + R - 1); None for a train job or an
        evaluation of a channel file (whole, whatever its size)."""
        if self.job != "evaluate":
            return None
        if "realizations" in self.record:
            count, first = self.record["realizations"], self.record["first_realization"]
            return None if count is None else range(first, first + count)
        if self.resolved.get("channel_file"):
            return None
        summary = self.record.get("summary", {})
        return range(0, int(summary.get("realizations", self.resolved.get("profile", {}).get("realizations", 0))))

    @property
    def draw_key(self) -> str:
        """`sweeps.identity.draw_key`: as recorded or from its config.yaml; its folder's name where that is lost."""
        if "draw_key" in self.record:
            return str(self.record["draw_key"])
        return draw_key(self.resolved, self.job) or f"folder:{self.folder.name}"


def finished_jobs(sweep_dir: Path) -> list[FinishedJob]:
    """Every finished job under `sweep_dir/jobs`, in folder-name order."""
    jobs = Path(sweep_dir) / "jobs"
    if not jobs.is_dir():
        return []
    groups = set(group_options())
    folders = sorted(p for p in jobs.iterdir() if p.is_dir() and (p / RESULT).is_file())
    return [FinishedJob(folder, read_record(folder / RESULT), groups) for folder in folders]
