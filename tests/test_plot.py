"""`ristool plot`: figures from small fixtures of saved results, the 1 Gbit/s reach, and missing results."""

from __future__ import annotations

import io
import math
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from ristool.cli import app
from ristool.figures.rewards import render as render_rewards
from ristool.figures.throughput import reach_m, reach_table

runner = CliRunner()


def fig2_fixture(reach: dict[tuple[str, int], float], draws: int = 3) -> pd.DataFrame:
    """Throughput decaying exponentially in distance, crossing 1 Gbit/s exactly at each scheme's `reach`."""
    rows = []
    rng = np.random.default_rng(0)
    for (method, hop), crossing in reach.items():
        for d in range(1, 21):
            for seed in range(draws):
                spread = 1 + 0.05 * rng.standard_normal()
                rows.append(
                    {
                        "method": method,
                        "hop": hop,
                        "distance_m": float(d),
                        "pt_w": 10.0,
                        "seed": 0,
                        "realization": seed,
                        "throughput_bps": 1e9 * np.exp(-0.4 * (d - crossing)) * spread,
                    }
                )
    table = pd.DataFrame(rows)
    table["sum_rate_bps_hz"] = table["throughput_bps"] / 12e9
    return table


def test_reach_interpolates_in_log_throughput():
    d = np.arange(1.0, 21.0)
    assert reach_m(d, 1e9 * np.exp(-0.4 * (d - 12.3))) == pytest.approx((12.3, False))
    assert reach_m(d, np.full(20, 5e9)) == (20.0, True)  # never falls below: censored at the last distance
    assert np.isnan(reach_m(d, np.full(20, 1e8))[0])


