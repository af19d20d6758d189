"""Faults and bad input: killed and concurrent sweeps, diverging training, corrupted files, fuzzed overrides,
and the same numbers for the same seed from every method."""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from hypothesis import example, given
from hypothesis import strategies as st
from typer.testing import CliRunner

import ristool
from ristool.cli import app, main
from ristool.sweeps.driver import sweep

runner = CliRunner()
TINY = ["antennas=4", "users=2", "elements=8", "hop=1", "profile.realizations=2"]


def _sweep_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "ristool", "sweep", *TINY, *args]


def _finished(out) -> int:
    return len(list(out.glob("jobs/*/result.json")))


def test_a_killed_sweep_keeps_its_finished_jobs_and_redoes_the_rest(tmp_path):
    out = tmp_path / "sweep"
    args = ["method=random", "distance=1:8", "launcher=basic", f"output_dir={out}"]
    proc = subprocess.Popen(_sweep_command(*args), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while _finished(out) < 2 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the sweep ended before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    time.sleep(1.0)  # the launcher child, told by the kernel that its parent died, stops
    before = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("jobs/*/result.json")}
    assert 2 <= len(before) < 8
    again = sweep([*TINY, *args])  # the same command again
    assert again.jobs == 8 and again.skipped >= len(before) and again.done + again.skipped == 8
    assert all((out / "jobs" / n / "result.json").stat().st_mtime_ns == t for n, t in before.items())
    table = pd.read_parquet(out / "results.parquet")
    assert len(table) == 8 * 2 and table.groupby(["job", "realization"]).size().max() == 1
    assert sorted(set(table["distance"])) == list(range(1, 9))
    assert not [p for p in (out / "jobs").iterdir() if p.name.endswith(".tmp")]


