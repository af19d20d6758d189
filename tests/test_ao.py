"""`method=ao` for several users: its closed-form steps, its monotone trace, its constraints, its quality against
a yardstick written here (independent of the code under test), and its trace in the run folder."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import torch
from conftest import random_channels

from ristool.beamforming.precoding import rzf_precoder, waterfilling
from ristool.beamforming.spectral import homogenised_quadratic, principal_homogenised_vector, total_gain_quadratic
from ristool.channels.channel_set import Channels
from ristool.config.compose import load_config
from ristool.jobs.evaluate import evaluate
from ristool.methods import get_method
from ristool.methods.ao import elementwise_phases, weighted_mse_quadratic
from ristool.system_model import affine_channel, effective_channel, sum_rate, transmit_power


def solve_ao(channels: Channels, seed: int = 0, overrides: tuple[str, ...] = ()):
    cfg = load_config(["method=ao", *overrides]).method
    return get_method("ao")(cfg, channels, torch.Generator().manual_seed(seed))


def rates(channels: Channels, solution) -> np.ndarray:
    h = effective_channel(channels.W, channels.H, channels.G, solution.thetas)
    return sum_rate(h, solution.F, channels.noise_w).numpy()


def high_snr(seed: int, R: int, K: int, M: int, N: int) -> Channels:
    """Unit-variance CN channels, direct link 0.3 of one cascaded element, P_t = sigma^2 = 1 W: the regime where
    the phases must trade users' gains against interference (AO used to stall here)."""
    ch = random_channels(np.random.default_rng(seed), R, K, M, [N])
    ch.W = 0.3 * ch.W
    ch.noise_w = 1.0
    return ch


@pytest.fixture(scope="module")
def case():
    return high_snr(11, R=3, K=3, M=4, N=12)


@pytest.fixture(scope="module")
def solution(case):
    return solve_ao(case)


def zf_sum_rate(h: torch.Tensor, pt_w: float, noise_w: float) -> torch.Tensor:
    """[...] sum rate of ZF with water-filling on h [..., K, M]: g_k = 1 / [(h h^H)^-1]_kk."""
    inverse = torch.linalg.inv(h @ h.mH)
    gains = 1.0 / torch.diagonal(inverse, dim1=-2, dim2=-1).real
    powers = waterfilling(gains.reshape(-1, gains.shape[-1]), pt_w, noise_w).reshape(gains.shape)
    return torch.log2(1.0 + powers * gains / noise_w).sum(-1)


def yardstick(ch: Channels, starts: int = 12, sweeps: int = 20, grid: int = 32) -> np.ndarray:
    """[R] best over `starts` random starts of element-wise grid ascent on theta -> ZF water-filling sum rate."""
    R = ch.W.shape[0]
    g = torch.Generator().manual_seed(2024)
    G = ch.G[0]
    assert G is not None
    c, D, U = (x.repeat_interleave(starts, 0) for x in (ch.W, G, ch.H[0]))
    theta = torch.exp(2j * torch.pi * torch.rand(c.shape[0], U.shape[1], generator=g, dtype=torch.float64))
    phases = torch.exp(2j * torch.pi * torch.arange(grid, dtype=torch.float64) / grid)
    h = c + (D * theta[:, None, :]) @ U
    rows = torch.arange(c.shape[0])
    for _ in range(sweeps):
        for n in range(U.shape[1]):
            step = (phases[None, :] - theta[:, n, None])[..., None, None]  # [B, L, 1, 1]
            trial = h[:, None] + step * (D[:, None, :, n, None] * U[:, None, None, n, :])
            best = zf_sum_rate(trial, ch.pt_w, ch.noise_w).argmax(-1)
            theta[:, n], h = phases[best], trial[rows, best]
    return zf_sum_rate(h, ch.pt_w, ch.noise_w).reshape(R, starts).amax(-1).numpy()


def test_ao_reaches_nine_tenths_of_an_independent_yardstick(case, solution):
    ao = rates(case, solution)
    best = yardstick(case)
    assert np.all(ao >= 0.9 * best), (ao, best)


