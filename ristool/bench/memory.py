"""`python -m ristool.bench memory` (`make memory`): the peak resident memory of ristool's commands, each run in a
process of its own at a small but representative budget, at both paper settings: results/bench/memory.csv.

README.md promises that every process stays under 2 GB; this is the measurement behind that sentence. Per
setting (Fig. 2: `hop=2 pt=10`, the defaults; Fig. 3: `system=fig3 pt=20`) the commands of `COMMANDS` run one
after another, as a user types them (`python -m ristool ...`, the machine's thread count): `ristool train` of the
DDPG agent (one episode of 50 steps: the networks, their optimisers, a replay buffer of 100,000 transitions and
the checkpoint written at its end) and of the unfolded policy, then `ristool evaluate` of the agent from that
checkpoint, of manifold and of the trained policy, on the quick profile's 32 realizations. Each row is a command's
peak resident set size (MB = 10^6 bytes: the operating system's `ru_maxrss` of that one process, read by a small
interpreter that started it, `SHIM`), its wall time (s) and, for a training run, its checkpoint's size (MB).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ristool.bench.timing import PLAIN
from ristool.errors import RistoolError
from ristool.tables import Rows, write_table

FAMILY = "memory"
LIMIT_MB = 2000.0  # README.md: every process stays under 2 GB
SETTINGS = {"fig2": ("hop=2", "pt=10"), "fig3": ("system=fig3", "pt=20")}
DDPG_CHECKPOINT, POLICY_CHECKPOINT = "{ddpg}", "{policy}"  # the checkpoints the two training runs wrote


@dataclass(frozen=True)
class Command:
    """One command of a setting: `ristool JOB` with its overrides (the setting's go after them), and the run
    folder it writes (`name`, under the work folder), whose checkpoint a later command may read (`{ddpg}`,
    `{policy}` in an override)."""

    name: str
    job: str
    overrides: tuple[str, ...]


COMMANDS = (
    Command("ddpg", "train", ("method=ddpg", "profile.episodes=1", "profile.steps_per_episode=50")),
    Command("policy", "train", ("method=unfolded", "profile.episodes=1", "profile.steps_per_episode=20")),
    Command(
        "evaluate_ddpg",
        "evaluate",
        ("method=ddpg", f"method.checkpoint={DDPG_CHECKPOINT}", "method.steps_per_episode=50"),
    ),
    Command("evaluate_manifold", "evaluate", ("method=manifold",)),
    Command("evaluate_unfolded", "evaluate", ("method=unfolded", f"method.checkpoint={POLICY_CHECKPOINT}", PLAIN)),
)


@dataclass(frozen=True)
class Measured:
    """A finished process: its peak resident set size (MB) and wall time (s)."""

    peak_rss_mb: float
    wall_s: float


# Runs the command given after the path of a file, then writes its peak resident set size (ru_maxrss) there. A
# child's ru_maxrss counts the memory of the process it was started from (the kernel carries the high-water mark
# of the address space it replaces at exec), so the command is started from this small interpreter, not from the
# caller, whose own memory would otherwise be the floor of every figure.
SHIM = (
    "import resource, subprocess, sys; code = subprocess.call(sys.argv[2:]); "
    "open(sys.argv[1], 'w').write(str(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)); sys.exit(code)"
)


def peak_rss(argv: list[str], log: Path) -> Measured:
    """Run `argv` in a process of its own (stdout and stderr into `log`, its peak beside it in `log`.maxrss) and
    wait for it: its peak resident set size and wall time. A failed command is a `RistoolError` with its last
    line of output."""
    peak = log.with_name(log.name + ".maxrss")
    start = time.perf_counter()
    with open(log, "wb") as output:
        code = subprocess.call([sys.executable, "-c", SHIM, str(peak), *argv], stdout=output, stderr=subprocess.STDOUT)
    wall_s = time.perf_counter() - start
    if code != 0:
        lines = log.read_text(errors="replace").strip().splitlines() or ["no output"]
        raise RistoolError(f"{' '.join(argv)} exited with {code}: {lines[-1]}")
    scale = 1 if sys.platform == "darwin" else 1024  # ru_maxrss: bytes on macOS, KiB on Linux
    return Measured(int(peak.read_text()) * scale / 1e6, wall_s)


def command_line(command: Command, setting: tuple[str, ...], work: Path) -> list[str]:
    """`ristool JOB` (without the `ristool`) as argv: the command's overrides with the checkpoints' places filled
    in, the setting's, and its run folder under `work`."""
    places = {DDPG_CHECKPOINT: work / "ddpg" / "checkpoint.pt", POLICY_CHECKPOINT: work / "policy" / "checkpoint.pt"}
    overrides = []
    for override in command.overrides:
        for place, path in places.items():
            override = override.replace(place, str(path))
        overrides.append(override)
    return [command.job, *overrides, *setting, f"output_dir={work / command.name}"]


def shown(argv: list[str], work: Path) -> str:
    """The command as a row shows it: `ristool` and its arguments without its run folder, the paths of the
    others' relative to the work folder."""
    kept = (a.replace(f"{work}{os.sep}", "") for a in argv if not a.startswith("output_dir="))
    return " ".join(["ristool", *kept])


def measure_setting(name: str, setting: tuple[str, ...], work: Path, rows: Rows) -> None:
    """Every command of `COMMANDS` on `setting`, in order, one row each into `rows`."""
    for command in COMMANDS:
        argv = command_line(command, setting, work)
        measured = peak_rss([sys.executable, "-m", "ristool", *argv], work / f"{command.name}.log")
        checkpoint = work / command.name / "checkpoint.pt"
        rows.append(
            {
                "setting": name,
                "command": shown(argv, work),
                "peak_rss_mb": round(measured.peak_rss_mb, 1),
                "under_2_gb": measured.peak_rss_mb < LIMIT_MB,
                "checkpoint_mb": round(checkpoint.stat().st_size / 1e6, 3) if checkpoint.is_file() else float("nan"),
                "wall_s": round(measured.wall_s, 1),
            }
        )


def run(out: Path, settings: list[str] | None = None) -> pd.DataFrame:
    """The commands at each of `settings` (names of `SETTINGS`; all by default), their run folders in a temporary
    folder removed afterwards; writes `<out>/memory.csv` and `.md` after every row."""
    chosen = settings or list(SETTINGS)
    unknown = [s for s in chosen if s not in SETTINGS]
    if unknown:
        raise RistoolError(f"unknown setting {unknown[0]}; expected one of {', '.join(SETTINGS)}")
    rows = Rows(out, FAMILY, show=True)
    for name in chosen:
        with tempfile.TemporaryDirectory(prefix=f"ristool-memory-{name}-") as work:
            measure_setting(name, SETTINGS[name], Path(work), rows)
    table = pd.DataFrame(list(rows))
    write_table(table, out, FAMILY)
    return table
