"""Classical back ends: AO against its SDR bound, manifold against AO and random, monotone objectives, discrete
phases against the known quantisation loss, imperfect CSI."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from conftest import random_channels

from ristool.channels.channel_set import Channels
from ristool.config.compose import load_config
from ristool.errors import RistoolError
from ristool.methods import get_method
from ristool.methods.phase_quantization import apply_phase_bits, plain_quantization_power_factor, quantize
from ristool.system_model import effective_channel, sum_rate, transmit_power


def solve(method: str, channels: Channels, seed: int = 0, overrides: tuple[str, ...] = ()):
    cfg = load_config([f"method={method}", *overrides]).method
    return get_method(method)(cfg, channels, torch.Generator().manual_seed(seed))


def rates(channels: Channels, solution) -> np.ndarray:
    h = effective_channel(channels.W, channels.H, channels.G, solution.thetas)
    return sum_rate(h, solution.F, channels.noise_w).numpy()


def thz_like(seed: int, R: int, K: int, M: int, elements: list[int], direct: float = 0.1) -> Channels:
    """Unit-variance CN channels with a weak direct link, noise set for a moderate SNR."""
    ch = random_channels(np.random.default_rng(seed), R, K, M, elements)
    ch.W = ch.W * direct
    ch.noise_w = 5.0
    return ch


@pytest.fixture(scope="module")
def single_user():
    return thz_like(0, R=12, K=1, M=4, elements=[16])


@pytest.fixture(scope="module")
def single_user_ao(single_user):
    return solve("ao", single_user)


def test_ao_single_user_reaches_its_sdr_bound(single_user, single_user_ao):
    achieved = rates(single_user, single_user_ao)
    bound = single_user_ao.extras["sdr_bound_bps_hz"]
    assert np.all(achieved <= bound * (1 + 1e-3))  # a relaxation bounds from above (up to SCS's tolerance)
    assert achieved.mean() >= 0.99 * bound.mean()


def test_manifold_equals_ao_for_one_user(single_user, single_user_ao):
    manifold = rates(single_user, solve("manifold", single_user))
    ao = rates(single_user, single_user_ao)
    assert manifold.mean() == pytest.approx(ao.mean(), rel=0.01)


@pytest.mark.parametrize("phase_step", ["tangent", "aligned"])
@pytest.mark.parametrize("elements", [[12], [8, 10], [6, 8, 6]])
def test_manifold_objective_never_decreases(elements, phase_step):
    ch = thz_like(1, R=6, K=3, M=4, elements=elements)
    solution = solve("manifold", ch, overrides=("method.max_iterations=60", f"method.phase_step={phase_step}"))
    history = solution.history.numpy()
    assert history.shape[1] > 2
    assert np.all(np.diff(history, axis=1) >= -1e-9 * np.abs(history[:, :-1]))


def test_ao_objective_never_decreases():
    ch = thz_like(2, R=4, K=3, M=4, elements=[12])
    history = solve("ao", ch).history.numpy()
    assert np.all(np.diff(history, axis=1) >= -1e-9)


@pytest.fixture(scope="module")
def multi_user():
    return thz_like(3, R=8, K=3, M=4, elements=[16])


@pytest.fixture(scope="module")
def multi_user_solution(multi_user):
    """Each method's solution on `multi_user` (seed 0), solved once for the tests that read it (AO takes ~20 s)."""
    solved: dict[str, object] = {}

    def get(method: str):
        if method not in solved:
            solved[method] = solve(method, multi_user)
        return solved[method]

    return get


@pytest.mark.parametrize("method", ["zf", "random", "ao", "manifold"])
def test_every_method_meets_unit_modulus_and_power(multi_user, multi_user_solution, method):
    solution = multi_user_solution(method)
    assert solution.F.shape == (8, 4, 3)
    assert float(transmit_power(solution.F).max()) <= multi_user.pt_w * (1 + 1e-9)
    for theta in solution.thetas:
        np.testing.assert_allclose(theta.abs().numpy(), 1.0, atol=1e-12)
    assert np.all(np.isfinite(rates(multi_user, solution)))


def test_manifold_beats_random_by_a_margin_and_ao_on_average(multi_user, multi_user_solution):
    manifold, random, ao = (rates(multi_user, multi_user_solution(m)) for m in ("manifold", "random", "ao"))
    assert manifold.mean() >= 1.2 * random.mean()  # manifold keeps its random start, so >= alone proves nothing
    assert manifold.mean() >= ao.mean() * (1 - 1e-3)
    assert ao.mean() > random.mean()