def test_objective_never_decreases_and_ao_alternates(solution):
    history = solution.history.numpy()
    assert history.shape == (3, history.shape[1]) and history.shape[1] > 10
    assert np.all(np.diff(history, axis=1) >= -1e-9 * np.abs(history[:, :-1]))
    assert np.all(history[:, -1] > history[:, 0])  # the alternations climb from the SDR start


def test_unit_modulus_power_and_history_end(case, solution):
    assert solution.F.shape == (3, 4, 3)
    assert float(transmit_power(solution.F).max()) <= case.pt_w * (1 + 1e-9)
    np.testing.assert_allclose(solution.thetas[0].abs().numpy(), 1.0, atol=1e-12)
    np.testing.assert_allclose(solution.history[:, -1].numpy(), rates(case, solution), rtol=1e-10)


def test_same_seed_same_result(case, solution):
    again = solve_ao(case)
    np.testing.assert_array_equal(again.thetas[0].numpy(), solution.thetas[0].numpy())
    np.testing.assert_array_equal(again.F.numpy(), solution.F.numpy())


def test_weighted_mse_quadratic_matches_the_weighted_mse():
    """z^H Psi z + 2 Re(beta^H z) differs from sum_k w_k e_k(z) (u, w at the current h) by a constant."""
    ch = high_snr(5, R=1, K=3, M=4, N=6)
    rng = np.random.default_rng(0)
    c, D, U = ch.W[0], ch.G[0][0], ch.H[0][0]
    theta = torch.as_tensor(np.exp(2j * np.pi * rng.random(6)))
    h = c + (D * theta) @ U
    F = rzf_precoder(h[None], ch.pt_w, ch.noise_w)[0]
    Psi, beta = weighted_mse_quadratic(c, D, U, h, F, ch.noise_w)
    gains = h @ F
    total = gains.abs().square().sum(-1) + ch.noise_w
    u = torch.diagonal(gains).conj() / total
    w = 1.0 / (1.0 - torch.diagonal(gains).abs().square() / total)

    def weighted_mse(z: np.ndarray) -> float:
        g = (c + (D * torch.as_tensor(z)) @ U) @ F
        e = u.abs().square() * (g.abs().square().sum(-1) + ch.noise_w) - 2 * (u * torch.diagonal(g)).real + 1
        return float((w * e).sum())

    def quadratic(z: np.ndarray) -> float:
        x = torch.as_tensor(z)
        return float((x.conj() @ Psi @ x).real + 2 * (beta.conj() @ x).real)

    points = [np.exp(2j * np.pi * rng.random(6)) for _ in range(4)]
    offsets = [weighted_mse(z) - quadratic(z) for z in points]
    np.testing.assert_allclose(offsets, offsets[0], rtol=1e-9, atol=1e-9)


def test_elementwise_update_is_each_phase_exact_minimiser():
    rng = np.random.default_rng(1)
    A = rng.standard_normal((5, 5)) + 1j * rng.standard_normal((5, 5))
    Psi, beta = A.conj().T @ A, rng.standard_normal(5) + 1j * rng.standard_normal(5)
    z = np.exp(2j * np.pi * rng.random(5))

    def f(x: np.ndarray) -> float:
        return float((x.conj() @ Psi @ x).real + 2 * (beta.conj() @ x).real)

    def update(x: np.ndarray, sweeps: int) -> np.ndarray:
        return elementwise_phases(torch.as_tensor(Psi), torch.as_tensor(beta), torch.as_tensor(x), sweeps).numpy()

    values = [f(z)]
    for _ in range(5):
        z = update(z, sweeps=1)
        values.append(f(z))
    assert np.all(np.diff(values) <= 1e-12)
    z = update(z, sweeps=500)  # a fixed point: every phase is its own exact minimiser
    grid = np.exp(2j * np.pi * np.arange(720) / 720)
    for n in range(5):
        trials = np.repeat(z[None], grid.size, 0)
        trials[:, n] = grid
        assert min(f(t) for t in trials) >= f(z) - 1e-9


