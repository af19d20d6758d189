"""Channel generation: statistics, geometry, array responses, reproducibility and hop masks."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from ristool.channels.channel_set import Channels
from ristool.channels.draw import draw_channels, link_channel
from ristool.channels.geometry import ris_positions_m, ula_offsets_m, upa_offsets_m, upa_shape
from ristool.channels.nodes import LinkRandomness, Node, Propagation
from ristool.config.compose import load_config
from ristool.config.schema import LosConfig, MultirayConfig, Wavefront
from ristool.errors import RistoolError
from ristool.physics.link_budget import link_gain, wavelength_m
from ristool.system_model import effective_channel, sum_rate


def test_shapes_follow_the_interface(small_cfg):
    ch = draw_channels(small_cfg)
    assert ch.W.shape == (8, 3, 4)
    assert [h.shape for h in ch.H] == [(8, 16, 4), (8, 16, 16)]
    assert ch.G[0] is None and ch.G[1].shape == (8, 3, 16)  # users hear the last RIS only
    assert ch.W.dtype == np.complex64


def test_rayleigh_mean_power_matches_the_large_scale_gain():
    cfg = load_config(["antennas=8", "users=4", "elements=64", "profile.realizations=400", "distance=6"])
    ch = draw_channels(cfg)
    for name, array in [("W", ch.W), ("H1", ch.H[0]), ("H2", ch.H[1]), ("G2", ch.G[1])]:
        beta = np.asarray(ch.extras[f"gain_{name}"], dtype=float)
        beta = beta.reshape(beta.shape + (1,) * (array.ndim - beta.ndim))
        normalised = np.abs(array) ** 2 / beta
        assert normalised.mean() == pytest.approx(1.0, abs=0.03), name
        # Rayleigh amplitude: |x|^2 ~ Exp(1), so its variance is 1
        assert normalised.var() == pytest.approx(1.0, abs=0.1), name
        assert abs(np.mean(array / np.sqrt(beta))) < 0.02, name


def test_same_seed_same_channels_other_seed_other_channels(small_overrides):
    a = draw_channels(load_config(small_overrides + ["seed=5"]))
    b = draw_channels(load_config(small_overrides + ["seed=5"]))
    c = draw_channels(load_config(small_overrides + ["seed=6"]))
    np.testing.assert_array_equal(a.W, b.W)
    np.testing.assert_array_equal(a.H[1], b.H[1])
    assert not np.allclose(a.W, c.W)


def test_pure_los_is_rank_one_with_the_link_gain(small_overrides):
    ch = draw_channels(load_config(small_overrides + ["channel=los", "channel.k_factor_db=null"]))
    h1 = ch.H[0].astype(complex)
    beta = np.asarray(ch.extras["gain_H1"])[:, None, None]
    np.testing.assert_allclose(np.abs(h1) ** 2, np.broadcast_to(beta, h1.shape), rtol=1e-4)
    singular = np.linalg.svd(h1[0], compute_uv=False)
    assert singular[1] / singular[0] < 1e-4


def test_multiray_without_nlos_rays_is_the_los_channel(small_overrides):
    los = draw_channels(load_config(small_overrides + ["channel=los", "channel.k_factor_db=null"]))
    multi = draw_channels(load_config(small_overrides + ["channel=multiray", "channel.rays=0"]))
    np.testing.assert_allclose(multi.H[1], los.H[1], rtol=1e-5, atol=1e-12)


def test_multiray_rays_add_power_weakened_by_reflection(small_overrides):
    base = small_overrides + ["channel=multiray", "profile.realizations=200"]
    weak = draw_channels(load_config(base + ["channel.reflection_loss_db=40"]))
    strong = draw_channels(load_config(base + ["channel.reflection_loss_db=0"]))
    beta = np.asarray(weak.extras["gain_H2"]).mean()  # the 10 m RIS-RIS link: rays only slightly longer
    assert np.mean(np.abs(weak.H[1]) ** 2) == pytest.approx(beta, rel=0.05)
    assert np.mean(np.abs(strong.H[1]) ** 2) > 1.5 * beta


def test_per_user_hop_masks_route_each_user_through_its_last_ris(small_overrides):
    cfg = load_config(small_overrides + ["hop=3", "scenario.user_hops=[0,1,3]"])
    ch = draw_channels(cfg)
    assert ch.G[1] is None  # no user stops at RIS 2
    assert np.all(ch.G[0][:, [0, 2]] == 0) and np.all(ch.G[0][:, 1] != 0)
    assert np.all(ch.G[2][:, [0, 1]] == 0) and np.all(ch.G[2][:, 2] != 0)


@pytest.mark.parametrize("distance_m, half_width_m", [(7.5, 1.0), (1.0, 0.5)])
def test_users_stand_at_the_configured_distance(small_overrides, distance_m, half_width_m):
    ch = draw_channels(load_config(small_overrides + [f"distance={distance_m}"]))
    positions = ch.extras["user_positions_m"]
    np.testing.assert_allclose(np.linalg.norm(positions, axis=-1), distance_m)
    assert np.abs(positions[..., 1]).max() <= half_width_m and positions[..., 0].min() > 0


def test_chain_geometry():
    one = ris_positions_m(1, 12.0, 1.5, 0.5, -0.5)
    np.testing.assert_allclose(one, [[0.5, -0.5, 0.0]])  # RIS 1 always beside the BS
    three = ris_positions_m(3, 12.0, 1.5, 0.5, -0.5)
    np.testing.assert_allclose(three[:, 0], [0.5, 6.25, 12.0])  # the last one beside the users
    np.testing.assert_allclose(three[:, 1], [-0.5, 1.5, -1.5])  # then zig-zag across the corridor
    assert ris_positions_m(0, 12.0, 1.5, 0.5, -0.5).shape == (0, 3)
    assert upa_shape(128) == (8, 16) and upa_shape(64) == (8, 8) and upa_shape(7) == (1, 7)


def test_a_non_square_surface_has_the_rows_asked_for_and_a_bad_count_is_refused():
    """system.ris_rows=4 at N = 64: 4 rows along z of 16 cells along x, 2 lambda apart; 5 does not divide 64."""
    cells = upa_offsets_m(64, 0.005, rows=4)
    assert len(np.unique(cells[:, 2].round(9))) == 4 and len(np.unique(cells[:, 0].round(9))) == 16
    np.testing.assert_allclose(np.ptp(cells[:, 0]), 15 * 0.005)
    np.testing.assert_allclose(np.ptp(cells[:, 2]), 3 * 0.005)
    assert np.ptp(cells[:, 1]) == 0
    wide = draw_channels(
        load_config(["channel=los", "channel.k_factor_db=null", "elements=64", "system.ris_rows=4"]), 1
    )
    square = draw_channels(load_config(["channel=los", "channel.k_factor_db=null", "elements=64"]), 1)
    assert wide.H[0].shape == square.H[0].shape and not np.allclose(wide.H[0], square.H[0])
    with pytest.raises(RistoolError, match=r"system.ris_rows: expected a divisor of elements=64"):
        load_config(["elements=64", "system.ris_rows=5"])


@pytest.mark.parametrize(
    ("where", "last_x_m"), [("users", 12.0), ("halfway", 0.5 + 11.5 / 2), ("fixed", 5.0), ("fixed", 30.0)]
)
def test_the_last_ris_stands_where_the_scenario_puts_it(small_overrides, where, last_x_m):
    overrides = [
        *small_overrides,
        "hop=3",
        "distance=12",
        f"scenario.last_ris={where}",
        f"scenario.last_ris_x_m={last_x_m}",
    ]
    ris_m = draw_channels(load_config(overrides)).extras["ris_positions_m"]
    np.testing.assert_allclose(ris_m[:, 0], [0.5, (0.5 + last_x_m) / 2, last_x_m])
    np.testing.assert_allclose(ris_m[:, 1], [-0.5, 1.5, -1.5])


def test_direct_link_loses_clutter_and_blockage(small_overrides):
    clear = draw_channels(load_config(small_overrides + ["scenario.user_clutter_db_per_m=0"]))
    blocked = draw_channels(
        load_config(small_overrides + ["scenario.user_clutter_db_per_m=1", "scenario.direct_blockage_db=5"])
    )
    ratio_db = 10 * np.log10(np.mean(clear.extras["gain_W"]) / np.mean(blocked.extras["gain_W"]))
    assert ratio_db == pytest.approx(10.0 + 5.0, abs=1e-6)  # 1 dB/m over 10 m, plus 5 dB


# Spherical wavefronts (channel.wavefront=spherical). The links below are built from `link_channel` with explicit
# nodes: 0.12 THz, 2-lambda RIS cells, 0.5-lambda BS antennas, an absorption of 1.5 dB/km.
FREQUENCY_HZ = 0.12e12
LAMBDA_M = wavelength_m(FREQUENCY_HZ)
ABSORPTION_PER_M = 1.5e-3 * math.log(10) / 10
CELL_GAIN = 16 * math.pi  # G_e of a 2-lambda cell


def aperture_diagonal_m(offsets_m):
    """D: the diagonal of the box that holds an array's element centres (from the geometry's offsets)."""
    return float(np.linalg.norm(offsets_m.max(axis=0) - offsets_m.min(axis=0)))


def one_link(tx_offsets_m, rx_offsets_m, rx_centre_m, wavefront, clutter_db_per_m=0.0):
    """The pure-LOS channel [N_r, N_t] of one link from a node at the origin to one at `rx_centre_m`, and beta."""
    tx = Node(np.zeros((1, 1, 3)), tx_offsets_m, CELL_GAIN)
    rx = Node(np.asarray(rx_centre_m, dtype=float).reshape(1, 1, 3), rx_offsets_m, CELL_GAIN)
    model = LosConfig(k_factor_db=None, wavefront=wavefront)
    h, beta = link_channel(
        tx, rx, Propagation(FREQUENCY_HZ, ABSORPTION_PER_M, model), LinkRandomness(None), clutter_db_per_m
    )
    return h[0, 0], float(beta[0, 0])


def test_the_spherical_wave_meets_the_plane_wave_beyond_the_fraunhofer_distance():
    """RIS-RIS link of two 8 x 8 UPAs at d = 10 and 100 Fraunhofer distances 2 D^2 / lambda (D = 4.95 cm, the
    centre span's diagonal, so 2 D^2 / lambda = 1.96 m), along an oblique direction.

    Tolerance: with q = p_r,n - p_t,m (|q| <= D_r / 2 + D_t / 2 = D) and B = d + u . q, the pair distance is
    d_nm = sqrt(B^2 + |q_perp|^2), so the plane wave's phase error is 2 pi (d_nm - B) / lambda, between 0 and
    pi |q_perp|^2 / (lambda B) <= pi D^2 / (lambda (d - D)); the amplitude sqrt(beta(d_nm) / beta(d)) is off by
    at most D / (d - D) + k D / 2 (spreading, absorption). Every entry's relative error, and so the relative
    Frobenius error, stays below their sum: 0.158 at 10x, 0.0158 at 100x (measured: 0.036 and 0.0036). The
    error's leading term falls as 1 / d, so the two errors stand about 10 : 1."""
    offsets = upa_offsets_m(64, 2 * LAMBDA_M)
    D = aperture_diagonal_m(offsets)
    fraunhofer_m = 2 * D**2 / LAMBDA_M
    u = np.array([0.6, 0.8, 0.0])
    errors = []
    for multiple in (10, 100):
        d = multiple * fraunhofer_m
        plane, _ = one_link(offsets, offsets, d * u, Wavefront.plane)
        spherical, _ = one_link(offsets, offsets, d * u, Wavefront.spherical)
        error = np.linalg.norm(spherical - plane) / np.linalg.norm(plane)
        tolerance = math.pi * D**2 / (LAMBDA_M * (d - D)) + D / (d - D) + ABSORPTION_PER_M * D / 2
        assert error < tolerance, (multiple, error, tolerance)
        errors.append(error)
    assert 8 < errors[0] / errors[1] < 12


@pytest.mark.parametrize("channel", [["channel=los"], ["channel=multiray"]])
def test_the_spherical_wave_keeps_the_sum_rate_far_away(channel):
    """Every link of a two-hop chain (BS-user, BS-RIS 1, RIS 1-RIS 2, RIS 2-user) 56 m long or more: beyond 100
    Fraunhofer distances of the 4 x 4 RISs (2 D^2 / lambda = 0.36 m, the larger aperture). The same draws (seed), the same random
    phases and precoder F: the sum rate of the spherical channels within 1 % of the plane-wave one. The direct link
    is blocked by 130 dB so that the RIS path carries most of the power; the noise is set 10 dB below the
    plane-wave signal, so that the rates are neither 0 nor saturated."""
    overrides = [
        *["antennas=4", "users=3", "elements=16", "hop=2", "profile.realizations=4", "precision=complex128"],
        *["distance=100", "scenario.first_ris_x_m=-40", "scenario.first_ris_y_m=-40", "scenario.ris_offset_m=40"],
        *["scenario.last_ris=fixed", "scenario.last_ris_x_m=50", "scenario.direct_blockage_db=130"],
        *channel,
    ]
    assert 2 * aperture_diagonal_m(upa_offsets_m(16, 2 * LAMBDA_M)) ** 2 / LAMBDA_M * 100 < 36.1
    generator = torch.Generator().manual_seed(1)
    thetas = [torch.exp(2j * math.pi * torch.rand(4, 16, generator=generator, dtype=torch.float64)) for _ in "12"]
    F = torch.randn(4, 4, 3, dtype=torch.complex128, generator=generator)
    F = F * math.sqrt(10.0) / F.abs().square().sum((-2, -1), keepdim=True).sqrt()
    h = {}
    for wavefront in ("plane", "spherical"):
        draw = draw_channels(load_config(overrides + [f"channel.wavefront={wavefront}"]))
        c = Channels.from_set(draw, torch.device("cpu"), torch.complex128)
        h[wavefront] = effective_channel(c.W, c.H, c.G, thetas)
    noise_w = float((h["plane"] @ F).abs().square().mean()) / 10
    plane, spherical = sum_rate(h["plane"], F, noise_w), sum_rate(h["spherical"], F, noise_w)
    assert plane.min() > 0.25  # neither 0 nor saturated
    np.testing.assert_allclose(spherical.numpy(), plane.numpy(), rtol=0.01)


def test_a_spherical_links_power_is_the_sum_of_its_element_pairs_gains():
    """BS (8-antenna ULA) to a 8 x 16 RIS at 0.7 m, with 2 dB/m of clutter: |H_nm|^2 = beta(d_nm) for each pair's
    own distance, recomputed here from the absolute element positions, so ||H||_F^2 = sum_nm beta(d_nm). At 100
    Fraunhofer distances it tends to N_r N_t beta(d): the offsets are symmetric, so sum_nm (d_nm - d) vanishes to
    first order and the ratio is 1 + O(D^2 / d^2, (kappa D)^2) (within 1e-3)."""
    bs = ula_offsets_m(8, LAMBDA_M / 2)
    ris = upa_offsets_m(128, 2 * LAMBDA_M)
    centre = np.array([0.5, -0.5, 0.0])
    h, _ = one_link(bs, ris, centre, Wavefront.spherical, clutter_db_per_m=2.0)
    distances = np.linalg.norm((centre + ris)[:, None, :] - bs[None, :, :], axis=-1)
    gains = link_gain(distances, FREQUENCY_HZ, ABSORPTION_PER_M, CELL_GAIN, CELL_GAIN, 2.0)
    np.testing.assert_allclose(np.abs(h) ** 2, gains, rtol=1e-10)
    assert np.linalg.norm(h) ** 2 == pytest.approx(gains.sum(), rel=1e-10)
    far = 100 * 2 * aperture_diagonal_m(ris) ** 2 / LAMBDA_M * centre / np.linalg.norm(centre)
    h_far, beta = one_link(bs, ris, far, Wavefront.spherical, clutter_db_per_m=2.0)
    assert np.linalg.norm(h_far) ** 2 / (8 * 128 * beta) == pytest.approx(1.0, abs=1e-3)


def test_a_spherical_ris_ris_link_gains_rank_as_the_surfaces_come_close():
    """Two 8 x 8 RISs facing each other (both in x-z planes, their centres d apart along y; 2 D^2 / lambda =
    1.96 m). Far away (100 Fraunhofer distances, 196 m) the link is rank one as the plane wave's is,
    sigma_2 / sigma_1 < 0.01 (0.0017 measured); at 0.3 m several singular values stand above 0.1 sigma_1; their
    count does not grow with d (measured 13, 4, 3, 1, 1 at 0.3, 1, 3, 10, 196 m). 64 x 64 keeps the SVDs below
    OpenBLAS's threading, so the test stays fast on a loaded machine."""
    ris = upa_offsets_m(64, 2 * LAMBDA_M)
    far_m = 100 * 2 * aperture_diagonal_m(ris) ** 2 / LAMBDA_M
    counts = []
    for d in (0.3, 1.0, 3.0, 10.0, far_m):
        h, _ = one_link(ris, ris, [0.0, d, 0.0], Wavefront.spherical)
        singular = np.linalg.svd(h, compute_uv=False)
        counts.append(int((singular > 0.1 * singular[0]).sum()))
    assert singular[1] / singular[0] < 0.01
    assert counts[0] >= 10
    assert counts == sorted(counts, reverse=True) and counts[-1] == 1, counts


@pytest.mark.parametrize("channel", [["channel=los"], ["channel=multiray"]])
def test_plane_and_spherical_draws_share_every_random_number(small_overrides, channel, monkeypatch):
    """The two wavefronts draw the same numbers in the same order: every realization's generator ends in the same
    state, the users
    stand at the same places, and (Rician) the scatter parts sqrt(beta / (K + 1)) X, what is left once the LOS
    part of a pure-LOS draw of the same seed is taken off, are the same."""
    states = []
    seeded = np.random.default_rng

    def recorded(seed):
        generator = seeded(seed)
        states.append(generator.bit_generator)
        return generator

    monkeypatch.setattr(np.random, "default_rng", recorded)
    base = small_overrides + channel + ["precision=complex128"]
    draws = {w: draw_channels(load_config(base + [f"channel.wavefront={w}"])) for w in ("plane", "spherical")}
    half = len(states) // 2  # one generator a realization, for each wavefront
    assert half == load_config(base).profile.realizations and [g.state for g in states[:half]] == [
        g.state for g in states[half:]
    ]
    np.testing.assert_array_equal(
        draws["plane"].extras["user_positions_m"], draws["spherical"].extras["user_positions_m"]
    )
    if channel == ["channel=los"]:
        k = 10.0 ** (10.0 / 10)  # the default K factor, 10 dB
        scatter = {}
        for w, draw in draws.items():
            pure = draw_channels(load_config(base + [f"channel.wavefront={w}", "channel.k_factor_db=null"]))
            scatter[w] = draw.H[1] - math.sqrt(k / (k + 1)) * pure.H[1]
        np.testing.assert_allclose(scatter["spherical"], scatter["plane"], rtol=1e-9)
        assert not np.allclose(draws["spherical"].H[1], draws["plane"].H[1], rtol=1e-3)  # the LOS parts differ


def test_a_spherical_nlos_ray_is_rank_one_with_its_centre_amplitude(small_overrides):
    """One NLOS ray (multiray with rays = 1, less the rays = 0 draw of the same seed): a rank-one outer product of
    two spherical responses whose entries all have the modulus sqrt(beta(d_s) Gamma) of the ray's centre length."""
    base = small_overrides + ["channel=multiray", "channel.wavefront=spherical", "precision=complex128"]
    ray = (
        draw_channels(load_config(base + ["channel.rays=1"])).H[1]
        - draw_channels(load_config(base + ["channel.rays=0"])).H[1]
    )
    for matrix in ray:
        singular = np.linalg.svd(matrix, compute_uv=False)
        assert singular[1] / singular[0] < 1e-9
        np.testing.assert_allclose(np.abs(matrix), np.abs(matrix[0, 0]), rtol=1e-9)


def test_the_plane_wave_is_the_default_and_rayleigh_takes_no_wavefront(small_overrides):
    """`plane` keeps every earlier draw: the default, and an explicit `plane`, give the same bytes; rayleigh has no
    wavefront (the key is refused by name), so its draws cannot depend on one."""
    assert LosConfig().wavefront == MultirayConfig().wavefront == Wavefront.plane
    for channel in (["channel=los"], ["channel=multiray"]):
        default = draw_channels(load_config(small_overrides + channel))
        plane = draw_channels(load_config(small_overrides + channel + ["channel.wavefront=plane"]))
        for a, b in zip([default.W, *default.H], [plane.W, *plane.H], strict=True):
            np.testing.assert_array_equal(a, b)
    with pytest.raises(RistoolError, match="^channel.wavefront: unknown config key"):
        load_config(small_overrides + ["channel=rayleigh", "channel.wavefront=spherical"])


def test_the_spherical_blocks_do_not_change_the_matrices(small_overrides, monkeypatch):
    """The element-pair distances computed in blocks of 37 pairs (several links a block for the 4 x 1 BS-user
    links, 2-row blocks of one link for the 16 x 16 RIS-RIS link, ragged ends) give the whole-link matrices."""
    overrides = small_overrides + ["channel=multiray", "channel.wavefront=spherical", "precision=complex128"]
    whole = draw_channels(load_config(overrides))
    monkeypatch.setattr("ristool.channels.draw.PAIRS_PER_CHUNK", 37)
    blocked = draw_channels(load_config(overrides))
    for a, b in zip([whole.W, *whole.H, whole.G[1]], [blocked.W, *blocked.H, blocked.G[1]], strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_draw_in_chunks_gives_each_realization_its_own_stream_whatever_the_chunk_size():
    """With `profile.chunk_mb` below the realizations' size, chunks of 1 and of 2 realizations give the same
    arrays as the one draw of them all, realization r the draw of its own stream (seed, r, 4) alone (as a plain
    Generator of that stream drew it before every draw was made per realization, so earlier chunked runs keep
    their draws)."""
    from ristool.channels.draw import channel_chunks, realization_bytes
    from ristool.channels.streams import REALIZATION_STREAM

    base = ["system=fig3", "antennas=4", "users=2", "elements=8", "hop=2", "profile.realizations=5"]
    cfg = load_config(base)
    assert realization_bytes(cfg) == 16 * (2 * 4 + 8 * 4 + 8 * 8 + 2 * 2 * 8)
    one = realization_bytes(cfg) / 2**20
    by_one = list(channel_chunks(load_config([*base, f"profile.chunk_mb={one}"])))
    by_two = list(channel_chunks(load_config([*base, f"profile.chunk_mb={2.5 * one}"])))
    assert [c.realizations for c in by_one] == [1] * 5 and [c.realizations for c in by_two] == [2, 2, 1]
    alone = draw_channels(cfg, 1, first=3)
    np.testing.assert_array_equal(by_one[3].H[1], alone.H[1])
    np.testing.assert_array_equal(by_two[1].G[1][1], alone.G[1][0])
    old_stream = draw_channels(cfg, 1, stream=(3, REALIZATION_STREAM))  # one Generator of (seed, 3, 4)
    for mine, old in zip([alone.W, *alone.H, *alone.G], [old_stream.W, *old_stream.H, *old_stream.G], strict=True):
        np.testing.assert_array_equal(mine, old)
    (whole,) = channel_chunks(cfg)
    for name in ("W", "user_positions_m", "gain_G2"):
        ones = np.concatenate([c.W if name == "W" else c.extras[name] for c in by_one])
        twos = np.concatenate([c.W if name == "W" else c.extras[name] for c in by_two])
        np.testing.assert_array_equal(ones, twos)
        np.testing.assert_array_equal(ones, whole.W if name == "W" else whole.extras[name])
    np.testing.assert_array_equal(by_two[0].extras["ris_positions_m"], alone.extras["ris_positions_m"])


@pytest.mark.parametrize("channel", ["rayleigh", "los", "multiray"])
def test_a_draw_is_a_draw_whatever_the_number_of_draws(channel):
    """Realization r's channel is a function of the seed, r and the setting only: the first 3 draws of
    profile.realizations=7 are the 3 of profile.realizations=3, bit for bit, every link and every geometry extra;
    realization 5 drawn alone (first=5) is row 5; a moving sequence's steps follow alike."""
    from ristool.channels.sequence import draw_sequence

    base = ["system=fig3", "antennas=4", "users=2", "elements=8", "hop=2", f"channel={channel}", "seed=11"]
    seven = draw_channels(load_config([*base, "profile.realizations=7"]))
    three = draw_channels(load_config([*base, "profile.realizations=3"]))
    alone = draw_channels(load_config(base), 1, first=5)
    for many, few, index in ((seven, three, slice(0, 3)), (seven, alone, slice(5, 6))):
        np.testing.assert_array_equal(many.W[index], few.W)
        for i in range(2):
            np.testing.assert_array_equal(many.H[i][index], few.H[i])
            if many.G[i] is not None:
                np.testing.assert_array_equal(many.G[i][index], few.G[i])
        np.testing.assert_array_equal(many.extras["user_positions_m"][index], few.extras["user_positions_m"])
    moving = [draw_sequence(load_config([*base, f"profile.realizations={n}", "speed_m_s=1"])) for n in (7, 3)]
    np.testing.assert_array_equal(moving[0].at(20).W[:3], moving[1].at(20).W)
    np.testing.assert_array_equal(moving[0].at(20).G[-1][:3], moving[1].at(20).G[-1])


def test_moving_fading_keeps_clarkes_autocorrelation_at_every_lag_and_stands_still_at_speed_0():
    """20,000 entries at f_D = 400 Hz (1 m/s at 0.12 THz), 0-5 ms every 0.25 ms: the ensemble autocorrelation
    against J0(2 pi f_D tau) = scipy's Bessel function, within 0.02 at every lag (the standard error of a mean
    of 20,000 unit-power products is about 0.007), unit power; at f_D = 0 every step equals the first."""
    from scipy.special import j0

    from ristool.channels.motion import fading_sequence

    times = np.arange(0.0, 5.25e-3, 0.25e-3)
    x = fading_sequence(np.random.default_rng(0), (100, 200), times, 400.0)
    measured = (x[0][None] * x.conj()).mean(axis=(1, 2)).real
    expected = j0(2 * np.pi * 400.0 * times)
    assert np.abs(measured - expected).max() < 0.02
    assert expected.min() < -0.3  # the lags reach J0's negative lobe, where a Gauss-Markov process cannot go
    np.testing.assert_allclose((np.abs(x) ** 2).mean(axis=(1, 2)), 1.0, atol=0.02)
    still = fading_sequence(np.random.default_rng(1), (3, 4), times, 0.0)
    np.testing.assert_array_equal(still, np.broadcast_to(still[0], still.shape))
    with pytest.raises(ValueError, match="doppler_hz"):
        fading_sequence(np.random.default_rng(1), (1,), times, -1.0)