def test_two_sweeps_at_once_into_one_folder_lose_and_mix_nothing(tmp_path):
    out = tmp_path / "shared"
    procs = [
        subprocess.Popen(
            _sweep_command("method=zf", f"distance={grid}", "launcher=basic", f"output_dir={out}"),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        for grid in ("1:5", "3:7")
    ]
    for proc in procs:
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err.decode()
    table = pd.read_parquet(out / "results.parquet")
    assert sorted(set(table["distance"])) == list(range(1, 8))
    assert len(table) == 7 * 2 and table.groupby(["job", "realization"]).size().max() == 1
    assert (table["distance"] == table["distance_m"]).all()  # each job's rows are its own
    for folder in (out / "jobs").iterdir():
        if folder.is_dir():
            record = json.loads((folder / "result.json").read_text())
            assert f"output_dir='{folder}'" in (folder / "config.yaml").read_text()
            assert record["name"] == folder.name


def test_a_diverging_training_stops_naming_the_step_and_keeps_its_checkpoint(tmp_path):
    out = tmp_path / "nan"
    args = ["train", *TINY[:3], "hop=2", "profile.episodes=2", "profile.steps_per_episode=40"]
    args += ["profile.checkpoint_every=10", "method.buffer_size=1000", "method.actor_lr=1e30", "method.critic_lr=1e30"]
    result = runner.invoke(app, [*args, f"output_dir={out}"])
    assert result.exit_code == 2
    assert "diverged at episode 0, step" in result.output and "Traceback" not in result.output
    state = torch.load(out / "checkpoint.pt", weights_only=True)
    rows = pd.read_csv(out / "rewards.csv")
    assert state["training"]["rows"] == len(rows) >= 10 and np.isfinite(rows["reward"]).all()


def test_a_corrupted_job_record_or_table_is_named(tmp_path):
    out = tmp_path / "sweep"
    assert sweep([*TINY, "method=zf", "distance=1,2", "launcher=basic", f"output_dir={out}"]).done == 2
    record = next(out.glob("jobs/*/result.json"))
    record.write_text("{half a record")
    result = runner.invoke(app, ["sweep", *TINY, "method=zf", "distance=1,2", "launcher=basic", f"output_dir={out}"])
    assert result.exit_code == 2 and str(record) in result.output and "Traceback" not in result.output
    record.unlink()  # as the message says: the job reruns
    metrics = next(p for p in out.glob("jobs/*/metrics.csv") if p.parent != record.parent)  # a finished job
    metrics.write_bytes(b"\x00\xff garbage")
    again = runner.invoke(app, ["sweep", *TINY, "method=zf", "distance=1,2", "launcher=basic", f"output_dir={out}"])
    assert again.exit_code == 2 and "Traceback" not in again.output
    assert str(metrics) in " ".join(again.output.split()) and "corrupted" in again.output


@pytest.mark.parametrize("method", ["unfolded", "ddpg"])
def test_a_file_that_is_not_a_checkpoint_is_named_in_ristools_words(tmp_path, method):
    archive = tmp_path / "SOMEFILE.npz"
    np.savez(archive, W=np.ones((2, 2)))  # a zip, but not torch's: torch's own words were about its records
    text = tmp_path / "passwd"
    text.write_text("root:x:0:0:root:/root:/bin/bash\n")  # torch's words were an unpickler's IndexError
    for path in (archive, text):
        args = ["evaluate", *TINY, f"method={method}", f"method.checkpoint={path}", f"output_dir={tmp_path / 'x'}"]
        result = runner.invoke(app, args)
        assert result.exit_code == 2
        assert result.output.strip() == (  # one line, naming the file and what was expected
            f"error: checkpoint {path}: not a ristool checkpoint (expected the checkpoint.pt a `ristool train` run "
            "writes); torch could not read it"
        )
        assert not (tmp_path / "x").exists()


def test_hydra_instantiation_targets_are_refused(tmp_path):
    for override in ("+method._target_=os.system", "method._target_=builtins.eval", "+_target_=os.system"):
        result = runner.invoke(app, ["evaluate", *TINY, override, f"output_dir={tmp_path / 'x'}"])
        assert result.exit_code == 2 and "_target_" in result.output, override
        assert not (tmp_path / "x").exists()


KEYS = ["pt", "distance", "seed", "hop", "users", "antennas", "elements", "precision", "device", "csi_error"]
KEYS += ["method", "channel", "system", "method.power_allocation", "ris.phase_bits", "profile.realizations"]
KEYS += ["scenario.user_half_width_m", "system.noise_figure_db", "nosuch", "system.nosuch", "channel.rays"]
ODD = ["", "-1", "0", "1e400", "nan", "inf", "-inf", "[1,2]", "{a: 1}", "${oc.env:HOME}", "'", '"x', "a b", "null"]
ODD += ["true", "zf", "2.5", "1:3", "é", "../..", "%s", "\\", "0x10", "1_000", "${nosuch}", "hop=1"]


@pytest.mark.fuzz
@given(
    st.lists(
        st.tuples(
            st.one_of(st.sampled_from(KEYS), st.text(min_size=1, max_size=8)),
            st.one_of(st.sampled_from(ODD), st.integers(-5, 40).map(str), st.floats(allow_nan=True).map(str)),
        ),
        min_size=1,
        max_size=3,
    )
)
@example([("method", "[1,2]")])
@example([("system.noise_figure_db", "3083")])
@example([("distance", "388")])
@example([("seed", "-1")])
@example([("seed", "9223372036854775808"), ("pt", "nan")])
@example([("csi_error", "inf"), ("channel.rays", "-1")])
def test_fuzzed_overrides_end_in_a_run_or_one_line(tmp_path, pairs):
    """Through the real entry point (`ristool.cli.main`), as a shell would call it."""
    out = tmp_path / f"run{abs(hash(str(pairs)))}"
    overrides = [f"{key}={value}" for key, value in pairs]
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr), pytest.raises(SystemExit) as stop:
        main(["evaluate", *TINY, "method=zf", *overrides, f"output_dir={out}"])
    code, errors = stop.value.code, stderr.getvalue()
    assert "Traceback" not in errors + stdout.getvalue()
    if code == 0:
        assert (out / "config.yaml").is_file() and (out / "metrics.csv").is_file()
    else:
        assert code == 2, errors
        assert len(errors.strip().splitlines()) == 1 and errors.startswith("error: "), errors
        assert not out.exists()


