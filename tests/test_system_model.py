"""The effective channel against explicit dense products; SINR, ZF and power invariants."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import cn, random_channels

from ristool.beamforming.precoding import rzf_precoder, waterfilling, zf_directions, zf_precoder
from ristool.methods.random import random_phases
from ristool.system_model import effective_channel, effective_channels_of_actions, sinr, sum_rate, transmit_power


def dense_effective_channel(ch, thetas) -> np.ndarray:
    """h_k = w_k + sum_i g_(k,i)^T Phi_i H_i ... Phi_1 H_1 with explicit diagonal matrices, one realization at a time."""
    R, K, M = ch.shape
    out = np.zeros((R, K, M), dtype=complex)
    for r in range(R):
        h = ch.W[r].numpy().copy()
        product = np.eye(M, dtype=complex)
        for H_i, G_i, theta in zip(ch.H, ch.G, thetas, strict=False):
            product = np.diag(theta[r].numpy()) @ H_i[r].numpy() @ product
            if G_i is not None:
                h = h + G_i[r].numpy() @ product
        out[r] = h
    return out


@pytest.mark.parametrize("elements", [[5], [5, 7], [5, 7, 3]])
def test_effective_channel_equals_dense_product(elements):
    rng = np.random.default_rng(1)
    ch = random_channels(rng, R=4, K=3, M=4, elements=elements)
    thetas = [torch.as_tensor(np.exp(1j * rng.uniform(0, 2 * np.pi, (4, n)))) for n in elements]
    fast = effective_channel(ch.W, ch.H, ch.G, thetas).numpy()
    np.testing.assert_allclose(fast, dense_effective_channel(ch, thetas), rtol=1e-12, atol=1e-12)


def test_effective_channel_with_per_user_hop_masks():
    """Users 0, 1, 2 receive after 1, 2 and 3 hops: only G_(I_k) has user k's row."""
    rng = np.random.default_rng(2)
    elements, hops = [4, 6, 5], [1, 2, 3]
    ch = random_channels(rng, R=3, K=3, M=4, elements=elements)
    for i, G_i in enumerate(ch.G, start=1):
        mask = torch.tensor([h == i for h in hops], dtype=G_i.dtype)
        ch.G[i - 1] = G_i * mask[None, :, None]
    thetas = [torch.as_tensor(np.exp(1j * rng.uniform(0, 2 * np.pi, (3, n)))) for n in elements]
    fast = effective_channel(ch.W, ch.H, ch.G, thetas).numpy()
    dense = dense_effective_channel(ch, thetas)
    np.testing.assert_allclose(fast, dense, rtol=1e-12, atol=1e-12)
    # user 0 (one hop) must not depend on RIS 2 and 3
    thetas_changed = [thetas[0], -thetas[1], 1j * thetas[2]]
    changed = effective_channel(ch.W, ch.H, ch.G, thetas_changed).numpy()
    np.testing.assert_allclose(changed[:, 0], fast[:, 0], atol=1e-12)
    assert not np.allclose(changed[:, 2], fast[:, 2])


def test_absent_g_and_no_phases_give_the_direct_channel():
    rng = np.random.default_rng(3)
    ch = random_channels(rng, R=2, K=2, M=3, elements=[4, 4], g_present=[False, False])
    thetas = random_phases([torch.Generator().manual_seed(r) for r in range(2)], [4, 4], ch.W)
    torch.testing.assert_close(effective_channel(ch.W, ch.H, ch.G, thetas), ch.W)
    torch.testing.assert_close(effective_channel(ch.W, ch.H, ch.G, []), ch.W)


def test_sinr_matches_equation_4():
    rng = np.random.default_rng(4)
    h = torch.as_tensor(cn(rng, 2, 3, 4))
    F = torch.as_tensor(cn(rng, 2, 4, 3))
    rho = sinr(h, F, noise_w=0.3).numpy()
    for r in range(2):
        for k in range(3):
            signal = abs(h[r, k] @ F[r, :, k]) ** 2
            interference = sum(abs(h[r, k] @ F[r, :, j]) ** 2 for j in range(3) if j != k)
            assert rho[r, k] == pytest.approx(float(signal / (interference + 0.3)), rel=1e-12)


@pytest.mark.parametrize("power_allocation", ["waterfilling", "equal"])
def test_zf_interference_is_zero_and_power_is_exactly_pt(power_allocation):
    rng = np.random.default_rng(5)
    h = torch.as_tensor(cn(rng, 16, 4, 6)) * 1e-5  # THz-like magnitudes
    F = zf_precoder(h, pt_w=7.0, noise_w=1e-10, power_allocation=power_allocation)
    gains = (h @ F).abs().square()
    off_diagonal = gains - torch.diag_embed(torch.diagonal(gains, dim1=-2, dim2=-1))
    assert float(off_diagonal.max()) <= 1e-20 * float(gains.max())
    torch.testing.assert_close(transmit_power(F), torch.full((16,), 7.0, dtype=torch.float64))


def test_zf_works_in_complex64_at_thz_path_gains():
    rng = np.random.default_rng(6)
    h = (torch.as_tensor(cn(rng, 8, 8, 8)) * 3e-6).to(torch.complex64)
    F = zf_precoder(h, pt_w=10.0, noise_w=5e-10, power_allocation="equal")
    gains = (h @ F).abs().square()
    diagonal = torch.diagonal(gains, dim1=-2, dim2=-1)
    interference = gains.sum(-1) - diagonal
    assert float((interference / diagonal).max()) < 1e-6
    torch.testing.assert_close(transmit_power(F), torch.full((8,), 10.0), rtol=1e-5, atol=1e-5)


