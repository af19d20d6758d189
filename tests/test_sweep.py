"""`ristool sweep`: range expansion, the launchers, skipping finished jobs, failures, aggregation."""

from __future__ import annotations

import json
import shutil
from decimal import Decimal

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from ristool.cli import app
from ristool.config.compose import load_config
from ristool.errors import RistoolError
from ristool.jobs.evaluate import evaluate
from ristool.sweeps.aggregate import aggregate
from ristool.sweeps.driver import check_grid, grid_jobs, missing_draws, parse_request, sweep
from ristool.sweeps.launchers import chunks
from ristool.sweeps.ranges import expand_range, expand_values, split_items

runner = CliRunner()
TINY = ["antennas=4", "users=2", "elements=8", "hop=1", "profile.realizations=3"]


@pytest.mark.fuzz
@given(st.integers(-50, 50), st.integers(0, 60), st.integers(1, 7))
def test_integer_ranges_are_inclusive_with_the_given_step(start, length, step):
    stop = start + length
    values = [int(v) for v in expand_range("seed", f"{start}:{stop}:{step}")]
    assert values == list(range(start, stop + 1, step))
    if step == 1:
        assert [int(v) for v in expand_range("seed", f"{start}:{stop}")] == values


@pytest.mark.fuzz
@given(st.decimals("-10", "10", places=2), st.decimals("0", "5", places=2), st.decimals("0.05", "2", places=2))
def test_decimal_ranges_land_on_exact_values(start, length, step):
    values = expand_range("distance", f"{start}:{start + length}:{step}")
    assert Decimal(values[0]) == start
    assert all(Decimal(b) - Decimal(a) == step for a, b in zip(values, values[1:], strict=False))
    assert Decimal(values[-1]) <= start + length < Decimal(values[-1]) + step
    assert all(len(v) < 12 for v in values)  # 0.3, never 0.30000000000000004


def test_lists_mix_ranges_keep_order_and_drop_repeats():
    assert expand_values("seed", "3,0:2,1") == ["3", "0", "1", "2"]
    assert expand_values("method", "zf,ao,ddpg") == ["zf", "ao", "ddpg"]
    assert expand_values("method.hidden", "[64,64],[128,128]") == ["[64,64]", "[128,128]"]
    assert split_items("a,'b,c',d") == ["a", "'b,c'", "d"]
    assert expand_values("channels", "C:/a.npz,b.npz") == ["C:/a.npz", "b.npz"]  # paths are not ranges


@pytest.mark.parametrize(
    ("text", "fragment"),
    [("5:1", "empty range"), ("1:", "malformed"), ("a:b", "malformed"), ("1:2:3:4", "malformed"), ("1:5:0", "step")],
)
def test_bad_ranges_are_refused_with_the_key(text, fragment):
    with pytest.raises(RistoolError, match=f"distance={text}.*{fragment}"):
        expand_values("distance", text)


def _grid(overrides):
    request = parse_request(overrides)
    return request, grid_jobs(request, check_grid(request))


def test_the_grid_is_the_product_in_command_line_order():
    request, jobs = _grid(["method=zf,random", "distance=1:3", "pt=10", "output_dir=/tmp/x"])
    assert [j.overrides[:2] for j in jobs][:4] == [
        ["method=zf", "distance=1"],
        ["method=zf", "distance=2"],
        ["method=zf", "distance=3"],
        ["method=random", "distance=1"],
    ]
    assert len({j.name for j in jobs}) == 6
    assert all("/" not in j.name and ".." not in j.name for j in jobs)
    assert request.swept == ["method", "distance"]
    # a fixed override changes every job's identity (another folder), the readable part stays
    _, other = _grid(["method=zf,random", "distance=1:3", "pt=20"])
    assert not {j.name for j in jobs} & {j.name for j in other}


