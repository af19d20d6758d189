"""The command line through Typer's CliRunner and the real entry point: jobs, run folders, errors."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import torch
import yaml
from typer.testing import CliRunner

from ristool.cli import app
from ristool.system_model import effective_channel, sum_rate

runner = CliRunner()
SMALL = ["antennas=4", "users=3", "elements=16", "profile.realizations=6"]


def invoke(*args: str):
    return runner.invoke(app, list(args))


def recompute_sum_rate(channels: dict, solution: dict, noise_w: float) -> np.ndarray:
    """Sum rate of `solution.npz` on `channels.npz`, from the files alone."""
    hop = int(solution["hop"])
    W = torch.as_tensor(channels["W"]).to(torch.complex128)
    H = [torch.as_tensor(channels[f"H{i}"]).to(torch.complex128) for i in range(1, hop + 1)]
    G = [
        torch.as_tensor(channels[f"G{i}"]).to(torch.complex128) if f"G{i}" in channels else None
        for i in range(1, hop + 1)
    ]
    thetas = [torch.as_tensor(solution[f"theta{i}"]).to(torch.complex128) for i in range(1, hop + 1)]
    h = effective_channel(W, H, G, thetas)
    return sum_rate(h, torch.as_tensor(solution["F"]).to(torch.complex128), noise_w).numpy()


def foreign_channel_file(path, rng, R=5, K=3, M=4, N=(6, 5)):
    """A channel file as another program (a MATLAB or numpy script) would write it; one hop when len(N) == 1."""

    def cn(*shape):
        return ((rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) * 1e-4).astype(np.complex128)

    arrays = {"W": cn(R, K, M) * 0.1, "H1": cn(R, N[0], M)}
    if len(N) == 1:
        arrays["G1"] = cn(R, K, N[0])
    else:
        arrays.update(H2=cn(R, N[1], N[0]), G2=cn(R, K, N[1]))
    arrays.update(pt_w=2.0, noise_w=1e-9, bandwidth_hz=5e9)
    if str(path).endswith(".mat"):
        from scipy.io import savemat

        savemat(path, arrays)
    else:
        np.savez(path, **arrays)
    return arrays


@pytest.mark.parametrize(
    "method, elements", [("zf", (6, 5)), ("random", (6, 5)), ("manifold", (6, 5)), ("ao", (6,)), ("manifold", (6,))]
)
@pytest.mark.parametrize("suffix", [".npz", ".mat"])
def test_evaluate_on_a_foreign_channel_file(tmp_path, method, elements, suffix):
    channels = foreign_channel_file(tmp_path / f"theirs{suffix}", np.random.default_rng(0), N=elements)
    out = tmp_path / "run"
    result = invoke("evaluate", f"method={method}", f"channels={tmp_path / f'theirs{suffix}'}", f"output_dir={out}")
    assert result.exit_code == 0, result.output
    metrics = pd.read_csv(out / "metrics.csv")
    with np.load(out / "solution.npz", allow_pickle=False) as data:
        solution = {k: data[k] for k in data.files}
    assert {"realization", "method", "sum_rate_bps_hz", "throughput_bps"} <= set(metrics.columns)
    assert len(metrics) == 5 and (metrics["method"] == method).all()
    F = solution["F"]
    assert F.shape == (5, 4, 3)
    assert np.all(np.abs(F) ** 2 @ np.ones(3) @ np.ones(4) <= 2.0 * (1 + 1e-5))  # tr(F F^H) <= Pt from the file
    if method != "zf":
        assert int(solution["hop"]) == len(elements)
        for i, n in enumerate(elements, start=1):
            assert solution[f"theta{i}"].shape == (5, n)
            np.testing.assert_allclose(np.abs(solution[f"theta{i}"]), 1.0, atol=1e-6)
    recomputed = recompute_sum_rate(channels, solution, noise_w=1e-9)
    np.testing.assert_allclose(metrics["sum_rate_bps_hz"], recomputed, rtol=1e-4)
    np.testing.assert_allclose(metrics["throughput_bps"], recomputed * 5e9, rtol=1e-4)
    config = yaml.safe_load((out / "config.yaml").read_text())
    assert config["method"]["name"] == method and config["provenance"]["ristool_version"]
    assert f"method={method}" in config["overrides"]


def test_generate_then_evaluate_reproduces_the_same_numbers(tmp_path):
    gen = invoke("generate", *SMALL, "seed=3", f"output_dir={tmp_path / 'gen'}")
    assert gen.exit_code == 0, gen.output
    channel_file = tmp_path / "gen" / "channels.npz"
    from_file = invoke(
        "evaluate", "method=random", f"channels={channel_file}", "seed=3", f"output_dir={tmp_path / 'a'}"
    )
    direct = invoke("evaluate", "method=random", *SMALL, "seed=3", f"output_dir={tmp_path / 'b'}")
    again = invoke("evaluate", "method=random", *SMALL, "seed=3", f"output_dir={tmp_path / 'c'}")
    other = invoke("evaluate", "method=random", *SMALL, "seed=4", f"output_dir={tmp_path / 'd'}")
    assert all(r.exit_code == 0 for r in (from_file, direct, again, other))
    rates = {k: pd.read_csv(tmp_path / k / "metrics.csv")["sum_rate_bps_hz"].to_numpy() for k in "abcd"}
    np.testing.assert_array_equal(rates["b"], rates["c"])
    np.testing.assert_allclose(rates["a"], rates["b"], rtol=1e-6)
    assert not np.allclose(rates["b"], rates["d"])


def test_imperfect_csi_costs_rate_and_is_recorded(tmp_path):
    small = [*SMALL, "method=manifold", "profile.realizations=8"]
    perfect = invoke("evaluate", *small, f"output_dir={tmp_path / 'p'}")
    noisy = invoke("evaluate", *small, "csi_error=0.5", f"output_dir={tmp_path / 'n'}")
    assert perfect.exit_code == 0 and noisy.exit_code == 0
    a, b = (pd.read_csv(tmp_path / k / "metrics.csv") for k in "pn")
    assert (a["csi_error"] == 0).all() and (b["csi_error"] == 0.5).all()
    assert b["sum_rate_bps_hz"].mean() < a["sum_rate_bps_hz"].mean()


def test_phase_bits_report_rates_before_and_after(tmp_path):
    result = invoke("evaluate", *SMALL, "method=manifold", "ris.phase_bits=2", f"output_dir={tmp_path / 'q'}")
    assert result.exit_code == 0, result.output
    metrics = pd.read_csv(tmp_path / "q" / "metrics.csv")
    assert (metrics["phase_bits"] == 2).all()
    assert (metrics["sum_rate_bps_hz"] <= metrics["sum_rate_continuous_bps_hz"] + 1e-6).all()
    with np.load(tmp_path / "q" / "solution.npz") as data:
        levels = np.angle(data["theta1"]) / (np.pi / 2)
    np.testing.assert_allclose(levels, np.round(levels), atol=1e-5)


def test_default_run_folder_is_under_results(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = invoke("evaluate", *SMALL)
    assert result.exit_code == 0, result.output
    (run,) = (tmp_path / "results" / "evaluate").iterdir()
    assert {p.name for p in run.iterdir()} == {"config.yaml", "metrics.csv", "solution.npz"}
    assert "sum_rate_bps_hz" in result.output


def _summary_value(output: str, label: str) -> float:
    (line,) = [line for line in output.splitlines() if f" {label} " in line]
    return float(line.strip("│ ").split("│")[-1])


def test_zf_cancels_interference_at_full_power_and_the_summary_says_so(tmp_path):
    assert invoke("generate", *SMALL, f"output_dir={tmp_path / 'g'}").exit_code == 0
    result = invoke(
        "evaluate", "method=zf", *SMALL, f"channels={tmp_path / 'g' / 'channels.npz'}", f"output_dir={tmp_path / 'z'}"
    )
    assert result.exit_code == 0, result.output
    channels, solution = np.load(tmp_path / "g" / "channels.npz"), np.load(tmp_path / "z" / "solution.npz")
    gains = np.abs(np.einsum("rkm,rmj->rkj", channels["W"], solution["F"])) ** 2  # |w_k f_j|^2, [R, K, K]
    wanted = np.einsum("rkk->rk", gains)
    leaked = gains.sum(-1) - wanted
    # zero forcing: no user hears another's stream (water-filling may leave a weak user without power)
    assert np.all(leaked <= 1e-6 * wanted.max(-1, keepdims=True)) and np.all(wanted.max(-1) > 0)
    power = np.square(np.abs(solution["F"])).sum((1, 2)) / float(channels["pt_w"])
    np.testing.assert_allclose(power, 1.0, rtol=1e-5)  # water-filling spends all of P_t
    assert _summary_value(result.output, "max_power_over_pt") == pytest.approx(power.max(), rel=1e-3)


def test_random_phases_are_unit_modulus_and_the_summary_says_so(tmp_path):
    result = invoke("evaluate", "method=random", *SMALL, f"output_dir={tmp_path / 'r'}")
    assert result.exit_code == 0, result.output
    solution = np.load(tmp_path / "r" / "solution.npz")
    thetas = [solution[k] for k in solution.files if k.startswith("theta")]
    assert len(thetas) == 2  # the default chain's two RISs
    error = max(float(np.abs(np.abs(theta) - 1).max()) for theta in thetas)
    assert error < 1e-6
    assert _summary_value(result.output, "max_modulus_error") <= 1e-6


def test_help_lists_the_groups_and_options():
    for job in ("evaluate", "generate"):
        result = invoke(job, "--help")
        assert result.exit_code == 0
        for text in (
            "method",
            "ao | ddpg | ddpg_hybrid | es | manifold | random | unfolded | zf",
            "fig2 | fig3",
            "los | multiray | rayleigh",
            "paper | quick",
        ):
            assert text in result.output, (job, text)


@pytest.mark.parametrize(
    "args, message",
    [
        (["evaluate", "method=ddpgx"], "method=ddpgx: unknown method"),
        (["evaluate", "method=ao", "hop=2", *SMALL], "single-hop, got hop=2; use method=manifold"),
        (["evaluate", "csi_error=-1"], "csi_error: expected"),
        (["evaluate", "ris.phase_bits=0"], "ris.phase_bits: expected"),
        (["evaluate", "colour=blue"], "colour: unknown config key"),
        (["evaluate", "users=9", "antennas=8", "system.scheduling=none"], "zero forcing needs K <= M"),
        (["evaluate", "hop=65"], "hop: expected at most"),
        (["evaluate", "distance=0"], "distance: expected a finite number > 0 (BS to users in m), got 0.0"),
        (["evaluate", "pt=-2"], "pt: expected a finite number > 0 (transmit power in W), got -2.0"),
        (["evaluate", "system.bandwidth_hz=0"], "bandwidth_hz"),
        (["evaluate", "system.frequency_hz=0"], "frequency_hz"),
        (["evaluate", "channels=/no/such/file.npz"], "no such file"),
        (["generate", "profile.realizations=0"], "profile.realizations"),
        (["evaluate", "system.name=???"], "system.name: no value (every option file of system sets it"),
        (["train", "method=ddpg", "method.steps_per_episode=???"], "method.steps_per_episode: no value"),
        (["evaluate", "channels=a.npz", "channel_file=b.npz"], "channels: the former name of channel_file"),
        (["config", "colour=blue"], "colour: unknown config key"),
        (
            ["evaluate", "speed_m_s=-1"],
            "speed_m_s: expected a finite number in [0, 300] (m/s, a few hundred at most: walking to vehicles and "
            "high-speed trains, about 100 m/s), got -1.0",
        ),
        (["evaluate", "speed_m_s=1", "motion.interval_ms=0"], "motion.interval_ms: expected a finite number > 0"),
        (["evaluate", "speed_m_s=1", "latency_ms=6"], "latency_ms: expected a latency shorter than the sequence"),
        (["evaluate", "latency_ms=1"], "latency_ms: expected null unless speed_m_s is set"),
        (["evaluate", "speed_m_s=1", "motion.warm_start=true"], "motion.warm_start: expected false for method=zf"),
        (  # 10^10 frames: refused before a step is drawn, with the size and the longest duration that fits
            ["generate", "speed_m_s=1", "motion.duration_ms=1e9"],
            "motion.duration_ms=1e+09: the moving sequence would hold 10,000,000,001 steps of 0.1 ms",
        ),
        (
            ["evaluate", "method=manifold", "speed_m_s=1", "motion.duration_ms=0.2", *SMALL],
            "longer than the sequence (0.2 ms, motion.duration_ms), so no decision lands",
        ),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, args, message):
    out = tmp_path / "run"
    result = invoke(*args, f"output_dir={out}")
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0]
    assert "Traceback" not in result.output
    assert not out.exists() and not list(tmp_path.iterdir())


def test_broken_channel_file_writes_nothing(tmp_path):
    bad = tmp_path / "bad.npz"
    np.savez(bad, W=np.ones((2, 2, 2)))  # real, and no H or scalars
    result = invoke("evaluate", f"channels={bad}", f"output_dir={tmp_path / 'run'}")
    assert result.exit_code == 2 and "expected a complex array" in result.output
    assert not (tmp_path / "run").exists()


def test_entry_point_unknown_job_and_option_are_one_line(tmp_path):
    for args, text in ((["frobnicate"], "No such command"), (["evaluate", "--bogus"], "No such option")):
        proc = subprocess.run(
            [sys.executable, "-m", "ristool", *args], capture_output=True, text=True, cwd=tmp_path, check=False
        )
        assert proc.returncode == 2
        assert proc.stderr.strip().count("\n") == 0 and text in proc.stderr and "Traceback" not in proc.stderr


def test_entry_point_runs_from_any_directory(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "ristool", "evaluate", *SMALL, f"output_dir={tmp_path / 'x'}"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "x" / "metrics.csv").is_file()


def test_output_dir_naming_a_file_is_refused_and_the_file_kept(tmp_path):
    taken = tmp_path / "notes.txt"
    taken.write_text("mine\n")
    result = invoke("evaluate", "method=zf", *SMALL, f"output_dir={taken}")
    assert result.exit_code == 2 and "output_dir: expected a folder or a path not there yet" in result.output
    assert taken.read_text() == "mine\n" and sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_config_prints_the_resolved_config_and_runs_nothing(tmp_path):
    result = invoke("config", "system=fig3", "method=manifold", "method.restarts=3", f"output_dir={tmp_path / 'x'}")
    assert result.exit_code == 0, result.output
    shown = yaml.safe_load(result.output)
    assert (shown["users"], shown["elements"], shown["pt"]) == (4, 64, 5.0)  # the paper's Fig. 3 setting
    assert shown["system"]["users"] == 4 and shown["system"]["name"] == "fig3"
    assert shown["method"] == {**shown["method"], "name": "manifold", "restarts": 3, "max_iterations": 200}
    assert not (tmp_path / "x").exists()