def test_waterfilling_is_optimal_and_meets_the_budget():
    """Compare with a dense search over the simplex for K = 3."""
    gains = torch.tensor([[4.0, 1.0, 0.1]], dtype=torch.float64)
    powers = waterfilling(gains, pt_w=2.0, noise_w=1.0)
    assert float(powers.sum()) == pytest.approx(2.0)
    assert float(powers.min()) >= 0

    def rate(p):
        return np.log2(1 + p * gains.numpy()[0]).sum(-1)

    grid = np.linspace(0, 2, 401)
    p1, p2 = np.meshgrid(grid, grid, indexing="ij")
    p3 = 2 - p1 - p2
    ok = p3 >= 0
    candidates = np.stack([p1[ok], p2[ok], p3[ok]], -1)
    assert rate(powers.numpy()[0]) >= rate(candidates).max() - 1e-9
    assert float(powers[0, 2]) == 0.0  # the weakest user gets no water


def test_zf_refuses_more_users_than_antennas():
    from ristool.errors import RistoolError

    with pytest.raises(RistoolError, match="K <= M"):
        zf_directions(torch.zeros(1, 5, 4, dtype=torch.complex64))


def test_rzf_meets_the_power_budget_for_any_k():
    rng = np.random.default_rng(7)
    h = torch.as_tensor(cn(rng, 4, 6, 4))
    torch.testing.assert_close(transmit_power(rzf_precoder(h, 3.0, 0.1)), torch.full((4,), 3.0, dtype=torch.float64))


@pytest.mark.parametrize("precoder", ["zf", "rzf"])
def test_sum_rate_non_decreasing_in_power(precoder):
    rng = np.random.default_rng(8)
    h = torch.as_tensor(cn(rng, 32, 4, 6))
    rates = []
    for pt_w in [0.01, 0.1, 1.0, 5.0, 20.0, 100.0]:
        F = zf_precoder(h, pt_w, 0.1) if precoder == "zf" else rzf_precoder(h, pt_w, 0.1)
        rates.append(sum_rate(h, F, 0.1).numpy())
    rates = np.stack(rates)
    assert np.all(np.diff(rates, axis=0) >= -1e-9)


def test_random_phases_are_unit_modulus_and_seeded():
    like = torch.zeros(1, dtype=torch.complex64)

    def generators(seed: int) -> list[torch.Generator]:
        return [torch.Generator().manual_seed(seed + 10 * r) for r in range(5)]

    a = random_phases(generators(3), [16, 32], like)
    b = random_phases(generators(3), [16, 32], like)
    c = random_phases(generators(4), [16, 32], like)
    assert [t.shape for t in a] == [(5, 16), (5, 32)]
    for x, y, z in zip(a, b, c, strict=True):
        torch.testing.assert_close((x.abs() - 1).abs().max(), torch.tensor(0.0), atol=1e-6, rtol=0)
        torch.testing.assert_close(x, y)
        assert not torch.allclose(x, z)


@pytest.mark.parametrize(("K", "M"), [(2, 4), (4, 2), (3, 3)])
@pytest.mark.parametrize("present", [[True, False, True], [True, True, False], [False, False, True]])
@pytest.mark.parametrize("used", [3, 2])
def test_the_channels_of_a_population_of_actions_equal_each_actions_own(K, M, present, used):
    """effective_channels_of_actions [R, Q, K, M] against effective_channel per action: from the users' end
    (K < M) and the BS's, a RIS without G_i, and phases for the first RISs only."""
    ch = random_channels(np.random.default_rng(8), 3, K, M, [6, 5, 7], g_present=present)
    generator = torch.Generator().manual_seed(0)
    thetas = [torch.exp(1j * torch.rand((3, 4, n), generator=generator, dtype=torch.float64)) for n in (6, 5, 7)]
    thetas = thetas[:used]
    together = effective_channels_of_actions(ch.W, ch.H, ch.G, thetas)
    assert together.shape == (3, 4, K, M)
    for q in range(4):
        alone = effective_channel(ch.W, ch.H, ch.G, [t[:, q] for t in thetas])
        torch.testing.assert_close(together[:, q], alone, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("i", [0, 1, 2])
def test_the_linear_form_of_one_ris_gives_its_channel_and_takes_the_callers(i):
    """h = c + (D ⊙ theta_i) U at the phases it was formed at, against the dense product; with the caller's h the
    same (c, D, U)."""
    from ristool.system_model import affine_channel, ris_linear_form

    rng = np.random.default_rng(4)
    ch = random_channels(rng, R=3, K=2, M=3, elements=[5, 6, 4])
    thetas = [torch.as_tensor(np.exp(1j * rng.uniform(0, 2 * np.pi, (3, n)))) for n in (5, 6, 4)]
    c, D, U = ris_linear_form(ch.W, ch.H, ch.G, thetas, i)
    dense = dense_effective_channel(ch, thetas)
    np.testing.assert_allclose(affine_channel(c, D, U, thetas[i]).numpy(), dense, rtol=1e-12, atol=1e-12)
    given = ris_linear_form(ch.W, ch.H, ch.G, thetas, i, torch.as_tensor(dense))
    for mine, theirs in zip(given, (c, D, U), strict=True):
        np.testing.assert_allclose(mine.numpy(), theirs.numpy(), rtol=1e-12, atol=1e-12)
