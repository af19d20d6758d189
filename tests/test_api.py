"""The Python API: the README's example runs as written, a user's (F, theta) is scored as the formula says (checked
here with numpy, independently of ristool's code), infeasible solutions and wrong shapes are named, and keyword
arguments are the CLI's overrides."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import ristool.api as rt
from ristool.errors import RistoolError

README = Path(__file__).resolve().parents[1] / "README.md"
SMALL = ["antennas=4", "users=2", "elements=8", "hop=2", "profile.realizations=3", "device=cpu"]


def test_the_readme_example_runs(tmp_path, monkeypatch, capsys):
    block = re.search(r"<!-- example: the Python API.*?```python\n(.*?)```", README.read_text(), re.S)
    assert block is not None, "README.md lost its Python example"
    monkeypatch.chdir(tmp_path)
    exec(compile(block.group(1), "README.md", "exec"), {})
    ratio = float(capsys.readouterr().out.split(":")[-1])
    assert 0 < ratio < 1.0  # theta = 1 with ZF is below the optimiser on the same draws
    assert (tmp_path / "runs" / "manifold" / "metrics.csv").is_file()


def numpy_sum_rates(channels, F, thetas):
    """sum_k log2(1 + |h_k f_k|^2 / (sum_(j != k) |h_k f_j|^2 + sigma^2)), h = W + sum_i G_i diag(theta_i) T_i."""
    rates = []
    for r in range(channels.realizations):
        cascade = np.eye(channels.antennas, dtype=complex)
        h = channels.W[r].astype(complex)
        for i, (H, G) in enumerate(zip(channels.H, channels.G, strict=True)):
            cascade = np.diag(thetas[i][r]) @ H[r] @ cascade
            if G is not None:
                h = h + G[r] @ cascade
        gains = np.abs(h @ F[r]) ** 2  # [K, K]: |h_k f_j|^2
        signal = np.diag(gains)
        sinr = signal / (gains.sum(1) - signal + channels.noise_w)
        rates.append(np.log2(1 + sinr).sum())
    return np.asarray(rates)


def test_a_users_solution_is_scored_by_the_formula():
    channels = rt.draw(*SMALL)
    rng = np.random.default_rng(0)
    R, M, K = channels.realizations, channels.antennas, channels.users
    F = rng.standard_normal((R, M, K)) + 1j * rng.standard_normal((R, M, K))
    F *= np.sqrt(channels.pt_w) / np.linalg.norm(F, axis=(1, 2), keepdims=True)
    thetas = [np.exp(2j * np.pi * rng.random((R, n))) for n in channels.elements]
    scored = rt.score(channels, F, thetas, precision="complex128")
    np.testing.assert_allclose(scored.sum_rate_bps_hz, numpy_sum_rates(channels, F, thetas), rtol=1e-9)
    np.testing.assert_allclose(scored.power_over_pt, 1.0, rtol=1e-9)
    assert scored.feasible.all() and (scored.modulus_error < 1e-12).all()
    louder = rt.score(channels, 2 * F, thetas)
    assert not louder.feasible.any() and np.allclose(louder.power_over_pt, 4.0, rtol=1e-5)
    off_circle = rt.score(channels, F, [0.5 * t for t in thetas])
    assert not off_circle.feasible.any() and np.allclose(off_circle.modulus_error, 0.5, rtol=1e-6)


def test_a_solution_of_the_wrong_shape_is_named():
    channels = rt.draw(*SMALL)
    F = np.zeros((channels.realizations, channels.antennas, channels.users), dtype=complex)
    with pytest.raises(RistoolError, match=r"score: F has shape \(3, 2, 4\); expected \[R, M, K\] = \[3, 4, 2\]"):
        rt.score(channels, F.transpose(0, 2, 1), [])
    with pytest.raises(RistoolError, match="score: thetas have shapes"):
        rt.score(channels, F, [np.ones((3, 8))])


def test_keyword_arguments_are_the_clis_overrides(tmp_path):
    assert rt.overrides("method=zf", pt=[5, 20], profile__realizations=4, channel_file=None, resume=True) == [
        "method=zf",
        "pt=5,20",
        "profile.realizations=4",
        "channel_file=null",
        "resume=true",
    ]
    cfg = rt.config("method=manifold", **{"method.restarts": 3}, distance=7.5)
    assert (cfg.method.restarts, cfg.scenario.distance_m) == (3, 7.5)
    with pytest.raises(RistoolError, match="pt: expected a finite number > 0"):
        rt.config(pt=-1)
    run = rt.evaluate("method=zf", *SMALL, output_dir=tmp_path / "zf")
    assert run.run_dir == tmp_path / "zf" and len(run.metrics) == 3 and run.solution.F.shape == (3, 4, 2)
    saved = rt.save_channels(rt.draw(*SMALL), tmp_path / "ch.npz")
    again = rt.evaluate("method=zf", *SMALL, channel_file=saved, output_dir=tmp_path / "again")
    np.testing.assert_array_equal(again.metrics.sum_rate_bps_hz, run.metrics.sum_rate_bps_hz)


def test_an_evaluation_in_chunks_scores_every_realization_of_the_chunked_draw(tmp_path):
    """Chunks of 1 and of 2 realizations: the same draws (each realization its own stream), so the same ZF rows
    and F, numbered 0..R-1, realization 3's F that of its stream's draw alone; a learner's reference column is
    filled chunk by chunk."""
    import torch

    from ristool.channels.channel_set import Channels
    from ristool.channels.draw import draw_channels, realization_bytes
    from ristool.methods import get_method
    from ristool.system_model import DTYPES

    small = ["system=fig3", "antennas=4", "users=2", "elements=8", "hop=2", "profile.realizations=5"]
    cfg = rt.config("method=zf", *small)
    one = realization_bytes(cfg) / 2**20
    runs = [
        rt.evaluate("method=zf", *small, f"profile.chunk_mb={mb}", output_dir=tmp_path / f"zf{i}")
        for i, mb in enumerate((one, 2.5 * one))
    ]
    assert list(runs[0].metrics.realization) == [0, 1, 2, 3, 4]
    np.testing.assert_array_equal(runs[0].metrics.sum_rate_bps_hz, runs[1].metrics.sum_rate_bps_hz)
    torch.testing.assert_close(runs[0].solution.F, runs[1].solution.F, rtol=0, atol=0)
    alone = draw_channels(cfg, 1, first=3)
    third = Channels.from_set(alone, torch.device("cpu"), DTYPES[cfg.precision.value])
    F = get_method("zf")(cfg.method, third, torch.Generator().manual_seed(0)).F
    torch.testing.assert_close(runs[0].solution.F[3:4], F, rtol=0, atol=0)
    es = rt.evaluate(
        "method=es", *small, "method.evaluations=200", f"profile.chunk_mb={2.5 * one}", output_dir=tmp_path / "es"
    )
    assert es.metrics.reference_bps_hz.notna().all() and len(es.metrics) == 5
    assert 0 < es.summary["sum_rate_over_reference"] <= 1.01
    assert np.load(tmp_path / "es" / "solution.npz")["theta2"].shape == (5, 8)
