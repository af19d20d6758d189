"""More users than antennas: round-robin slots of at most M users, each served with the full power."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from ristool.cli import app
from ristool.user_slots import user_slots

runner = CliRunner()


def test_slots_deal_every_user_once_and_at_most_m_per_slot():
    slots = user_slots(32, 8, "round_robin")
    assert len(slots) == 4 and all(len(s) <= 8 for s in slots)
    assert sorted(torch.cat(slots).tolist()) == list(range(32))
    assert [s.tolist() for s in user_slots(5, 2, "round_robin")] == [[0, 3], [1, 4], [2]]
    assert len(user_slots(8, 8, "round_robin")) == 1 and len(user_slots(32, 8, "none")) == 1


@pytest.mark.parametrize("method", ["zf", "manifold"])
def test_scheduled_evaluation_time_shares_the_slots(tmp_path, method):
    base = ["antennas=4", "users=10", "elements=8", "hop=1", "profile.realizations=3", f"method={method}"]
    assert runner.invoke(app, ["generate", *base, f"output_dir={tmp_path / 'gen'}"]).exit_code == 0
    channels = dict(np.load(tmp_path / "gen" / "channels.npz"))
    out = tmp_path / "run"
    result = runner.invoke(app, ["evaluate", *base, f"output_dir={out}"])
    assert result.exit_code == 0, result.output
    solution = np.load(out / "solution.npz")
    assert sorted(np.bincount(solution["slot"])) == [3, 3, 4]
    assert solution["slot"].tolist() == [u % 3 for u in range(10)]
    F = solution["F"]
    for s in range(3):  # every slot within the power budget, and every RIS element unit modulus
        power = np.einsum("rmk,rmk->r", F[:, :, solution["slot"] == s], F[:, :, solution["slot"] == s].conj()).real
        assert (power <= channels["pt_w"] * (1 + 1e-4)).all()
    if method == "manifold":
        assert solution["theta1"].shape == (3, 3, 8)
        np.testing.assert_allclose(np.abs(solution["theta1"]), 1, atol=1e-5)
    else:  # the time-shared sum of the slots' own ZF sum rates, recomputed in numpy
        W = channels["W"].astype(np.complex128)
        pt_w, noise_w = float(channels["pt_w"]), float(channels["noise_w"])
        expected = np.zeros(3)
        for slot in ([0, 3, 6, 9], [1, 4, 7], [2, 5, 8]):  # round robin: user u in slot u mod ceil(K / M)
            for r in range(3):
                h = W[r, slot]  # [K_s, M]
                gains = 1.0 / np.real(np.diag(np.linalg.inv(h @ h.conj().T)))
                powers = _waterfilling(gains, pt_w, noise_w)
                expected[r] += np.log2(1 + powers * gains / noise_w).sum() / 3
        np.testing.assert_allclose(solution["sum_rate_bps_hz"], expected, rtol=1e-4)


def _waterfilling(gains: np.ndarray, pt_w: float, noise_w: float) -> np.ndarray:
    """p_k = max(mu - sigma^2 / g_k, 0) with sum p_k = P_t, the water level mu found by bisection."""
    floors = noise_w / gains
    low, high = 0.0, floors.max() + pt_w
    for _ in range(200):
        mu = 0.5 * (low + high)
        low, high = (mu, high) if np.maximum(mu - floors, 0).sum() < pt_w else (low, mu)
    return np.maximum(0.5 * (low + high) - floors, 0)
