"""The benchmark's pieces produce finite, positive figures in the interface's row format, `make bench` holds the
sizes BENCHMARKS.md's claims rest on, and the timer reports what it says (on a scripted clock: no timing is
asserted, speed is checked by `make bench`, not by tests)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import torch

from ristool import timing
from ristool.bench.speed import bench_method, sum_rate_grid
from ristool.benchmarks import BENCH_COLUMNS, MOTION_TARGETS, MOTION_TRACKING_COLUMNS
from ristool.errors import RistoolError
from ristool.system_model import resolve_device
from ristool.timing import best_time

SMALL = ["antennas=4", "users=2", "elements=8", "profile.realizations=4", "device=cpu"]


def check_rows(rows):
    for row in rows:
        assert tuple(row) == BENCH_COLUMNS
        assert math.isfinite(row["value"]) and row["value"] > 0


def test_method_rows():
    cpu = torch.device("cpu")
    check_rows(bench_method("manifold", "tiny", [*SMALL, "method.max_iterations=3"], cpu, repeats=1))


def test_best_time_is_the_fastest_repeat_after_a_warm_up(monkeypatch):
    clock = [0.0]
    durations = iter([9.0, 0.5, 0.2, 0.3])  # the warm-up call is the slowest and must not count
    calls = []

    def run():
        calls.append(1)
        clock[0] += next(durations)

    monkeypatch.setattr(timing.time, "perf_counter", lambda: clock[0])
    assert best_time(run, repeats=3) == pytest.approx(0.2)
    assert len(calls) == 4


def test_the_sum_rate_grid_holds_the_sizes_the_benchmark_claims_rest_on():
    grid = sum_rate_grid(quick=False)
    assert len(grid) == len(set(grid))
    # linear in the cascade: N = 16 .. 512 at two hops, K = 8
    assert {(2, n, 8) for n in (16, 32, 64, 128, 256, 512)} <= set(grid)
    # hop 1 .. 4 at N = 64, and K = 4 .. 32 at hop2_n64 (fig3's size is hop2_n64_k4, fig2's hop2_n128_k8)
    assert {(h, 64, 8) for h in (1, 2, 3, 4)} | {(2, 64, k) for k in (4, 8, 16, 32)} <= set(grid)
    assert len(grid) == 12
    assert sum_rate_grid(quick=True) == [(1, 16, 4), (2, 64, 8)]


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a GPU")
def test_cuda_without_a_gpu_is_a_clear_error():
    with pytest.raises(RistoolError, match="device=cuda: no CUDA device"):
        resolve_device("cuda")
    assert resolve_device("auto").type == "cpu"


def test_sum_rate_grid_rows_and_the_scaling_figure(tmp_path):
    import pandas as pd

    from ristool.bench.speed import bench_sum_rate_grid, cascade_size, reproduce_rows
    from ristool.bench.timing import write_png
    from ristool.figures import sum_rate_scaling

    assert cascade_size([64, 64], 8) == 64 * 8 + 64 * 64
    rows = bench_sum_rate_grid(1, 16, 4, 8, torch.device("cpu")) + bench_sum_rate_grid(2, 32, 4, 8, torch.device("cpu"))
    check_rows(rows)
    table = pd.DataFrame(rows)
    assert set(table["metric"]) == {"realizations_per_s", "cascade_size", "ns_per_cascade_element", "gflops"}
    figure, numbers = sum_rate_scaling.render(table)
    write_png(figure, tmp_path / "scaling.png", None)
    assert (tmp_path / "scaling.png").stat().st_size > 5000
    assert list(numbers["size"]) == ["hop1_n16_k4", "hop2_n32_k4"]  # by the cascade, smallest first
    (tmp_path / "times.csv").write_text("stage,wall_s\nfig2_zf,12\nplots,5\n")
    stages = {r["metric"]: r["value"] for r in reproduce_rows(tmp_path / "times.csv")}
    assert stages == {"fig2_zf_wall_s": 12.0, "plots_wall_s": 5.0, "total_wall_s": 17.0}
    assert reproduce_rows(tmp_path / "absent.csv") == []


def test_the_counted_flops_of_a_ddpg_step_grow_affinely_with_the_minibatch():
    from ristool.bench.speed import ddpg_episode
    from ristool.rl.diagnostics import step_flops

    cpu = torch.device("cpu")
    small = [[*SMALL, f"method.batch_size={b}", f"method.warmup={b}"] for b in (8, 16, 24)]
    flops = [step_flops(*ddpg_episode(overrides, cpu, 100)) for overrides in small]
    assert 0 < flops[0] < flops[1] < flops[2]
    assert flops[2] - flops[1] == pytest.approx(flops[1] - flops[0], rel=1e-9)  # every minibatch row costs the same


def test_a_learners_best_fraction_never_falls_between_marks():
    from ristool.bench.learners import trace_learner

    row = trace_learner([*SMALL, "method=es"], 2000, (500, 1000, 2000), (0.5,))
    fractions = [row["off"], row["@500"], row["@1000"], row["@2000"]]
    assert all(math.isfinite(f) and f > 0 for f in fractions)  # type: ignore[arg-type]
    assert fractions == sorted(fractions)
    assert row["evaluations to 0.50"] <= 2000 or math.isnan(row["evaluations to 0.50"])  # type: ignore[operator]


def test_the_ddpg_family_writes_its_table_and_fills_the_documents_block(tmp_path):
    from typer.testing import CliRunner

    from ristool.bench.__main__ import app

    grid = ["ddpg", "--variants", "table1", "--powers", "5", "--seeds", "0", "--episodes", "2", "--steps", "20"]
    threads = torch.get_num_threads()
    result = CliRunner().invoke(app, [*grid, "--out", str(tmp_path / "main_table1")])
    assert result.exit_code == 0, result.output
    assert torch.get_num_threads() == threads  # measured on one thread, the caller's count given back
    table = pd.read_csv(tmp_path / "main_table1" / "ablation.csv")
    assert list(table["episode"][:2]) == [0, 1] and (table["steps"] == 20).all()
    assert ((table["best"] > 0) & (table["best"] >= table["reward@end"] - 1e-12)).all()
    doc = tmp_path / "doc.md"
    doc.write_text("head\n<!-- begin generated: ddpg/ablation -->\nold\n<!-- end generated: ddpg/ablation -->\ntail\n")
    result = CliRunner().invoke(app, ["ddpg", "--out", str(tmp_path), "--assemble", str(doc)])
    assert result.exit_code == 0, result.output
    text = doc.read_text()
    assert text.startswith("head\n") and text.endswith("tail\n") and "old" not in text
    assert "### Table I as written" in text and "| table1 | 5" in text


def test_fill_blocks_replaces_only_the_blocks_it_has_a_table_for(tmp_path):
    from ristool.tables import fill_blocks, marker, write_table

    write_table(pd.DataFrame({"a": [1.23456], "b": ["x"]}), tmp_path, "one")
    begin, end = marker("fam/one")
    other_begin, other_end = marker("fam/two")
    doc = tmp_path / "doc.md"
    doc.write_text(f"{begin}\nstale\n{end}\n{other_begin}\nkept\n{other_end}\n")
    assert fill_blocks([doc], "fam", tmp_path, ("one", "two")) == [f"{doc}: one"]
    assert (
        doc.read_text()
        == f"{begin}\n| a | b |\n| --- | --- |\n| 1.235 | x |\n{end}\n{other_begin}\nkept\n{other_end}\n"
    )


def latency_table() -> pd.DataFrame:
    """A latency table as `bench.latency.part_latency` writes it, with made-up numbers."""
    rows = [
        ("manifold, 5 iterations", 0.955, 0.92, 30.0, 300.0),
        ("unfolded L2 trained", 0.94, 0.89, 0.6, 9000.0),  # fast, but short of 0.95
        ("unfolded L4 trained", 0.97, 0.93, 0.9, 7000.0),  # the fastest that meets 0.95 / 0.90
        ("unfolded L6 trained", 0.98, 0.95, 1.2, 5000.0),
        ("unfolded L4 untrained", 0.96, 0.92, 0.8, 7100.0),  # untrained rows are never "the policy"
    ]
    table = pd.DataFrame(
        rows, columns=["method", "fraction mean", "fraction worst", "decision ms median", "batched decisions/s"]
    )
    return table.assign(setting="fig3 20 W", draws=16, **{"decision ms worst": table["decision ms median"] * 1.2})


def test_the_policys_benchmark_rows_are_the_fastest_trained_depth_that_meets_the_quality():
    from ristool.benchmarks import policy_rows

    rows = {row["metric"]: row["value"] for row in policy_rows(latency_table())}
    check_rows([r for r in policy_rows(latency_table())])
    assert rows["layers"] == 4 and rows["decision_ms_median"] == 0.9 and rows["batched_decisions_per_s"] == 7000.0
    short = latency_table().assign(**{"fraction worst": 0.5})  # no depth meets the worst-draw target
    assert {row["metric"]: row["value"] for row in policy_rows(short)}["layers"] == 6  # then the best mean


def test_the_latency_figure_is_drawn_with_every_group(tmp_path):
    from ristool.bench.timing import write_png
    from ristool.figures import latency

    figure, numbers = latency.render(latency_table())
    write_png(figure, tmp_path / "latency.png")
    assert (tmp_path / "latency.png").stat().st_size > 10_000
    groups = dict(zip(numbers["method"], numbers["group"], strict=True))
    assert (
        groups["unfolded L4 trained"] == "unfolded, trained"
        and groups["unfolded L4 untrained"] == "unfolded, untrained"
    )
    assert groups["manifold, 5 iterations"] == "manifold cut at 1-50 iterations"


def test_the_policys_targets_name_the_rows_the_latency_family_writes():
    from ristool import benchmarks
    from ristool.bench.latency import SETTINGS
    from ristool.benchmarks import policy_rows

    written = {(r["size"], r["metric"]) for r in policy_rows(latency_table().assign(setting="fig2 2 hops 10 m"))}
    written |= {(r["size"], r["metric"]) for r in policy_rows(latency_table())}
    targets = [t for t in benchmarks.TARGETS if t.benchmark == benchmarks.POLICY]
    assert targets and set(benchmarks.POLICY_SIZES) <= set(SETTINGS)
    for target in targets:
        assert (target.size, target.metric) in written
        assert target.also is None or (target.size, target.also[0]) in written


def test_interleaved_timing_keeps_each_calls_best_round(monkeypatch):
    clock = [0.0]
    monkeypatch.setattr(timing.time, "perf_counter", lambda: clock[0])

    def call(costs):
        spent = iter(costs)
        return lambda: clock.__setitem__(0, clock[0] + next(spent))

    calls = {"a": [call([5.0, 1.0, 2.0])], "b": [call([3.0, 4.0, 0.5]), call([1, 1, 1])]}
    best = timing.interleaved_best(calls, repeats=3)
    assert list(best["a"]) == [1.0] and list(best["b"]) == [0.5, 1.0]


def test_the_training_curve_reads_the_running_minibatch_rate_and_the_held_out_fraction(tmp_path, monkeypatch):
    from ristool.bench import latency

    name = "fig3 20 W L4"
    folder = latency.model_folder(name, tmp_path)
    folder.mkdir(parents=True)
    steps = np.arange(120)
    pd.DataFrame(
        {
            "step": steps,
            "reward": 2.0 + 0.01 * steps,
            "reference_bps_hz": 4.0,
            "validation_over_reference": np.where(steps < 50, 0.9, 0.95),
        }
    ).to_csv(folder / "rewards.csv", index=False)
    monkeypatch.setattr(latency, "train_model", lambda *_: None)
    curve = latency.training_curve(name, tmp_path)
    assert list(curve["step"]) == list(range(1, 121))
    assert curve["minibatch"].iloc[0] == pytest.approx(0.5)
    # the last 50 steps' rewards 2.70 ... 3.19, mean 2.945, over the reference 4
    assert curve["minibatch"].iloc[-1] == pytest.approx(2.945 / 4.0)
    assert curve["validation"].iloc[0] == 0.9 and curve["validation"].iloc[-1] == 0.95
    from ristool.bench.timing import write_png
    from ristool.figures import policy_training

    figure, numbers = policy_training.render(latency.curves_table({name: curve, "another": curve}), latency.WINDOW)
    write_png(figure, tmp_path / "training.png")
    assert (tmp_path / "training.png").stat().st_size > 10_000
    assert list(numbers["model"]) == [name, "another"] and list(numbers["steps"]) == [120, 120]


def test_the_training_part_writes_outside_out_only_the_copy_asked_for(tmp_path, monkeypatch):
    from ristool.bench import latency

    name = "fig3 20 W L4"
    folder = latency.model_folder(name, tmp_path / "out")
    folder.mkdir(parents=True)
    steps = np.arange(400)
    rewards = {"step": steps, "reward": 3.0, "reference_bps_hz": 4.0, "validation_over_reference": 0.9}
    pd.DataFrame(rewards).to_csv(folder / "rewards.csv", index=False)
    monkeypatch.setattr(latency, "train_model", lambda *_: None)
    monkeypatch.setattr(latency, "TRAINING_MODELS", (name,))
    monkeypatch.chdir(tmp_path)
    before = set(tmp_path.rglob("*"))
    latency.run("training", tmp_path / "out")
    assert {p for p in set(tmp_path.rglob("*")) - before if not p.is_relative_to(tmp_path / "out")} == set()
    assert (tmp_path / "out" / "policy_training.png").is_file() and (tmp_path / "out" / "training.csv").is_file()
    latency.run("training", tmp_path / "out", latency.Copies(training_figure=tmp_path / "docs" / "training.png"))
    assert (tmp_path / "docs" / "training.png").read_bytes() == (tmp_path / "out" / "policy_training.png").read_bytes()


def test_the_scaling_exponent_and_summary_read_the_rows_as_their_docstrings_say():
    """Time c N^1.5 from N = 256 on (and an overhead-bound N = 64 left out of the fit); a failed point says so;
    the share is of manifold (large-N)'s rate at the same N, and the draw rows time the draw."""
    from ristool.bench.scaling import exponent, summary

    elements = pd.Series([64, 256, 1024, 4096])
    seconds = pd.Series([5.0, 256**1.5, 1024**1.5, 4096**1.5]) * 1e-6
    assert exponent(elements, seconds) == pytest.approx(1.5)
    assert math.isnan(exponent(pd.Series([64, 256]), pd.Series([1.0, 2.0])))
    rows = pd.DataFrame(
        [
            {
                "method": "manifold (large-N)",
                "elements": 256,
                "draw_s": 9.0,
                "time_s": 2.0,
                "rate": 4.0,
                "peak_mb": 500.0,
            },
            {
                "method": "manifold (large-N)",
                "elements": 1024,
                "draw_s": 9.0,
                "time_s": 16.0,
                "rate": 8.0,
                "peak_mb": 900.0,
            },
            {"method": "zf", "elements": 256, "draw_s": 9.0, "time_s": 0.5, "rate": 1.0, "peak_mb": 400.0},
            {"method": "zf", "elements": 1024, "error": "MemoryError"},
            {"method": "draw (rayleigh)", "elements": 256, "draw_s": 0.1, "time_s": 5.0, "rate": 1.0, "peak_mb": 300.0},
            {
                "method": "draw (rayleigh)",
                "elements": 1024,
                "draw_s": 1.6,
                "time_s": 5.0,
                "rate": 1.0,
                "peak_mb": 700.0,
            },
        ]
    )
    table = summary(rows).set_index("method")
    assert table.loc["manifold (large-N)", "N = 256"] == "2 s, 500 MB, 1.000"
    assert table.loc["manifold (large-N)", "exponent"] == pytest.approx(1.5)
    assert table.loc["zf", "N = 256"] == "0.5 s, 400 MB, 0.250"
    assert table.loc["zf", "N = 1,024"] == "failed: MemoryError"
    assert table.loc["draw (rayleigh)", "N = 1,024"] == "1.6 s, 700 MB"
    assert table.loc["draw (rayleigh)", "exponent"] == pytest.approx(2.0)
    # with each draw's rates: the share's interval on the same draws (ZF's 0.8 and 1.8 against manifold's 4 and
    # 6, shares 0.2 and 0.3: two draws, an interval wide around them)
    with_rates = rows.assign(rates=None)
    with_rates.loc[0, "rates"], with_rates.loc[2, "rates"] = "4 6", "0.8 1.8"
    share = summary(with_rates).set_index("method").loc["zf", "N = 256"]
    low, high = (float(x) for x in share.split("[")[1].rstrip("]").split(","))
    assert share.startswith("0.5 s, 400 MB, 0.250 [") and low < 0.25 < high


