"""The launchers a sweep runs through: `conf/launcher/<name>.yaml` checked against its schema, and the Hydra
overrides that select and configure the matching Hydra launcher plugin.

| launcher         | Hydra launcher              | a task runs                              |
| ---------------- | --------------------------- | ---------------------------------------- |
| `basic`          | `basic` (serial)            | one job                                  |
| `joblib`         | `joblib` (local processes)  | one job                                  |
| `submitit_local` | `submitit_local`            | its share of the jobs (n_jobs tasks)     |
| `slurm`          | `submitit_slurm`            | `jobs_per_task` jobs, one after another  |
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import yaml
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ristool.config.compose import config_dir
from ristool.config.ranges import check_ranges
from ristool.config.schema import LAUNCHER_SCHEMAS
from ristool.errors import RistoolError


def machine_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


@dataclass
class LaunchPlan:
    """How a sweep's pending jobs are handed to Hydra."""

    config: Any  # one of LAUNCHER_SCHEMAS
    hydra_overrides: list[str]
    tasks: int  # Hydra jobs (array tasks) for `jobs` pending sweep jobs
    threads_per_job: int | None  # torch threads in each job; None: torch's default


def load_launcher(name: str, overrides: list[str]) -> Any:
    """The launcher `name` with `launcher.KEY=VALUE` overrides (given without the `launcher.` prefix)."""
    if name not in LAUNCHER_SCHEMAS:
        raise RistoolError(f"launcher={name}: unknown launcher; expected one of: {', '.join(LAUNCHER_SCHEMAS)}")
    path = config_dir() / "launcher" / f"{name}.yaml"
    try:
        node = OmegaConf.merge(OmegaConf.structured(LAUNCHER_SCHEMAS[name]), OmegaConf.load(path))
        for item in overrides:
            key, _, value = item.partition("=")
            if key == "name" or key not in node:
                fields = ", ".join(f"launcher.{k!s}" for k in node if k != "name") or "none"
                raise RistoolError(f"launcher.{key}: not a setting of launcher={name}; its settings: {fields}")
            node = OmegaConf.merge(node, {key: yaml.safe_load(value) if value.strip() else None})
        config: Any = OmegaConf.to_object(node)
    except OmegaConfBaseException as error:
        where = str(getattr(error, "full_key", "") or "")
        message = " ".join(str(error).split("\n")[0].split())
        raise RistoolError(f"launcher.{where}: {message}") from None
    except yaml.YAMLError as error:
        raise RistoolError(f"launcher override: not a YAML value ({' '.join(str(error).split())[:80]})") from None
    check_ranges(config, "launcher.")
    return config


def plan(config: Any, jobs: int) -> LaunchPlan:
    """The Hydra overrides and task count that run `jobs` pending jobs through `config`'s launcher."""
    cores = machine_cores()
    if config.name == "basic":
        return LaunchPlan(config, ["hydra/launcher=basic"], jobs, None)
    if config.name == "joblib":
        n = min(config.n_jobs or cores, max(jobs, 1))
        overrides = ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={n}"]
        return LaunchPlan(config, overrides, jobs, max(1, cores // n))
    if config.name == "submitit_local":
        n = min(config.n_jobs or cores, max(jobs, 1))
        overrides = ["hydra/launcher=submitit_local", f"hydra.launcher.timeout_min={config.timeout_min}"]
        return LaunchPlan(config, overrides, n, max(1, cores // n))
    tasks = -(-jobs // config.jobs_per_task)
    overrides = [
        "hydra/launcher=submitit_slurm",
        f"hydra.launcher.timeout_min={config.timeout_min}",
        f"hydra.launcher.gpus_per_node={config.gpus_per_node}",
        f"hydra.launcher.cpus_per_task={config.cpus_per_task}",
        f"hydra.launcher.mem_gb={config.mem_gb}",
        f"hydra.launcher.array_parallelism={config.array_parallelism}",
    ]
    for key in ("partition", "account", "qos"):
        if getattr(config, key):
            overrides.append(f"hydra.launcher.{key}={getattr(config, key)}")
    if config.setup:
        overrides.append("hydra.launcher.setup=[" + ",".join(repr(line) for line in config.setup) + "]")
    return LaunchPlan(config, overrides, tasks, config.cpus_per_task)


def chunks(names: list[str], tasks: int) -> list[list[str]]:
    """`names` dealt round robin into `tasks` lists (a task runs its list one after another)."""
    tasks = max(1, min(tasks, len(names)))
    return [names[i::tasks] for i in range(tasks)]