def test_a_job_is_its_settings_however_its_overrides_are_written():
    _, jobs = _grid(["distance=2,4", "method=zf", "hop=1", "profile.realizations=2"])
    names = [j.name for j in jobs]
    for spelling in (
        ["method=zf", "hop=1", "distance=2,4", "profile.realizations=2"],  # reordered
        ["distance=2.0,4.0", "method=zf", "hop=1", "profile.realizations=2"],  # 2 = 2.0
        ["hop=1", "distance=2,4", "profile.realizations=4", "method=zf"],  # another count of draws: one job
    ):
        _, again = _grid(spelling)
        assert sorted(j.name for j in again) == sorted(names), spelling
    assert names[0].startswith("distance-2_hop-1_method-zf_")
    assert [j.asked for j in jobs] == [range(0, 2)] * 2
    # the settings are typed as the config holds them, whatever the text
    _, listed = _grid(["method=ddpg", "method.hidden=[64,64]", "hop=1"])
    _, spaced = _grid(["method=ddpg", "method.hidden=[64, 64]", "hop=1"])
    assert listed[0].name == spaced[0].name and listed[0].params["method.hidden"] == "[64,64]"
    _, other = _grid(["distance=2,4", "method=zf", "hop=2", "profile.realizations=2"])
    assert not set(names) & {j.name for j in other}


def test_the_missing_draws_are_the_runs_a_job_does_not_hold():
    assert missing_draws(range(0, 8), [range(0, 2), range(4, 6)]) == [range(2, 4), range(6, 8)]
    assert missing_draws(range(0, 4), [range(0, 6)]) == []
    assert missing_draws(range(2, 5), []) == [range(2, 5)]


def test_tasks_share_the_jobs_round_robin():
    assert chunks(list("abcde"), 2) == [["a", "c", "e"], ["b", "d"]]
    assert chunks(list("ab"), 5) == [["a"], ["b"]]


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["nosuchkey=1:3"], "nosuchkey"),
        (["distance=5:1"], "empty range"),
        (["distance=1:x"], "malformed range"),
        (["launcher=pbs"], "launcher=pbs: unknown launcher"),
        (["launcher=joblib", "launcher.partition=gpu"], "launcher.partition"),
        (["job=fit"], "job=fit"),
        (["distance=-1,2"], "distance"),
        (["resume=true"], "resume"),
    ],
)
def test_bad_sweeps_end_in_one_line_and_write_nothing(tmp_path, args, fragment):
    out = tmp_path / "sweep"
    result = runner.invoke(app, ["sweep", *TINY, *args, f"output_dir={out}"])
    assert result.exit_code == 2
    assert fragment in result.output
    assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1
    assert not out.exists()


def _table(out):
    return pd.read_parquet(out / "results.parquet")


def test_a_tiny_sweep_gives_the_same_numbers_through_every_launcher(tmp_path):
    tables = {}
    for launcher in ("basic", "joblib", "submitit_local"):
        out = tmp_path / launcher
        result = sweep([*TINY, "method=zf,random", "distance=2,4", f"launcher={launcher}", f"output_dir={out}"])
        assert (result.jobs, result.done, result.skipped, result.failures) == (4, 4, 0, [])
        table = _table(out)
        assert len(table) == 4 * 3
        assert table.groupby(["job", "realization"]).size().max() == 1  # every row once
        assert {"method", "hop", "distance", "distance_m", "pt_w", "seed", "sum_rate_bps_hz"} <= set(table.columns)
        assert set(table["distance"]) == {2, 4} and (table["distance"] == table["distance_m"]).all()
        csv = pd.read_csv(out / "results.csv")
        assert len(csv) == len(table)
        tables[launcher] = table.sort_values(["job", "realization"]).reset_index(drop=True)
    for launcher in ("joblib", "submitit_local"):
        np.testing.assert_array_equal(tables[launcher]["sum_rate_bps_hz"], tables["basic"]["sum_rate_bps_hz"])


def test_a_rerun_runs_only_the_missing_jobs(tmp_path):
    out = tmp_path / "sweep"
    common = [*TINY, "method=zf", f"output_dir={out}", "launcher=basic"]
    first = sweep([*common, "distance=1:2"])
    assert first.done == 2
    stamps = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("jobs/*/result.json")}
    # one job "interrupted": its record gone (its folder half there); the grid also grows by one distance
    interrupted = sorted(stamps)[0]
    (out / "jobs" / interrupted / "result.json").unlink()
    second = sweep([*common, "distance=1:3"])
    assert (second.jobs, second.done, second.skipped) == (3, 2, 1)
    kept = [name for name in stamps if name != interrupted]
    assert all((out / "jobs" / n / "result.json").stat().st_mtime_ns == stamps[n] for n in kept)
    table = _table(out)
    assert len(table) == 3 * 3 and sorted(set(table["distance"])) == [1, 2, 3]
    third = sweep([*common, "distance=1:3"])
    assert (third.done, third.skipped) == (0, 3)