def test_a_scaling_point_is_measured_in_a_process_of_its_own():
    from ristool.bench.scaling import MEASURE
    from ristool.bench.timing import in_fresh_process

    result = in_fresh_process(MEASURE, ["method=zf"], 16, 1)
    assert isinstance(result, dict), result
    assert set(result) == {"draw_s", "time_s", "worst_s", "rate", "rates", "iterations", "peak_mb"}
    assert math.isnan(result.pop("iterations"))  # zf iterates nothing
    assert float(result.pop("rates")) == pytest.approx(result["rate"])  # one draw: its rate is the mean
    assert all(math.isfinite(v) and v > 0 for v in result.values())
    assert isinstance(in_fresh_process(MEASURE, ["method=ao", "hop=2"], 16, 1), str)  # AO refuses a chain: its line


def test_the_channel_model_study_reads_the_latency_that_keeps_0_9():
    """Kept shares 1.0, 0.95, 0.85, 0.5 at 0.1, 1, 10, 100 ms: 0.9 is crossed half-way in log latency between 1
    and 10 ms (sqrt(10) ms); a curve that never falls below 0.9 on the grid reads NaN; the figure draws a line
    per channel model."""
    from ristool.bench.motion import channels_summary, latency_for
    from ristool.figures.motion import channels_figure

    latencies = [0.1, 1.0, 10.0, 100.0]
    rows = []
    for name, kept in (("multiray (eq. 1)", [1.0, 0.95, 0.85, 0.5]), ("los, pure LOS", [1.0, 0.99, 0.98, 0.97])):
        for latency, value in zip(latencies, kept, strict=True):
            rows.append({"channel": name, "speed_m_s": 1.0, "latency_ms": latency, "kept": value,
                         "kept_ci_low": value - 0.01, "kept_ci_high": value + 0.01})  # fmt: skip
    table = pd.DataFrame(rows)
    multiray = table[table["channel"] == "multiray (eq. 1)"]
    assert latency_for(multiray) == pytest.approx(math.sqrt(10.0))
    assert math.isnan(latency_for(table[table["channel"] == "los, pure LOS"]))
    summary = channels_summary(table, 0.12e12).set_index("channel")
    assert summary.loc["multiray (eq. 1)", "latency keeping 0.9 (ms)"] == f"{math.sqrt(10.0):.3g}"
    assert summary.loc["multiray (eq. 1)", "fading coherence time (ms)"] == "1.06"
    low, high = (float(x) for x in summary.loc["multiray (eq. 1)", "its range from the interval (ms)"].split("-"))
    assert low < math.sqrt(10.0) < high
    figure = channels_figure(table, 0.9)
    assert len(figure.axes[0].get_legend().get_texts()) == 2