def _grid_optimum(ch: Channels, levels: int) -> np.ndarray:
    """Exhaustive search, in numpy and apart from ristool's maths: for one user with MRT at full power the sum
    rate is log2(1 + P_t ||h(theta)||^2 / sigma^2), h = w + g_I^T Phi_I H_I ... Phi_1 H_1; the best of every
    theta on a grid of `levels` phases per element, [R]. A feasible subset, so a lower bound on the optimum."""
    grid = np.exp(2j * np.pi * np.arange(levels) / levels)
    sizes = [h.shape[1] for h in ch.H]
    combos = np.stack(np.meshgrid(*([grid] * sum(sizes)), indexing="ij"), -1).reshape(-1, sum(sizes))  # [C, sum N]
    best = []
    for r in range(ch.W.shape[0]):
        cascade = None
        offset = 0
        for H, n in zip(ch.H, sizes, strict=True):
            theta = combos[:, offset : offset + n, None]  # [C, n, 1]
            H = H[r].numpy()
            cascade = theta * (H if cascade is None else H @ cascade)  # [C, n, M]
            offset += n
        h = ch.W[r, 0].numpy() + np.einsum("n,cnm->cm", ch.G[-1][r, 0].numpy(), cascade)
        gain = np.square(np.abs(h)).sum(-1).max()
        best.append(np.log2(1 + ch.pt_w * gain / ch.noise_w))
    return np.asarray(best)


@pytest.mark.parametrize(("elements", "levels"), [([3], 24), ([2, 2], 16)])
def test_manifold_reaches_an_exhaustive_search_on_a_tiny_system(elements, levels):
    """Against an independent yardstick: continuous phases must do at least as well as the best grid point.
    The solution's rate is recomputed in numpy from its F and thetas."""
    ch = random_channels(np.random.default_rng(11), 3, 1, 2, elements, g_present=[False] * (len(elements) - 1) + [True])
    ch.W = ch.W * 0.3
    solution = solve("manifold", ch)
    h = ch.W.numpy()[:, 0].copy()
    cascade = None
    for H, theta in zip(ch.H, solution.thetas, strict=True):
        cascade = theta.numpy()[:, :, None] * (H.numpy() if cascade is None else H.numpy() @ cascade)
    h = h + np.einsum("rn,rnm->rm", ch.G[-1].numpy()[:, 0], cascade)
    achieved = np.log2(1 + np.abs(np.einsum("rm,rm->r", h, solution.F.numpy()[:, :, 0])) ** 2 / ch.noise_w)
    optimum = _grid_optimum(ch, levels)
    # one hop: at least the grid's best; two hops: a local optimum within 0.2 % of it on two of the three draws
    # (manifold is a local method), so the stated margin is 0.5 %
    assert np.all(achieved >= 0.995 * optimum)
    assert achieved.mean() >= 0.998 * optimum.mean()
    upper = np.log2(1 + ch.pt_w * _triangle_bound(ch) ** 2 / ch.noise_w)
    assert np.all(achieved <= upper + 1e-9)


def _triangle_bound(ch: Channels) -> np.ndarray:
    """||h|| <= ||w|| + sum over cascade paths of |coefficient| ||row||: an upper bound for any phases, [R]."""
    W, G = ch.W.numpy()[:, 0], ch.G[-1].numpy()[:, 0]
    amplitude = None
    for H in ch.H:
        H = np.abs(H.numpy())
        amplitude = H if amplitude is None else H @ amplitude  # [R, n, M]: entrywise bound of the cascade
    return np.linalg.norm(W, axis=-1) + np.linalg.norm(np.einsum("rn,rnm->rm", np.abs(G), amplitude), axis=-1)


def test_more_manifold_restarts_find_better_points_on_average():
    """One restart (the spectral start) against three (spectral, method=random's phases, one more random draw),
    the best of them kept. Not nested to the last bit: the restarts run as one batch, and a batch of another size
    can round differently, so a single realization may land on another local optimum."""
    ch = thz_like(3, R=8, K=3, M=4, elements=[16])
    one = rates(ch, solve("manifold", ch, overrides=("method.restarts=1",)))
    three = rates(ch, solve("manifold", ch, overrides=("method.restarts=3",)))
    assert three.mean() > one.mean()
    assert np.all(three >= 0.98 * one)