def test_total_gain_quadratic_and_its_homogenised_form_match_the_total_gain():
    """z^H Psi z + 2 Re(b^H z) + ||c||^2 = sum_k ||c_k + z^T Q_k||^2 (Q_k = diag(D_k) U), and v^H P v with
    v = [z; 1] is the same quadratic."""
    rng = np.random.default_rng(2)
    c = rng.standard_normal((3, 4)) + 1j * rng.standard_normal((3, 4))
    D = rng.standard_normal((3, 6)) + 1j * rng.standard_normal((3, 6))
    U = rng.standard_normal((6, 4)) + 1j * rng.standard_normal((6, 4))
    Psi, b = (x.numpy() for x in total_gain_quadratic(*map(torch.as_tensor, (c, D, U))))
    z = np.exp(2j * np.pi * rng.random(6))
    direct = sum(np.linalg.norm(c[k] + z @ (D[k][:, None] * U)) ** 2 for k in range(3))
    quadratic = (z.conj() @ Psi @ z).real + 2 * (b.conj() @ z).real
    assert quadratic + np.linalg.norm(c) ** 2 == pytest.approx(direct)
    v = np.append(z, 1.0)
    P = homogenised_quadratic(torch.as_tensor(Psi), torch.as_tensor(b)).numpy()
    assert (v.conj() @ P @ v).real == pytest.approx(quadratic)


@pytest.mark.parametrize(("K", "N", "M"), [(2, 40, 3), (1, 9, 2), (3, 5, 4)])
def test_the_principal_vector_of_the_homogenised_gain_is_the_dense_eigenvectors(K, N, M):
    """Found in the span of P's range (N + 1 > K M + 2) or by the dense eigh (the span is everything): the same
    vector, up to a unit factor, as numpy's eigh of the dense P, and its Rayleigh quotient P's largest eigenvalue."""
    rng = np.random.default_rng(K * 100 + N)
    c, D, U = (rng.standard_normal(s) + 1j * rng.standard_normal(s) for s in ((2, K, M), (2, K, N), (2, N, M)))
    v = principal_homogenised_vector(*map(torch.as_tensor, (c, D, U))).numpy()
    P = homogenised_quadratic(*total_gain_quadratic(*map(torch.as_tensor, (c, D, U)))).numpy()
    for r in range(2):
        eigenvalues, vectors = np.linalg.eigh(P[r])
        assert abs(np.vdot(vectors[:, -1], v[r])) == pytest.approx(1.0, abs=1e-9)
        assert np.vdot(v[r], P[r] @ v[r]).real == pytest.approx(eigenvalues[-1], rel=1e-9)


def test_affine_channel_is_the_single_hop_effective_channel(case):
    """h = c + (D ⊙ theta) U with c = W, D = G_1, U = H_1, one setting or a batch of S settings."""
    theta = torch.exp(
        2j * torch.pi * torch.rand(3, 12, generator=torch.Generator().manual_seed(3), dtype=torch.float64)
    )
    h = effective_channel(case.W, case.H, case.G, [theta])
    torch.testing.assert_close(affine_channel(case.W, case.G[0], case.H[0], theta), h, rtol=1e-12, atol=1e-12)
    one = affine_channel(case.W[0], case.G[0][0], case.H[0][0], theta)  # realization 0 at the 3 settings
    torch.testing.assert_close(one[0], h[0], rtol=1e-12, atol=1e-12)


def test_trace_reaches_the_run_folder(tmp_path, case):
    arrays = {"W": case.W.numpy(), "H1": case.H[0].numpy(), "G1": case.G[0].numpy()}
    np.savez(tmp_path / "channels.npz", pt_w=case.pt_w, noise_w=case.noise_w, bandwidth_hz=1e9, **arrays)
    overrides = [
        "method=ao",
        f"channels={tmp_path / 'channels.npz'}",
        f"output_dir={tmp_path / 'run'}",
        "method.max_iterations=5",
    ]
    evaluate(load_config(overrides), overrides)
    metrics = pd.read_csv(tmp_path / "run" / "metrics.csv")
    with np.load(tmp_path / "run" / "solution.npz") as data:
        history = data["history"]
    assert history.shape == (3, 6)
    np.testing.assert_allclose(history[:, -1], metrics["sum_rate_bps_hz"], rtol=1e-6)
    assert (metrics["iterations"] == 5).all() and (metrics["last_gain_bps_hz"] >= 0).all()