def test_every_draw_is_in_the_table_exactly_once_however_the_sweep_is_written(tmp_path):
    """The same grid written three ways into one folder runs once; asked for more realizations, it runs only the
    new ones, and the table holds each (distance, realization) once, equal to one sweep of them all."""
    out = tmp_path / "sweep"
    fixed = ["antennas=4", "users=2", "elements=8", "launcher=basic", f"output_dir={out}"]
    first = sweep(["distance=2,4", "method=zf", "hop=1", "profile.realizations=2", *fixed])
    assert (first.done, first.skipped) == (2, 0)
    for spelling in (["method=zf", "hop=1", "distance=2,4"], ["distance=2.0,4.0", "method=zf", "hop=1"]):
        again = sweep([*spelling, "profile.realizations=2", *fixed])
        assert (again.jobs, again.done, again.skipped) == (2, 0, 2), spelling
    assert len(_table(out)) == 4
    grown = sweep(["distance=2,4", "method=zf", "hop=1", "profile.realizations=4", *fixed])
    assert (grown.done, grown.skipped, grown.extended) == (2, 0, 2)
    added = [json.loads(p.read_text()) for p in out.glob("jobs/*_r2-3/result.json")]
    assert sorted(r["first_realization"] for r in added) == [2, 2] and {r["realizations"] for r in added} == {2}
    table = _table(out).sort_values(["distance", "realization"]).reset_index(drop=True)
    assert table.groupby(["distance", "realization"]).size().max() == 1 and len(table) == 8
    assert set(table["job"]) == {p.parent.name for p in out.glob("jobs/*/result.json") if "_r" not in p.parent.name}
    whole = tmp_path / "whole"
    sweep(["distance=2,4", "method=zf", "hop=1", "profile.realizations=4", *fixed[:-1], f"output_dir={whole}"])
    alone = _table(whole).sort_values(["distance", "realization"]).reset_index(drop=True)
    np.testing.assert_array_equal(table["sum_rate_bps_hz"], alone["sum_rate_bps_hz"])
    assert list(grown.summary["rows"]) == [4, 4]
    fewer = sweep(["distance=2,4", "method=zf", "hop=1", "profile.realizations=3", *fixed])
    assert (fewer.done, fewer.skipped) == (0, 2) and len(_table(out)) == 8


def test_two_folders_of_one_draw_are_one_row_and_disagreeing_ones_are_named(tmp_path):
    out = tmp_path / "sweep"
    sweep([*TINY, "method=zf", "distance=2", "launcher=basic", f"output_dir={out}"])
    (folder,) = [p.parent for p in out.glob("jobs/*/result.json")]
    # the same job as an earlier version wrote it: another folder name, a record without identity
    legacy = out / "jobs" / "distance-2_method-zf_0123456789"
    shutil.copytree(folder, legacy)
    record = json.loads((legacy / "result.json").read_text())
    for key in ("identity", "base", "draw_key", "first_realization", "realizations"):
        record.pop(key)
    (legacy / "result.json").write_text(json.dumps(record))
    assert len(aggregate(out).results) == 3
    shutil.rmtree(folder)  # the older folder alone: a rerun finds that it holds the job
    rerun = sweep([*TINY, "method=zf", "distance=2", "launcher=basic", f"output_dir={out}"])
    assert (rerun.done, rerun.skipped) == (0, 1)
    shutil.copytree(legacy, folder)
    metrics = pd.read_csv(legacy / "metrics.csv")
    metrics.loc[1, "sum_rate_bps_hz"] *= 1.01
    metrics.to_csv(legacy / "metrics.csv", index=False)
    with pytest.raises(RistoolError, match=f"{legacy.name}.*{folder.name}|{folder.name}.*{legacy.name}"):
        aggregate(out)