def test_manifold_serves_per_user_hop_masks():
    ch = thz_like(4, R=4, K=3, M=4, elements=[8, 8, 8])
    hops = [1, 2, 3]
    for i, G_i in enumerate(ch.G, start=1):
        ch.G[i - 1] = G_i * torch.tensor([h == i for h in hops], dtype=G_i.dtype)[None, :, None]
    manifold = rates(ch, solve("manifold", ch))
    assert np.all(manifold >= rates(ch, solve("random", ch)) - 1e-9)


def test_the_aligned_phase_step_reaches_the_tangent_steps_optimum(multi_user, multi_user_solution):
    """Another step rule to the same stationary points: within 1 % of the default's rate on every draw, at least as
    high on average less 0.2 % (each a local method), and its phases on the unit circle."""
    tangent = rates(multi_user, multi_user_solution("manifold"))
    solution = solve("manifold", multi_user, overrides=("method.phase_step=aligned", "method.phase_steps=1"))
    aligned = rates(multi_user, solution)
    assert np.all(aligned >= 0.99 * tangent)
    assert aligned.mean() >= 0.998 * tangent.mean()
    for theta in solution.thetas:
        np.testing.assert_allclose(theta.abs().numpy(), 1.0, atol=1e-6)


def test_ao_refuses_a_surface_too_large_for_its_sdr():
    big = thz_like(5, R=1, K=2, M=2, elements=[257])
    with pytest.raises(RistoolError, match=r"elements=257 \(at most 256\); use method=manifold"):
        solve("ao", big)


def test_ao_refuses_a_chain(multi_user):
    chain = thz_like(5, R=2, K=2, M=4, elements=[8, 8])
    with pytest.raises(RistoolError, match="single-hop, got hop=2; use method=manifold"):
        solve("ao", chain)


def test_plain_quantisation_loss_matches_the_asymptotic_factor():
    """Co-phased elements of random amplitude: quantising b bits keeps (2^b / pi sin(pi / 2^b))^2 of the power."""
    rng = np.random.default_rng(6)
    amplitude = np.abs(rng.standard_normal((64, 4096)) + 1j * rng.standard_normal((64, 4096)))
    channel_phase = rng.uniform(0, 2 * np.pi, amplitude.shape)
    optimal = torch.as_tensor(np.exp(-1j * channel_phase))  # co-phasing: theta_n = exp(-j arg a_n)
    a = amplitude * np.exp(1j * channel_phase)
    ideal = np.abs((a * optimal.numpy()).sum(-1)) ** 2
    for bits, factor in [(1, 0.405), (2, 0.81), (3, 0.95)]:
        assert plain_quantization_power_factor(bits) == pytest.approx(factor, abs=0.005)
        kept = np.abs((a * quantize(optimal, bits).numpy()).sum(-1)) ** 2 / ideal
        assert kept.mean() == pytest.approx(plain_quantization_power_factor(bits), abs=0.01)


def test_quantised_manifold_solution_follows_the_factor_for_one_user():
    """The pipeline on a single-antenna, single-user link without direct path, N = 512."""
    rng = np.random.default_rng(7)
    ch = random_channels(rng, R=16, K=1, M=1, elements=[512])
    ch.W = ch.W * 0
    ch.noise_w = 1e3  # low SNR: the rate is proportional to the received power
    solution = solve("manifold", ch)
    h = effective_channel(ch.W, ch.H, ch.G, solution.thetas)
    before = (h.abs().square().sum((-2, -1))).numpy()
    for bits in (1, 2, 3):
        quantised = apply_phase_bits(solution, ch, bits, search=False, sweeps=1)
        hq = effective_channel(ch.W, ch.H, ch.G, quantised.thetas)
        after = hq.abs().square().sum((-2, -1)).numpy()
        assert (after / before).mean() == pytest.approx(plain_quantization_power_factor(bits), abs=0.04)
        levels = np.angle(quantised.thetas[0].numpy()) / (2 * np.pi / 2**bits)
        np.testing.assert_allclose(levels, np.round(levels), atol=1e-6)


def test_local_search_never_lowers_the_rate(multi_user, multi_user_solution):
    solution = multi_user_solution("manifold")
    plain = rates(multi_user, apply_phase_bits(solution, multi_user, 1, search=False, sweeps=1))
    searched = rates(multi_user, apply_phase_bits(solution, multi_user, 1, search=True, sweeps=2))
    assert np.all(searched >= plain - 1e-9) and searched.mean() > plain.mean()


def test_a_fraction_of_a_yardstick_that_is_zero_or_unmeasured_is_nan():
    from ristool.methods.base import fraction_of

    assert fraction_of(3.0, 4.0) == 0.75
    assert all(math.isnan(fraction_of(3.0, y)) for y in (0.0, -1.0, math.nan))
