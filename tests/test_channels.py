"""Channel generation: statistics, geometry, array responses, reproducibility and hop masks."""

from __future__ import annotations

import numpy as np
import pytest

from ristool.channels.draw import draw_channels
from ristool.channels.geometry import ris_positions_m, upa_shape
from ristool.config.compose import load_config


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