@pytest.mark.parametrize("method", ["zf", "random", "ao", "manifold", "ddpg"])
def test_the_same_seed_gives_the_same_numbers_for_every_method(tmp_path, method):
    extra = ["method.steps_per_episode=12", "method.warmup=4", "method.batch_size=4"] if method == "ddpg" else []
    tables = []
    for name in ("a", "b"):
        out = tmp_path / name
        result = runner.invoke(app, ["evaluate", *TINY, f"method={method}", "seed=5", *extra, f"output_dir={out}"])
        assert result.exit_code == 0, result.output
        tables.append(pd.read_csv(out / "metrics.csv"))
    pd.testing.assert_frame_equal(tables[0], tables[1])


def test_every_run_folder_records_commit_versions_and_device(tmp_path):
    out = tmp_path / "run"
    assert runner.invoke(app, ["evaluate", *TINY, f"output_dir={out}"]).exit_code == 0
    import yaml

    provenance = yaml.safe_load((out / "config.yaml").read_text())["provenance"]
    assert provenance["device"] == "cpu" and provenance["packages"]["torch"] == torch.__version__
    assert {"numpy", "cvxpy", "hydra-core"} <= set(provenance["packages"])
    assert "absent" not in {provenance["packages"][p] for p in ("numpy", "cvxpy", "hydra-core")}
    source = Path(ristool.__file__).resolve().parents[1]
    if not (source / ".git").exists():
        pytest.skip("ristool does not run from a git checkout here: no commit to record")
    git = ["git", "-C", str(source)]
    head = subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    changed = subprocess.run([*git, "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True)
    assert re.fullmatch(r"[0-9a-f]{40}", head)
    assert provenance["git_commit"] == (f"{head}-dirty" if changed.stdout.strip() else head)


@pytest.mark.parametrize("group", ["method", "channel", "system", "profile", "scenario"])
@pytest.mark.parametrize("value", ["[1,2]", "{a: 1}", "", "x y", "${nosuch}"])
def test_a_group_given_an_odd_value_is_one_line(tmp_path, group, value):
    result = runner.invoke(app, ["evaluate", *TINY, f"{group}={value}", f"output_dir={tmp_path / 'x'}"])
    assert result.exit_code == 2 and group in result.output and "Traceback" not in result.output
    assert len(result.output.strip().splitlines()) == 1 and not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    ("override", "fragment"),
    [
        ("system.noise_figure_db=3083", "system.noise_figure_db"),
        ("distance=388", "zero forcing"),
        ("scenario.user_clutter_db_per_m=3 distance=160", "zero forcing"),  # solved into NaN, not an error
    ],
)
def test_overflow_and_underflow_found_by_the_fuzz_test_are_one_line(tmp_path, override, fragment):
    result = runner.invoke(app, ["evaluate", *TINY, "method=zf", *override.split(), f"output_dir={tmp_path / 'x'}"])
    assert result.exit_code == 2 and fragment in result.output and "Traceback" not in result.output
    assert len(result.output.strip().splitlines()) == 1 and not (tmp_path / "x").exists()


def _hanging_in_checkpoints(tmp_path) -> dict[str, str]:
    """The environment of a process (and of its children) whose torch.save writes a few bytes and then hangs: a
    kill is certain to land inside the first checkpoint's write, whatever the machine's speed."""
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(
        "import time, torch\n"
        "def hang(obj, f, *args, **kwargs):\n"
        "    f.write(b'partial checkpoint')\n"
        "    f.flush()\n"
        "    time.sleep(600)\n"
        "torch.save = hang\n"
    )
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(hook), os.environ.get("PYTHONPATH", "")])}