def test_the_motion_targets_name_channel_models_the_trackers_run_on():
    """Every per-channel target of claim 8 names a channel model of the study and one the trackers run on, at a
    speed they run at: a renamed model would leave its target without a row."""
    from ristool.bench.motion import CHANNEL_MODELS, SPEEDS_M_S, TRACKING_CHANNELS

    for channel, speed in MOTION_TARGETS:
        assert channel in CHANNEL_MODELS and channel in TRACKING_CHANNELS
        assert speed in SPEEDS_M_S


def test_the_trackers_table_writes_each_share_beside_its_interval():
    from ristool.bench.motion import tracking_table

    shares = pd.DataFrame(
        [["rayleigh", 1.0, "zf (no RIS)", False, 0.346, 8, 0.5, 0.4, 0.6, 0.25, 0.2, 0.3, 0.9, 0.8, 1.0]],
        columns=list(MOTION_TRACKING_COLUMNS),
    )
    row = tracking_table(shares).iloc[0]
    assert (row["speed (m/s)"], row["start"], row["update ms (measured)"]) == ("1", "cold", "0.346")
    assert (row["kept"], row["of optimum"]) == ("0.500 [0.400, 0.600]", "0.250 [0.200, 0.300]")
    assert row["of instant oracle"] == "0.900 [0.800, 1.000]"


def test_a_traced_model_takes_a_few_frames_a_latency_and_the_others_the_study_s_frame():
    """Each frame of a traced model traces the users' links again: TRACED_FRAMES frames a latency, where the
    stochastic models take the study's 0.05 ms frame (the latency itself, where shorter)."""
    from ristool.bench.motion import CHANNEL_MODELS, FRAME_MS, TRACED_FRAMES, TRACED_MODEL, frame_ms

    assert CHANNEL_MODELS[TRACED_MODEL] == ["channel=raytraced"]
    assert frame_ms(TRACED_MODEL, 10.0) == 10.0 / TRACED_FRAMES
    assert frame_ms("rayleigh", 10.0) == FRAME_MS and frame_ms("rayleigh", 0.02) == 0.02