def test_a_failing_job_is_reported_and_the_others_finish(tmp_path):
    out = tmp_path / "sweep"
    good = tmp_path / "good.npz"
    assert runner.invoke(app, ["generate", *TINY, f"output_dir={tmp_path / 'gen'}"]).exit_code == 0
    (tmp_path / "gen" / "channels.npz").rename(good)
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a channel file")
    result = runner.invoke(app, ["sweep", "method=zf", f"channels={good},{bad}", f"output_dir={out}", "launcher=basic"])
    assert result.exit_code == 1
    assert "1 failed" in result.output and "bad.npz" in result.output
    table = _table(out)
    assert len(table) == 3 and set(table["channels"]) == {str(good)}
    record = json.loads(next((out / "failures").glob("*.json")).read_text())
    assert record["overrides"] == ["method=zf", f"channels={bad}"]


def test_a_train_sweep_aggregates_every_step_with_the_reference(tmp_path):
    out = tmp_path / "fig3"
    budget = ["profile.episodes=1", "profile.steps_per_episode=12", "profile.checkpoint_every=6", "method.warmup=4"]
    result = sweep(["job=train", *TINY, *budget, "method.batch_size=4", "pt=5,20", f"output_dir={out}"])
    assert (result.done, result.failures) == (2, [])
    rewards = pd.read_csv(out / "rewards.csv")
    assert len(rewards) == 2 * 12
    assert rewards.groupby(["pt", "step"]).size().max() == 1
    assert {"pt_w", "seed", "step", "reward", "average_reward", "reference_bps_hz"} <= set(rewards.columns)
    assert np.isfinite(rewards["reference_bps_hz"]).all()
    # manifold, with its restarts, beats the untrained agent's first steps on the same channel
    assert (rewards["reference_bps_hz"] > rewards["reward"]).mean() > 0.5
    summary = pd.read_csv(out / "results.csv")
    assert len(summary) == 2 and set(summary["pt"]) == {5, 20}


@pytest.mark.parametrize("profile", ["quick", "paper"])
def test_the_reproduction_configs_compose_to_the_values_they_name(profile):
    """Each override of `make reproduce`'s stages reaches the key it names, under both profiles."""
    realizations = {"quick": 32, "paper": 500}[profile]

    def values(cfg):
        method = cfg.method
        return {
            "system": cfg.system.name,
            "method": method.name,
            "hop": cfg.system.hop,
            "distance_m": cfg.scenario.distance_m,
            "pt_w": cfg.system.pt_w,
            "seed": cfg.seed,
            "realizations": cfg.profile.realizations,
            "iterations": getattr(method, "max_iterations", None),
            "steps": getattr(method, "steps_per_episode", None),
        }

    base = {"system": "fig2", "hop": 2, "distance_m": 10.0, "pt_w": 10.0, "seed": 0, "realizations": realizations}
    for overrides, expected in (
        (["method=zf", "distance=20"], {"method": "zf", "distance_m": 20.0}),
        (["method=manifold", "hop=1"], {"method": "manifold", "hop": 1, "iterations": 200}),
        (
            ["method=ao", "hop=1", "distance=4", "profile.realizations=8"],
            {"method": "ao", "hop": 1, "distance_m": 4.0, "realizations": 8, "iterations": 1000},
        ),
        (
            ["method=ddpg_hybrid", "hop=1", "distance=2", "profile.realizations=4", "method.steps_per_episode=100"],
            {"method": "ddpg_hybrid", "hop": 1, "distance_m": 2.0, "realizations": 4, "steps": 100},
        ),
        (
            ["method=ddpg_hybrid", "system=fig3", "pt=5", "profile.episodes=1", "profile.steps_per_episode=1000"],
            {"method": "ddpg_hybrid", "system": "fig3", "pt_w": 5.0, "steps": 1000},
        ),
        (
            ["method=ddpg", "hop=2", "profile.realizations=4", "method.steps_per_episode=100"],
            {"method": "ddpg", "realizations": 4, "steps": 100},
        ),
        (
            ["method=ddpg", "system=fig3", "pt=30", "seed=2"],
            {
                "method": "ddpg",
                "system": "fig3",
                "pt_w": 30.0,
                "seed": 2,
                "steps": {"quick": 500, "paper": 20000}[profile],
            },
        ),
    ):
        cfg = load_config([f"profile={profile}", *overrides])
        assert cfg.profile.name == profile
        want = {"iterations": None, "steps": None, **base, **expected}
        assert values(cfg) == want, overrides
    distances = "method.train_distances_m=[2,4,6,8,10,12,14,16,18,20]"
    policy = load_config([f"profile={profile}", "method=unfolded", "hop=2", "method.layers=8", distances], job="train")
    assert (policy.method.name, policy.system.hop, policy.method.layers) == ("unfolded", 2, 8)
    assert policy.method.train_distances_m == [2.0 * d for d in range(1, 11)]
    swept = load_config(["method=unfolded", "method.checkpoint=results/models/unfolded_hop2/checkpoint.pt"])
    assert swept.method.checkpoint == "results/models/unfolded_hop2/checkpoint.pt"