def _kill_once_writing(command: list[str], env: dict[str, str], folder: Path) -> None:
    proc = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not list(folder.glob("**/.checkpoint.pt.*.tmp")) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before its first checkpoint"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    time.sleep(1.0)  # a sweep's launcher child, told by the kernel that its parent died, stops


def test_a_run_killed_in_its_first_checkpoint_resumes_afresh(tmp_path):
    out = tmp_path / "run"
    train = ["train", *TINY, "profile.episodes=2", "profile.steps_per_episode=10", "profile.checkpoint_every=10"]
    train += ["method.batch_size=4", "method.warmup=4", f"output_dir={out}"]
    _kill_once_writing([sys.executable, "-m", "ristool", *train], _hanging_in_checkpoints(tmp_path), out)
    assert len(pd.read_csv(out / "rewards.csv")) == 10  # the first checkpoint's rows reach the disk before it
    assert list(out.glob(".checkpoint.pt.*.tmp")) and not (out / "checkpoint.pt").exists()

    result = runner.invoke(app, [*train, "resume=true"])
    assert result.exit_code == 0, result.output
    assert "nothing to resume; starting afresh" in result.output and str(out) in " ".join(result.output.split())
    fresh = runner.invoke(app, [*train[:-1], f"output_dir={tmp_path / 'fresh'}"])
    assert fresh.exit_code == 0, fresh.output
    resumed, uninterrupted = pd.read_csv(out / "rewards.csv"), pd.read_csv(tmp_path / "fresh" / "rewards.csv")
    assert list(resumed["step"]) == list(range(20))  # the uncovered rows were dropped, not doubled
    pd.testing.assert_frame_equal(resumed, uninterrupted)
    assert (out / "checkpoint.pt").is_file() and not list(out.glob(".*.tmp"))


def test_a_sweeps_train_job_killed_in_its_first_checkpoint_is_redone(tmp_path):
    out = tmp_path / "sweep"
    budget = ["profile.episodes=1", "profile.steps_per_episode=10", "profile.checkpoint_every=10"]
    args = ["job=train", *TINY, *budget, "method.batch_size=4", "method.warmup=4", "pt=5"]
    args += ["launcher=basic", f"output_dir={out}"]
    _kill_once_writing([sys.executable, "-m", "ristool", "sweep", *args], _hanging_in_checkpoints(tmp_path), out)
    (job,) = out.glob("jobs/*/")
    assert not (job / "checkpoint.pt").exists() and not (job / "result.json").exists()
    again = sweep(args)
    assert (again.done, again.failures) == (1, [])
    assert list(pd.read_csv(job / "rewards.csv")["step"]) == list(range(10))
    assert not list(job.glob(".*.tmp"))


def _refused(result, *named: str) -> str:
    """The one line `error: ...` of a refused run (exit code 2, no traceback), naming each of `named`."""
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1, result.output
    line = result.output.strip()
    assert line.startswith("error: ") and all(name in line for name in named), line
    return line


@pytest.mark.parametrize(
    ("overrides", "named"),
    [
        # an overflow in link_budget: K needs channel.k_factor_db's range
        (
            ["method.train_channels=[los]", "method.train_k_factors_db=[1e9]"],
            ["method.train_k_factors_db", "[-100, 100]"],
        ),
        # K factors a pool without a los model would leave unused
        (["method.train_k_factors_db=[3]"], ["method.train_k_factors_db", "method.train_channels", "channel=rayleigh"]),
        (["method.train_channels=[rayleigh,multiray]", "method.train_k_factors_db=[3,7]"], ["method.train_channels"]),
    ],
)
def test_unusable_training_k_factors_are_refused_naming_the_keys(tmp_path, overrides, named):
    out = tmp_path / "x"
    result = runner.invoke(app, ["train", *TINY, "method=unfolded", *overrides, f"output_dir={out}"])
    _refused(result, *named)
    assert not out.exists()


def test_training_k_factors_with_a_los_model_in_the_pool_are_taken():
    from ristool.config.compose import load_config

    cfg = load_config(
        ["method=unfolded", "method.train_channels=[rayleigh,los]", "method.train_k_factors_db=[-100,100]"]
    )
    assert cfg.method.train_k_factors_db == [-100.0, 100.0]


