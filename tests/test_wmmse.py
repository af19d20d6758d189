"""The WMMSE step (beamforming/wmmse.py) never lowers the sum rate and keeps the power budget, also where
water-filling switches users off or the start has columns without power (A rank-deficient, mu = 0)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import random_channels

from ristool.beamforming.precoding import zf_precoder
from ristool.beamforming.wmmse import wmmse_step
from ristool.channels.channel_set import Channels
from ristool.channels.draw import draw_channels
from ristool.config.compose import load_config
from ristool.system_model import effective_channel, sum_rate, transmit_power


def _fig2_at_unit_phases(hop: int, distance_m: float) -> tuple[torch.Tensor, float, float]:
    cfg = load_config([f"hop={hop}", f"distance={distance_m}", "seed=0", "profile.realizations=32"])
    channels = Channels.from_set(draw_channels(cfg), torch.device("cpu"), torch.complex64)
    ones = [torch.ones(h.shape[:2], dtype=h.dtype) for h in channels.H]
    return effective_channel(channels.W, channels.H, channels.G, ones), channels.pt_w, channels.noise_w


@pytest.mark.parametrize(("hop", "distance_m"), [(1, 2.0), (2, 4.0), (2, 6.0)])
def test_a_step_from_waterfilling_never_lowers_the_rate(hop, distance_m):
    h, pt_w, noise_w = _fig2_at_unit_phases(hop, distance_m)
    F = zf_precoder(h, pt_w, noise_w)
    switched_off = (F.abs().square().sum(-2) == 0).any(-1)
    assert bool(switched_off.any()), "the case needs draws where water-filling leaves a user without power"
    before = sum_rate(h.to(torch.complex128), F.to(torch.complex128), noise_w)
    F_new = wmmse_step(h, F, pt_w, noise_w)
    after = sum_rate(h.to(torch.complex128), F_new.to(torch.complex128), noise_w)
    assert bool((after >= before * (1 - 1e-4)).all()), (before - after).max()
    assert bool((transmit_power(F_new) <= pt_w * (1 + 1e-4)).all())


def test_a_step_from_columns_without_power_never_lowers_the_rate():
    rng = np.random.default_rng(3)
    channels = random_channels(rng, 16, 4, 6, [8])
    h = effective_channel(channels.W, channels.H, channels.G, [torch.ones((16, 8), dtype=torch.complex128)])
    F = zf_precoder(h, channels.pt_w, channels.noise_w, "equal")
    mask = torch.ones(4, dtype=F.dtype)
    mask[[1, 3]] = 0  # two users without power: A sees only the other two
    F = F * mask * np.sqrt(2.0)
    before = sum_rate(h, F, channels.noise_w)
    F_new = wmmse_step(h, F, channels.pt_w, channels.noise_w)
    after = sum_rate(h, F_new, channels.noise_w)
    assert bool((after >= before * (1 - 1e-9)).all()), (before - after).max()
    assert bool((after > 0).all())
    assert bool((transmit_power(F_new) <= channels.pt_w * (1 + 1e-9)).all())


@pytest.mark.parametrize("spread", [1e-2, 1e-5])
def test_the_multiplier_solves_the_power_budget_on_ill_conditioned_channels(spread):
    """F = (A + mu I)^-1 B with mu the root of tr(F F^H) = P_t, the root found by scipy's brentq on direct solves
    (no eigendecomposition), on channels whose singular values span `spread` to 1 (A's eigenvalues: spread^2)."""
    from scipy.optimize import brentq

    rng = np.random.default_rng(11)
    R, K, M, pt_w, noise_w = 16, 6, 6, 1.0, 1e-3

    def unitary(n: int) -> np.ndarray:
        q, _ = np.linalg.qr(rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n)))
        return q

    h = np.stack([unitary(K) @ np.diag(np.logspace(np.log10(spread), 0, K)) @ unitary(M) for _ in range(R)])
    F = rng.normal(size=(R, M, K)) + 1j * rng.normal(size=(R, M, K))
    F *= np.sqrt(pt_w / (abs(F) ** 2).sum((-2, -1)))[:, None, None]
    got = wmmse_step(torch.as_tensor(h), torch.as_tensor(F), pt_w, noise_w).numpy()
    binding = 0
    for r in range(R):
        gains = h[r] @ F[r]  # [K, K]: h_k f_j
        total = (abs(gains) ** 2).sum(-1) + noise_w
        signal = np.diag(gains)
        u = signal.conj() / total
        w = total / (total - abs(signal) ** 2)
        A = (h[r].conj().T * (w * abs(u) ** 2)) @ h[r]
        B = h[r].conj().T * (w * u.conj())

        def excess(mu: float, A: np.ndarray = A, B: np.ndarray = B) -> float:
            return float((abs(np.linalg.solve(A + mu * np.eye(M), B)) ** 2).sum() - pt_w)

        mu = brentq(excess, 0.0, 1e6, xtol=1e-14, rtol=1e-14) if excess(0.0) > 0 else 0.0
        binding += mu > 0
        expected = np.linalg.solve(A + mu * np.eye(M), B)
        np.testing.assert_allclose(got[r], expected, rtol=1e-6, atol=1e-9 * abs(expected).max())
    assert binding == R  # every draw exercises the multiplier
