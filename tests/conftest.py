"""Shared fixtures: configs composed through the real conf/, small systems, and channel tensors.

Hypothesis runs under one of two profiles. `ci` (the default) derives every example from the test itself
(derandomize) and reads no example database, so the suite's verdict is the same on every run and every clone.
`fuzz` (`make fuzz`, HYPOTHESIS_PROFILE=fuzz) draws fresh random examples, many more of them, for a developer
to run at will; a failure it finds becomes an explicit @example of its test.

RISTOOL_TEST_THREADS=N runs torch on N threads in the test process and in every process it starts (through
OMP_NUM_THREADS, which torch reads when it starts), so that a developer can check that no verdict depends on the
thread count (the order in which BLAS sums); unset, torch keeps its default. Under pytest-xdist (`make test` runs
two workers) each worker runs torch on one thread unless RISTOOL_TEST_THREADS says otherwise.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from hypothesis import HealthCheck, settings

from ristool.channels.channel_set import Channels
from ristool.config.compose import load_config

settings.register_profile(
    "ci",
    derandomize=True,
    database=None,
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
settings.register_profile(
    "fuzz",
    derandomize=False,
    database=None,
    max_examples=int(os.environ.get("FUZZ_EXAMPLES", "1000")),
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

THREADS = os.environ.get("RISTOOL_TEST_THREADS") or ("1" if os.environ.get("PYTEST_XDIST_WORKER") else None)
if THREADS is not None:
    os.environ["OMP_NUM_THREADS"] = THREADS
    torch.set_num_threads(int(THREADS))


@pytest.fixture
def small_overrides() -> list[str]:
    """A small two-hop system that keeps tests fast."""
    return ["antennas=4", "users=3", "elements=16", "hop=2", "profile.realizations=8"]


@pytest.fixture
def small_cfg(small_overrides):
    return load_config(small_overrides)


def cn(rng: np.random.Generator, *shape: int) -> np.ndarray:
    return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) / np.sqrt(2)


def random_channels(
    rng: np.random.Generator, R: int, K: int, M: int, elements: list[int], g_present: list[bool] | None = None
) -> Channels:
    """Unit-variance CN channels in complex128 (for identities that need double precision)."""
    H, G = [], []
    previous = M
    g_present = g_present or [True] * len(elements)
    for n, present in zip(elements, g_present, strict=True):
        H.append(torch.as_tensor(cn(rng, R, n, previous)))
        G.append(torch.as_tensor(cn(rng, R, K, n)) if present else None)
        previous = n
    return Channels(torch.as_tensor(cn(rng, R, K, M)), H, G, pt_w=1.0, noise_w=1e-2, bandwidth_hz=1e9)


def train_killed_and_resumed(args: list[str], out: Path, kill_at_rows: tuple[int, ...]) -> pd.DataFrame:
    """`ristool train ARGS output_dir=OUT` killed with SIGKILL soon after each count of kill_at_rows rows of
    rewards.csv is on disk, and resumed each time (resume=true once a checkpoint is there); the last resume runs
    in this process, to the end: only the runs to kill need processes of their own. Every run must have been
    killed before it finished. Returns the rewards.csv the runs leave."""
    from typer.testing import CliRunner

    from ristool.cli import app

    command = [sys.executable, "-m", "ristool", "train", *args, f"output_dir={out}"]
    kills = 0
    for target_rows in kill_at_rows:
        resume = ["resume=true"] if (out / "checkpoint.pt").exists() else []
        proc = subprocess.Popen([*command, *resume], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 120
        while proc.poll() is None and time.monotonic() < deadline:
            rewards = out / "rewards.csv"
            if rewards.exists() and len(rewards.read_text().splitlines()) - 1 >= target_rows:
                break
            time.sleep(0.01)
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            kills += 1
        proc.wait()
    final = CliRunner().invoke(app, ["train", *args, f"output_dir={out}", "resume=true"])
    assert final.exit_code == 0, final.output
    assert kills == len(kill_at_rows)
    return pd.read_csv(out / "rewards.csv")


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist's loadgroup (`make test`), the tests that share a module-scoped fixture of their module
    (a trained run, a solved AO) run in one worker, so that it is made once; the other tests go to whichever
    worker is free."""
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        module = getattr(item, "module", None)
        if info is None or module is None:
            continue
        for name in info.names_closure:
            definition = info.name2fixturedefs.get(name, (None,))[-1]
            if (
                definition is not None
                and definition.scope != "function"
                and definition.func.__module__ == module.__name__
            ):
                item.add_marker(pytest.mark.xdist_group(module.__name__))
                break