def test_a_speed_beyond_a_few_hundred_m_s_is_refused_and_the_top_of_the_range_runs(tmp_path):
    line = _refused(
        runner.invoke(app, ["evaluate", *TINY, "speed_m_s=1e9", f"output_dir={tmp_path / 'x'}"]), "speed_m_s"
    )
    assert "[0, 300]" in line and "zero forcing" not in line and not (tmp_path / "x").exists()
    _refused(runner.invoke(app, ["evaluate", *TINY, "speed_m_s=300.5"]), "speed_m_s")
    for extra in ([], ["motion.hold_gain=false"]):  # the users' gains held, and following them 1.5 m
        out = tmp_path / f"top{len(extra)}"
        result = runner.invoke(app, ["evaluate", *TINY, "method=zf", "speed_m_s=300", *extra, f"output_dir={out}"])
        assert result.exit_code == 0, result.output
        assert np.isfinite(pd.read_csv(out / "metrics.csv")["sum_rate_bps_hz"]).all()


def test_a_warm_start_without_a_speed_is_refused_as_a_latency_is(tmp_path):
    result = runner.invoke(app, ["evaluate", *TINY, "method=manifold", "motion.warm_start=true"])
    line = _refused(result, "motion.warm_start", "speed_m_s")
    assert line == "error: motion.warm_start: expected false unless speed_m_s is set (a moving evaluation), got True"


def test_a_ddpg_given_an_unfolded_checkpoint_names_the_method_that_made_it(tmp_path):
    run = tmp_path / "policy"
    budget = ["profile.episodes=1", "profile.steps_per_episode=2", "method.draws_per_episode=4"]
    budget += ["method.validation_draws=2", "method.batch_size=2", "method.reference=null"]
    trained = runner.invoke(app, ["train", *TINY, "method=unfolded", *budget, f"output_dir={run}"])
    assert trained.exit_code == 0, trained.output
    checkpoint = run / "checkpoint.pt"
    for method in ("ddpg", "ddpg_hybrid"):
        args = [
            "evaluate",
            *TINY,
            f"method={method}",
            f"method.checkpoint={checkpoint}",
            f"output_dir={tmp_path / 'x'}",
        ]
        line = _refused(runner.invoke(app, args), str(checkpoint))
        assert line == (
            f"error: checkpoint {checkpoint}: made by unfolded, not by the DDPG agent (ddpg or ddpg_hybrid); give it "
            "to method=unfolded"
        )
        assert not (tmp_path / "x").exists()


def test_a_text_file_named_npz_is_not_an_npz_archive(tmp_path):
    for name, content in (("text.npz", b"W = [1, 2]\n"), ("empty.npz", b""), ("array.npz", None)):
        path = tmp_path / name
        if content is None:
            with path.open("wb") as f:
                np.save(f, np.ones((2, 2, 2), dtype=np.complex64))  # one .npy array, not an archive of them
        else:
            path.write_bytes(content)
        result = runner.invoke(app, ["evaluate", f"channel_file={path}", f"output_dir={tmp_path / 'x'}"])
        assert _refused(result, str(path)) == (
            f"error: channel file {path}: not an npz archive (a zip of .npy arrays, as numpy.savez writes it)"
        )


def test_a_bare_ristool_prints_the_help_with_typers_exit_code():
    """`ristool` alone: the help, on several lines, as typer's no_args_is_help prints it (stderr, exit code 2),
    not flattened into one `error:` line."""
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr), pytest.raises(SystemExit) as stop:
        main([])
    assert stop.value.code == 2 == runner.invoke(app, []).exit_code
    text = stdout.getvalue() + stderr.getvalue()
    assert text.startswith("Usage: ristool") and "error:" not in text and "Traceback" not in text
    assert len(text.splitlines()) > 5 and "evaluate" in text and "--help" in text