def test_a_train_sweep_takes_either_agent_and_refuses_a_classical_method(tmp_path):
    budget = ["profile.episodes=1", "profile.steps_per_episode=8", "profile.checkpoint_every=8", "method.warmup=4"]
    args = ["job=train", *TINY, *budget, "method.batch_size=4", "method.reference=null", "launcher=basic"]
    result = sweep([*args, "method=ddpg,ddpg_hybrid", f"output_dir={tmp_path / 'both'}"])
    assert (result.done, result.failures) == (2, [])
    rewards = pd.read_csv(tmp_path / "both" / "rewards.csv")
    assert sorted(set(rewards["method"])) == ["ddpg", "ddpg_hybrid"] and len(rewards) == 2 * 8
    with pytest.raises(
        RistoolError,
        match="method=zf: train trains a learner; expected method=ddpg or method=ddpg_hybrid or method=es or method=unfolded",
    ):
        sweep(["job=train", *TINY, "method=zf", "launcher=basic", f"output_dir={tmp_path / 'zf'}"])
    assert not (tmp_path / "zf").exists()


def test_sweeps_take_the_population_learner_and_their_rows_count_its_evaluations(tmp_path):
    budget = ["profile.episodes=1", "profile.steps_per_episode=5", "profile.checkpoint_every=5"]
    budget += ["method.reference=null"]  # the rows' evaluations are read here, their yardstick below
    trained = sweep(
        ["job=train", *TINY, *budget, "method=es", "seed=0,1", "launcher=basic", f"output_dir={tmp_path / 't'}"]
    )
    assert (trained.done, trained.failures) == (2, [])
    rewards = pd.read_csv(tmp_path / "t" / "rewards.csv")
    population = load_config(["method=es"]).method.population
    assert set(rewards["method"]) == {"es"} and rewards["evaluations"].max() == 2 + 5 * (population + 1)
    evaluated = sweep([*TINY, "method=es", "method.evaluations=300", "launcher=basic", f"output_dir={tmp_path / 'e'}"])
    assert (evaluated.done, evaluated.failures) == (1, [])
    results = pd.read_csv(tmp_path / "e" / "results.csv")
    assert set(results["method"]) == {"es"} and (results["evaluations"] <= 300).all()
    assert (results["sum_rate_bps_hz"] >= results["initial_bps_hz"]).all()
    # the yardstick on the same draws, as manifold's own evaluate measures it (float32 rates: 1e-6)
    manifold = evaluate(load_config([*TINY, "method=manifold", f"output_dir={tmp_path / 'm'}"]), [])
    np.testing.assert_allclose(results["reference_bps_hz"], manifold.metrics["sum_rate_bps_hz"], rtol=1e-6)


def test_a_sweeps_summary_reads_whole_in_80_columns(tmp_path):
    wide = ["scenario.user_half_width_m=1,2", "scenario.user_clutter_db_per_m=0,1", "profile.realizations=4"]
    result = runner.invoke(app, ["sweep", *TINY[:-1], *wide, "launcher=basic", f"output_dir={tmp_path}"])
    assert result.exit_code == 0, result.output
    lines = [line for line in result.output.splitlines() if not line.startswith(("tables: ", "sweep: "))]  # paths
    assert max(len(line) for line in lines) <= 80 and "…" not in result.output
    for whole in ("scenario.user_clutter_db_per_m=0", "scenario.user_half_width_m=2", "sum_rate_bps_hz: "):
        assert whole in result.output, whole
    assert "95% interval" in result.output and "4 jobs: 4 run" in result.output
    narrow = runner.invoke(
        app, ["sweep", *TINY, "method=zf", "distance=2,4", "launcher=basic", f"output_dir={tmp_path / 'n'}"]
    )
    assert "│ distance │" in narrow.output.replace("┃", "│") and "intervals where rows < 4" in narrow.output