def test_fig2_from_saved_results(tmp_path):
    results = tmp_path / "fig2"
    results.mkdir()
    table = fig2_fixture({("zf", 0): 8.2, ("manifold", 1): 10.5, ("manifold", 2): 14.0, ("ddpg", 2): 30.0})
    table.to_parquet(results / "results.parquet")
    out = tmp_path / "figures"
    result = runner.invoke(app, ["plot", "fig2", "--results", str(results), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert (out / "fig2.png").stat().st_size > 10_000 and (out / "fig2.pdf").read_bytes().startswith(b"%PDF")
    reach = pd.read_csv(out / "fig2_reach.csv").set_index("scheme")
    assert reach.loc["ZF, no RIS", "reach_1gbps_m"] == pytest.approx(8.2, abs=0.3)
    assert reach.loc["manifold, 2-hop", "reach_1gbps_m"] == pytest.approx(14.0, abs=0.3)
    assert bool(reach.loc["DDPG (Table I), 2-hop", "censored"])
    assert reach_table(table)["draws_per_point"].eq(3).all()


def test_fig3_from_saved_rewards_csv(tmp_path):
    results = tmp_path / "fig3"
    results.mkdir()
    steps = np.arange(200)
    rows = [
        pd.DataFrame(
            {
                "pt_w": pt,
                "seed": seed,
                "step": steps,
                "reward": pt / 10 * (1 - np.exp(-steps / 50)) + 0.01 * seed,
                "reference_bps_hz": pt / 8,
            }
        )
        for pt in (5.0, 20.0, 30.0)
        for seed in range(2)
    ]
    table = pd.concat(rows)
    table["average_reward"] = table.groupby(["pt_w", "seed"])["reward"].transform(lambda r: r.expanding().mean())
    table.to_csv(results / "rewards.csv", index=False)
    out = tmp_path / "figures"
    result = runner.invoke(app, ["plot", "fig3", "--results", str(results), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert (out / "fig3.png").is_file() and (out / "fig3.pdf").is_file()
    numbers = pd.read_csv(out / "fig3_rewards.csv").set_index("pt_w")
    assert set(numbers["method"]) == {"ddpg"}  # no method column: the Table I agent
    assert list(numbers["seeds"]) == [2, 2, 2]
    assert numbers["final_reward"].is_monotonic_increasing
    assert numbers.loc[30.0, "reference_bps_hz"] == pytest.approx(30 / 8)
    assert set(numbers["reference"]) == {"manifold"}  # unnamed: method.reference's default


@pytest.mark.parametrize("content", [None, b"method,hop\nzf,0\n", b"\x00\x01garbage"])
def test_plot_without_usable_results_is_one_line_and_writes_nothing(tmp_path, content):
    results = tmp_path / "fig2"
    results.mkdir()
    if content is not None:
        (results / "results.csv").write_bytes(content)
    out = tmp_path / "figures"
    result = runner.invoke(app, ["plot", "fig2", "--results", str(results), "--out", str(out)])
    assert result.exit_code == 2
    assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1
    assert str(results) in result.output
    assert not out.exists()


def test_plot_an_unknown_figure():
    result = runner.invoke(app, ["plot", "fig9"])
    assert result.exit_code == 2 and "fig9" in result.output


def test_fig3_without_a_sweep_names_the_latest_training_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name, age in (("older", 100), ("newer", 10)):
        run = tmp_path / "results" / "train" / name
        run.mkdir(parents=True)
        (run / "rewards.csv").write_text("episode,step\n")
        os.utime(run / "rewards.csv", (1e9 - age, 1e9 - age))
    result = runner.invoke(app, ["plot", "fig3", "--out", str(tmp_path / "figures")])
    assert result.exit_code == 2 and len(result.output.strip().splitlines()) == 1
    message = " ".join(result.output.split())
    assert "run the figure's sweep first, or draw one training run with --results" in message
    assert message.endswith(str(Path("results") / "train" / "newer"))


def _exponential_rows(method, hop, reach_m, knob, value, distances):
    """Throughput falling exponentially through 1 Gbit/s exactly at `reach_m` (log-linear interpolation is exact)."""
    throughput = 1e9 * np.exp(-(distances - reach_m) / 3.0)
    return pd.DataFrame(
        {"method": method, "hop": hop, "distance_m": distances, "throughput_bps": throughput, knob: value}
    )


def test_sensitivity_finds_each_schemes_reach_and_the_papers_regime(tmp_path):
    distances = np.arange(1.0, 41.0)
    knob = "scenario.user_clutter_db_per_m"
    reaches = {1: (22.8, 30.0, 30.0 * 1.14), 2: (10.0, 11.0, 15.0), 3: (8.0, 9.0, 40.5)}  # zf, one hop, two hops
    parts = [
        _exponential_rows(method, hop, reach, knob, value, distances)
        for value, triple in reaches.items()
        for (method, hop), reach in zip([("zf", 2), ("manifold", 1), ("manifold", 2)], triple, strict=True)
    ]
    parts.append(_exponential_rows("zf", 0, 12.0, "scenario.last_ris", "halfway", distances))
    fixed = _exponential_rows("zf", 0, 13.0, "scenario.last_ris_x_m", 12.0, distances)
    parts.append(fixed.assign(**{"scenario.last_ris": "fixed"}))  # a sweep that sets two keys
    results = tmp_path / "sensitivity"
    results.mkdir()
    pd.concat(parts).to_csv(results / "results.csv", index=False)
    out = tmp_path / "figures"
    result = runner.invoke(app, ["plot", "sensitivity", "--results", str(results), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert (out / "sensitivity.png").stat().st_size > 10_000
    numbers = pd.read_csv(out / "sensitivity_reach.csv")
    clutter = numbers[numbers["knob"] == knob].set_index("value")
    assert [float(v) for v in clutter.index] == [1.0, 2.0, 3.0]
    np.testing.assert_allclose(clutter["zf_reach_m"], [22.8, 10.0, 8.0], rtol=1e-9)
    np.testing.assert_allclose(
        clutter["two_hop_over_zf"], [1.5, 1.5, 40 / 8], rtol=1e-9
    )  # a censored reach is the grid's end
    np.testing.assert_allclose(clutter["two_hop_over_one_hop"], [1.14, 15 / 11, 40 / 9], rtol=1e-9)
    assert list(clutter["two_hop_censored"]) == [False, False, True]  # 40.5 m is beyond the 40 m grid
    assert list(clutter["paper_regime"]) == [True, False, False]  # +50 % and +14 %; +36 % over one hop; censored
    assert clutter["two_hop_best_share_1_20m"].iloc[1] == pytest.approx(1.0)
    halfway = numbers[numbers["knob"] == "scenario.last_ris"]
    assert len(halfway) == 1 and halfway["zf_reach_m"].iloc[0] == pytest.approx(12.0)  # the fixed rows went:
    at_x = numbers[numbers["knob"] == "scenario.last_ris_x_m"]
    assert len(at_x) == 1 and at_x["zf_reach_m"].iloc[0] == pytest.approx(13.0)  # to the more specific knob


@pytest.mark.parametrize("reference", [None, "zf"])
def test_fig3_draws_each_agent_against_its_reference(tmp_path, reference):
    results = tmp_path / "fig3"
    results.mkdir()
    steps = np.arange(100)
    rows = [
        pd.DataFrame(
            {
                "method": method,
                "pt_w": 5.0,
                "seed": seed,
                "step": steps,
                "reward": level * np.ones(100),
                "average_reward": level * np.ones(100),
                "reference_bps_hz": 2.0,
            }
        )
        for method, level in ((None, 0.5), ("ddpg_hybrid", 1.9))
        for seed in range(2)
    ]
    table = pd.concat(rows)
    if reference:  # a sweep that set method.reference has it as a column
        table["method.reference"] = reference
    table.to_csv(results / "rewards.csv", index=False)
    out = tmp_path / "figures"
    result = runner.invoke(app, ["plot", "fig3", "--results", str(results), "--out", str(out)])
    assert result.exit_code == 0, result.output
    numbers = pd.read_csv(out / "fig3_rewards.csv").set_index("method")
    assert list(numbers.index) == ["ddpg", "ddpg_hybrid"]  # a row without a method is the Table I agent
    np.testing.assert_allclose(numbers["final_fraction_of_reference"], [0.25, 0.95])
    assert list(numbers["reference"]) == [reference or "manifold"] * 2
    figure, _ = render_rewards(table)
    assert f"dashed: {reference or 'manifold'} on the same channels" in figure.get_suptitle()


def test_fig3_puts_reward_evaluations_on_its_axis_when_asked(tmp_path):
    """A learner of 33 evaluations a step beside one of one a step, at two powers: each row's evaluations to 90 %
    of its final average; a DDPG table without the column counts one a step after its initial action's."""
    results = tmp_path / "fig3"
    results.mkdir()
    steps = np.arange(10)
    ramp = np.minimum(1.0, (steps + 1) / 5.0)  # running average reaches 0.9 of its end (1.0) at step 4
    es = pd.concat(
        pd.DataFrame(
            {"method": "es", "pt_w": pt, "seed": 0, "step": steps, "reward": pt * ramp, "average_reward": pt * ramp}
        ).assign(evaluations=2 + 33 * (steps + 1), reference_bps_hz=1.2 * pt)
        for pt in (5.0, 20.0)
    )
    ddpg = es.drop(columns="evaluations").assign(method="ddpg", reward=0.5 * es["reward"])
    pd.concat([es, ddpg]).to_csv(results / "rewards.csv", index=False)
    out = tmp_path / "figures"
    result = runner.invoke(app, ["plot", "fig3", "--x", "evaluations", "--results", str(results), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert (out / "fig3.png").stat().st_size > 10_000
    numbers = pd.read_csv(out / "fig3_rewards.csv").set_index(["method", "pt_w"])
    assert numbers.loc[("es", 5.0), "evaluations_to_90pct"] == 2 + 33 * 5
    assert numbers.loc[("ddpg", 5.0), "evaluations_to_90pct"] == 4 + 2
    assert numbers.loc[("es", 20.0), "evaluations"] == 2 + 33 * 10 and numbers.loc[("ddpg", 20.0), "evaluations"] == 11
    bad = runner.invoke(app, ["plot", "fig2", "--x", "evaluations", "--results", str(results)])
    assert bad.exit_code == 2 and "--x evaluations" in bad.output


def test_fig3_by_evaluations_is_a_panel_per_power_with_every_learner_on_one_shared_log_axis():
    """Not a panel per method with its own x range: per transmit power the instant and the average reward, each
    panel holding both learners (DDPG to 11 evaluations, es to 332), all on one logarithmic axis."""
    steps = np.arange(10)
    ramp = np.minimum(1.0, (steps + 1) / 5.0)
    es = pd.concat(
        pd.DataFrame(
            {"method": "es", "pt_w": pt, "seed": seed, "step": steps, "reward": pt * ramp, "average_reward": pt * ramp}
        ).assign(evaluations=2 + 33 * (steps + 1), reference_bps_hz=1.2 * pt)
        for pt in (5.0, 20.0, 30.0)
        for seed in (0, 1)
    )
    ddpg = es.assign(method="ddpg", evaluations=es["step"] + 2, reward=0.5 * es["reward"])
    figure, _ = render_rewards(pd.concat([es, ddpg]), "evaluations")
    axes = figure.axes
    assert len(axes) == 2 * 3  # instant and average reward for each of the three powers, whatever the learners
    titles = [ax.get_title() for ax in axes]
    for pt in (5, 20, 30):
        assert sum(title.startswith(f"Pt = {pt} W: ") for title in titles) == 2, titles
    for ax in axes:
        assert ax.get_xscale() == "log"
        assert axes[0].get_shared_x_axes().joined(axes[0], ax)
        assert ax.get_xlim() == axes[0].get_xlim()
        solid = [line for line in ax.lines if line.get_linestyle() == "-"]
        assert [line.get_label() for line in solid] == ["DDPG (Table I) (2 seeds)", "ES (2 seeds)"]
        assert max(solid[0].get_xdata()) == 11 and max(solid[1].get_xdata()) == 2 + 33 * 10
    low, high = axes[0].get_xlim()
    assert low <= 2 and high >= 2 + 33 * 10  # one range that holds both learners
    instant = axes[0].lines[1]  # es at 5 W, instant reward: the mean over the two seeds at each count
    np.testing.assert_allclose(instant.get_ydata(), 5.0 * ramp)
    assert "mean over seeds (and episodes) at each evaluation count" in figure.get_suptitle()


def test_size_finds_each_schemes_reach_per_surface_and_the_spherical_waves_share(tmp_path):
    """Reaches set per (scheme, N): the figure's numbers give them back, the throughput at 10 m and 20 m is the
    curve's there, and the spherical rows (each reach 0.8x the plane one's) carry the ratios; the plane rows,
    swept without a wavefront column, count as plane waves."""
    distances = np.arange(1.0, 31.0)
    reaches = {
        ("zf", 0): {64: 7.0, 1024: 7.0},
        ("manifold", 1): {64: 12.0, 1024: 16.0},
        ("manifold", 2): {64: 18.0, 1024: 35.0},
    }
    parts = []
    for (method, hop), per_n in reaches.items():
        for elements, reach in per_n.items():
            parts.append(_exponential_rows(method, hop, reach, "elements", elements, distances))
            spherical = _exponential_rows(method, hop, 0.8 * reach, "elements", elements, distances)
            parts.append(spherical.assign(**{"channel.wavefront": "spherical"}))
    results = tmp_path / "size"
    results.mkdir()
    pd.concat(parts).to_csv(results / "results.csv", index=False)
    out = tmp_path / "figures"
    result = runner.invoke(app, ["plot", "size", "--results", str(results), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert (out / "size.png").stat().st_size > 10_000
    numbers = pd.read_csv(out / "size_reach.csv").set_index(["wavefront", "method", "hop", "elements"])
    plane = numbers.loc["plane"]
    for (method, hop), per_n in reaches.items():
        for elements, reach in per_n.items():
            row = plane.loc[(method, hop, elements)]
            assert bool(row["censored"]) == (reach > 30)
            assert row["reach_1gbps_m"] == pytest.approx(min(reach, 30.0), rel=1e-9)
            assert row["at_10m_gbps"] == pytest.approx(np.exp(-(10 - reach) / 3.0), rel=1e-9)
            assert row["at_20m_gbps"] == pytest.approx(np.exp(-(20 - reach) / 3.0), rel=1e-9)
            ratio = numbers.loc[("spherical", method, hop, elements)]
            if reach > 30:  # the plane reach beyond the 30 m grid (the spherical one at 28 m): no ratio
                assert math.isnan(ratio["reach_ratio"])
            else:
                assert ratio["reach_ratio"] == pytest.approx(0.8, rel=1e-9)
            assert ratio["at_10m_ratio"] == pytest.approx(np.exp(-0.2 * reach / 3.0), rel=1e-9)
    assert plane["reach_ratio"].isna().all()


def test_size_refuses_a_sweep_without_elements(tmp_path):
    results = tmp_path / "fig2"
    results.mkdir()
    _exponential_rows("zf", 0, 7.0, "pt_w", 10.0, np.arange(1.0, 5.0)).to_csv(results / "results.csv", index=False)
    result = runner.invoke(app, ["plot", "size", "--results", str(results), "--out", str(tmp_path / "figures")])
    assert result.exit_code == 2 and len(result.output.strip().splitlines()) == 1
    assert "lacks the columns elements" in " ".join(result.output.split())
    assert not (tmp_path / "figures").exists()


@pytest.mark.parametrize("figure", ["fig2", "sensitivity"])
def test_a_figure_without_its_folder_names_the_latest_fitting_sweep(tmp_path, monkeypatch, figure):
    monkeypatch.chdir(tmp_path)
    fitting = "method,hop,distance_m,throughput_bps\nzf,0,1.0,1e9\n"
    sweeps = {  # name -> (table file, content, age in s): the newest two do not fit a Fig. 2 table
        "2026-01-01_00-00-00": ("results.parquet", None, 300),
        "2026-01-02_00-00-00": ("results.csv", fitting, 200),
        "2026-01-03_00-00-00": ("results.csv", "method,hop\nzf,0\n", 100),
        "2026-01-04_00-00-00": ("rewards.csv", "pt_w,seed,step,reward,average_reward\n5,0,0,1,1\n", 50),
    }
    for name, (file, content, age) in sweeps.items():
        run = tmp_path / "results" / "sweep" / name
        run.mkdir(parents=True)
        if content is None:
            pd.read_csv(io.StringIO(fitting)).to_parquet(run / file)
        else:
            (run / file).write_text(content)
        os.utime(run / file, (1e9 - age, 1e9 - age))
    result = runner.invoke(app, ["plot", figure, "--out", str(tmp_path / "figures")])
    assert result.exit_code == 2 and len(result.output.strip().splitlines()) == 1
    message = " ".join(result.output.split())
    assert "run the figure's sweep first, or draw the latest sweep with --results" in message
    assert message.endswith(str(Path("results") / "sweep" / "2026-01-02_00-00-00"))
    assert not (tmp_path / "figures").exists()


def test_motion_draws_each_setting_and_its_numbers_give_the_rates_back(tmp_path):
    """Two settings (K = 4 and K = 8), ZF and manifold at five speeds, manifold also warm: the numbers hold each
    (setting, method, warm start, speed)'s mean, its share of its static rate and of manifold's static rate."""
    from test_report import motion_rows

    rates = {"zf": [0.4, 0.35, 0.3, 0.2, 0.1], "manifold": [1.0, 0.5, 0.2, 0.15, 0.1]}
    static = {"zf": 0.4, "manifold": 1.0}
    fig3 = motion_rows(rates, static)
    fig2 = motion_rows(rates, static).assign(users=8, distance_m=10.0, pt_w=10.0)
    fig2["sum_rate_bps_hz"] *= 2.0
    warm = motion_rows({"manifold": [1.0, 0.6, 0.3, 0.2, 0.1]}, static).assign(warm_start=True)
    results = tmp_path / "motion"
    results.mkdir()
    pd.concat([fig3, fig2, warm]).to_csv(results / "results.csv", index=False)
    out = tmp_path / "figures"
    result = runner.invoke(app, ["plot", "motion", "--results", str(results), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert (out / "motion.png").stat().st_size > 10_000
    numbers = pd.read_csv(out / "motion_speed.csv")
    row = numbers[(numbers["users"] == 4) & (numbers["method"] == "manifold") & ~numbers["warm_start"]]
    row = row.set_index("speed_m_s")
    assert row.loc[0.3, "rate_bps_hz"] == pytest.approx(0.2) and row.loc[0.3, "kept"] == pytest.approx(0.2)
    assert row.loc[0.3, "of_optimum"] == pytest.approx(0.2) and row.loc[0.3, "zf_bps_hz"] == pytest.approx(0.3)
    # margin over ZF +0.15 at 0.1 m/s, -0.1 at 0.3 m/s: 0.6 of the way in log speed
    assert row.loc[1.0, "falls_below_zf_m_s"] == pytest.approx(0.1 * 3**0.6, rel=1e-9)
    doubled = numbers[(numbers["users"] == 8) & (numbers["method"] == "manifold")].set_index("speed_m_s")
    assert doubled.loc[1.0, "kept"] == pytest.approx(0.3) and doubled.loc[1.0, "latency"] == "measured"
    assert len(numbers[numbers["warm_start"]]) == 5
