"""A sweep job's identity, and what makes two rows one draw.

A job is its settings, not the way its overrides are written: each override's key by its current name (no `+`,
`~`, or former name), with the value as the resolved config holds it (`distance=2` and `distance=2.0` are both
2.0; a group is its option's name), sorted by key. The job's folder name and its hash come from those settings
alone, so `hop=1 distance=2` and `distance=2.0 hop=1` are one job in one folder. An evaluation's realizations are
not part of it: the realizations it holds are a range (`profile.first_realization`, `profile.realizations`), and a
sweep asking for more adds only the new ones (`sweeps.driver`).

Two rows are one draw (`draw_key`) when their runs' resolved configs (config.yaml) agree on everything that can
change a draw's result, whatever overrides produced them: every key but `NOT_A_SETTING` (and, for an evaluation,
the profile's budgets). That is what the aggregate keeps once.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from ristool.config.compose import current_name

REALIZATION_KEYS = ("profile.realizations", "profile.first_realization")
"""The keys of an evaluation's range of draws: not part of the job's identity."""

NOT_A_SETTING = ("output_dir", "resume", "overwrite", "device", "logger", "ci", "overrides", "provenance")
"""What config.yaml holds that changes no draw's result: where the run was written and how, the device
(`auto` and `cpu` are one run on a CPU), the logger, the summary's intervals, and the overrides and versions
recorded beside the config."""

_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")


def setting_key(key: str) -> str:
    """An override's key as the config names it: without Hydra's `+` / `~` and by its current name."""
    return current_name(key.strip().lstrip("+~"))


def setting_value(resolved: dict[str, Any], key: str, raw: str, groups: set[str]) -> Any:
    """The value of override `key=raw` as the resolved config (`yaml.safe_load` of config.yaml) holds it: a
    group's option by its name, any other key its typed value (a float as a float, a list as a list); the text
    itself where the config has no such key, or where it interpolates others (`${system.name}`: its value is
    theirs, which the job's other settings say)."""
    name = setting_key(key)
    if name in groups:
        return raw.strip().strip("'\"")
    if "${" in raw:
        return raw.strip()
    node: Any = resolved
    for part in name.split("."):
        if not isinstance(node, dict) or part not in node:
            return raw.strip()
        node = node[part]
    return node


def job_settings(overrides: list[str], value_of: Callable[[str, str], Any], job: str) -> dict[str, Any]:
    """A job's settings: each of its overrides' keys (`setting_key`) with its value as the config holds it,
    `value_of(key, raw)` (`setting_value` on a resolved config), sorted; an evaluation's `REALIZATION_KEYS` left
    out."""
    settings = {}
    for item in overrides:
        key, _, raw = item.partition("=")
        name = setting_key(key)
        if job == "evaluate" and name in REALIZATION_KEYS:
            continue
        settings[name] = value_of(key, raw)
    return dict(sorted(settings.items()))


def identity(job: str, settings: dict[str, Any]) -> str:
    """The job's hash (10 hex digits): of its kind and its settings, in a canonical JSON."""
    text = json.dumps({"job": job, "settings": settings}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:10]


def as_text(value: Any, short: bool = False) -> str:
    """A setting's value as text: exact (a float by its repr), or `short` as a folder name shows it (2.0 as 2,
    0.30000000000000004 as 0.3); true, null, [64,64]."""
    if isinstance(value, bool) or value is None:
        return json.dumps(value)
    if isinstance(value, float):
        return f"{value:g}" if short else repr(value)
    if isinstance(value, list):
        return "[" + ",".join(as_text(v, short) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ",".join(f"{k}:{as_text(v, short)}" for k, v in sorted(value.items())) + "}"
    return str(value)


def folder_name(job: str, settings: dict[str, Any]) -> str:
    """The job's folder name: its settings, readable and cut to 100 characters, then its `identity`, e.g.
    `distance-3_hop-1_method-ao_1f1cf7983f`. Only [A-Za-z0-9.+_-]: nothing can leave the sweep folder."""
    readable = "_".join(
        _UNSAFE.sub("-", f"{key}={as_text(value, short=True)}").strip("-.") for key, value in settings.items()
    )
    readable = readable.lstrip("+~-.")[:100].rstrip("-._")
    digest = identity(job, settings)
    return f"{readable}_{digest}" if readable else f"{job}_{digest}"


def draw_key(resolved: dict[str, Any], job: str) -> str | None:
    """What makes two runs' rows the same draws: the hash of the resolved config without `NOT_A_SETTING` (and,
    for an evaluation, without `profile`: its realizations are the rows' own numbers, its chunk size changes no
    draw); None for an empty config (a folder whose config.yaml is lost is one of a kind)."""
    if not resolved:
        return None
    kept = {key: value for key, value in resolved.items() if key not in NOT_A_SETTING}
    if job == "evaluate":
        kept.pop("profile", None)
    text = json.dumps({"job": job, "config": kept}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def resolved_config(folder: Path) -> dict[str, Any]:
    """A run folder's config.yaml as a dict (empty where it is missing or unreadable)."""
    try:
        loaded = yaml.safe_load((Path(folder) / "config.yaml").read_text())
    except (OSError, yaml.YAMLError):
        return {}
    return loaded if isinstance(loaded, dict) else {}
