"""Methods from other packages (entry points of `ristool.methods`): the example plugin installed into a separate
folder runs in a sweep beside manifold and appears in Fig. 2's legend and the help, its options checked like
ristool's own; a broken plugin is named in one line while the built-in methods keep working; and a method that
is not a valid one is refused with its reason."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import pytest

from ristool.config.keys import COUNT, Method, key
from ristool.config.plugins import check_method

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "ristool-coordinate"
SMALL = ["users=2", "antennas=4", "elements=8", "profile.realizations=2", "device=cpu"]


def ristool(*args: str, site: Path, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(site)}
    return subprocess.run([sys.executable, "-m", "ristool", *args], cwd=cwd, env=env, capture_output=True, text=True)


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """The example plugin installed (no dependencies, no network) into a folder of its own."""
    site = tmp_path_factory.mktemp("site")
    pip = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation"]
    subprocess.run([*pip, "--target", str(site), str(EXAMPLE)], check=True, capture_output=True)
    return site


def test_an_installed_plugin_runs_in_a_sweep_and_appears_in_fig2(installed, tmp_path):
    sweep = ["sweep", "method=coordinate,manifold", "hop=1", "distance=4,12", *SMALL, "launcher=basic"]
    ran = ristool(*sweep, f"output_dir={tmp_path / 'sweep'}", site=installed, cwd=tmp_path)
    assert ran.returncode == 0, ran.stderr
    table = pd.read_csv(tmp_path / "sweep" / "results.csv")
    assert set(table["method"]) == {"coordinate", "manifold"} and len(table) == 8
    assert (table["power_w"] <= table["pt_w"] * (1 + 1e-4)).all()
    mine = table[table.method == "coordinate"].sum_rate_bps_hz.mean()
    assert 0.5 < mine / table[table.method == "manifold"].sum_rate_bps_hz.mean() < 1.1  # a real optimiser
    drawn = ristool("plot", "fig2", "--results", str(tmp_path / "sweep"), "--out", "fig", site=installed, cwd=tmp_path)
    assert drawn.returncode == 0, drawn.stderr
    assert "coordinate ascent, 1-hop" in set(pd.read_csv(tmp_path / "fig" / "fig2_reach.csv")["scheme"])
    helped = ristool("evaluate", "--help", site=installed, cwd=tmp_path)
    assert "coordinate   element-wise phase search" in helped.stdout
    # its options are checked like ristool's own
    bad = ristool("evaluate", "method=coordinate", "method.grid=1", *SMALL, site=installed, cwd=tmp_path)
    assert bad.returncode == 2
    assert bad.stderr.strip() == "error: method.grid: expected an integer in [2, 4096] (levels), got 1"


def fake_distribution(site: Path, name: str, entry: str) -> None:
    """An installed distribution's metadata that declares one `ristool.methods` entry point."""
    info = site / f"{name.replace('-', '_')}-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[ristool.methods]\n{entry}\n")


def test_a_broken_plugin_is_named_in_one_line_and_the_builtin_methods_keep_working(tmp_path):
    fake_distribution(tmp_path / "site", "broken-pkg", "broken = no_such_module:METHOD")
    ran = ristool(
        "evaluate", "method=zf", *SMALL, f"output_dir={tmp_path / 'zf'}", site=tmp_path / "site", cwd=tmp_path
    )
    assert ran.returncode == 0, ran.stderr
    warnings = [line for line in ran.stderr.splitlines() if line.startswith("warning:")]
    assert warnings == [
        "warning: plugin 'broken' of broken-pkg (ristool.methods: no_such_module:METHOD): failed to import "
        "(ModuleNotFoundError: No module named 'no_such_module')"
    ]
    assert (tmp_path / "zf" / "metrics.csv").is_file()


@dataclass
class Good:
    name: str = key("mine", "the option's name")
    steps: int = key(3, "steps", COUNT)


@dataclass
class NoRange:
    name: str = key("mine", "the option's name")
    steps: int = key(3, "steps")


@dataclass
class NoName:
    steps: int = key(3, "steps", COUNT)


@pytest.mark.parametrize(
    ("name", "method", "reason"),
    [
        ("mine", Method(Good, "pkg.mod.solve", "help", "label"), None),
        ("mine", "not a method", "expected a ristool.config.keys.Method, got str"),
        ("zf", Method(Good, "pkg.mod.solve", "help", "label"), "method=zf exists already"),
        ("my-method", Method(Good, "pkg.mod.solve", "help", "label"), "a method name is a letter"),
        ("mine", Method(dict, "pkg.mod.solve", "help", "label"), "is not a dataclass"),
        (
            "other",
            Method(Good, "pkg.mod.solve", "help", "label"),
            "must start with a field `name` whose default is 'other'",
        ),
        ("mine", Method(NoName, "pkg.mod.solve", "help", "label"), "must start with a field `name`"),
        (
            "mine",
            Method(NoRange, "pkg.mod.solve", "help", "label"),
            "NoRange.steps: an int or float key without a range",
        ),
        ("mine", Method(Good, "solve", "help", "label"), "its solver must be an import path"),
    ],
)
def test_a_method_that_is_not_a_valid_one_is_refused_with_its_reason(name, method, reason):
    found = check_method(name, method, {"zf", "manifold"})
    assert found is None if reason is None else (found is not None and reason in found)
