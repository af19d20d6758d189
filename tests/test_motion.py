"""Users who move (`speed_m_s`): the moving channel's statistics and geometry, the decisions' timeline, the moving
evaluation against the static one, the warm starts and the channel file's time axis."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from scipy.special import j0

from ristool import api
from ristool.channels.channel_set import Channels
from ristool.channels.draw import draw_channels
from ristool.channels.geometry import ula_offsets_m
from ristool.channels.sequence import draw_sequence
from ristool.config.compose import load_config
from ristool.config.schema import METHODS
from ristool.errors import RistoolError
from ristool.evaluation.timeline import timeline
from ristool.methods import get_method
from ristool.system_model import effective_channel, sum_rate

SMALL = ["antennas=4", "users=3", "elements=16", "hop=2", "profile.realizations=6"]
C_M_S = 299_792_458.0


def test_the_moving_rayleigh_fading_keeps_clarkes_autocorrelation_and_the_static_links_stand_still():
    """Fig. 3's Rayleigh links at 1 m/s (f_D = v f / c = 400 Hz), 0-5 ms every 0.25 ms, on 64 draws (16,384 RIS ->
    user entries and 2,048 BS -> user entries): each entry over sqrt of its own step's gain is the small-scale
    part; its ensemble correlation with step 0 against scipy's J0(2 pi f_D tau), within 0.02 at every lag (the
    standard error of 16,384 unit-power products is about 0.008). H_1, H_2 are step 0's at every step."""
    cfg = load_config(["system=fig3", "speed_m_s=1", "precision=complex128", "profile.realizations=64"])
    sequence = draw_sequence(cfg)
    doppler_hz = 1.0 * cfg.system.frequency_hz / C_M_S
    assert sequence.doppler_hz == pytest.approx(doppler_hz, rel=1e-12)
    lags = range(0, sequence.steps, 5)
    first = sequence.at(0)
    for link, gain in (("G", "gain_G2"), ("W", "gain_W")):

        def small_scale(step_set, link=link, gain=gain):
            values = step_set.W if link == "W" else step_set.G[1]
            return values / np.sqrt(step_set.extras[gain])[..., None]

        x0 = small_scale(first)
        for n in lags:
            step_set = sequence.at(n)
            measured = float((x0 * small_scale(step_set).conj()).mean().real)
            expected = float(j0(2 * np.pi * doppler_hz * n * sequence.interval_s))
            assert abs(measured - expected) < 0.02 + (0.03 if link == "W" else 0.0), (link, n, measured, expected)
            for h, h0 in zip(step_set.H, first.H, strict=True):
                np.testing.assert_array_equal(h, h0)
    assert j0(2 * np.pi * doppler_hz * 5e-3) < 0.2 and min(j0(2 * np.pi * doppler_hz * n * 1e-4) for n in lags) < -0.3


def test_step_0_is_the_static_draw_and_a_user_standing_still_keeps_it():
    for channel in ("rayleigh", "los", "multiray"):
        cfg = load_config([*SMALL, f"channel={channel}", "speed_m_s=0"])
        static = draw_channels(cfg)
        sequence = draw_sequence(cfg)
        for n in (0, 7, sequence.steps - 1):
            step_set = sequence.at(n)
            for a, b in zip([step_set.W, *step_set.G[1:]], [static.W, *static.G[1:]], strict=True):
                np.testing.assert_array_equal(a, b)
        moving = draw_sequence(load_config([*SMALL, f"channel={channel}", "speed_m_s=3"]))
        np.testing.assert_array_equal(moving.at(0).W, static.W)
        assert not np.allclose(moving.at(10).W, static.W, rtol=1e-3)


def test_a_moving_user_walks_at_its_speed_and_its_los_channel_follows_each_element_distance():
    """Pure LOS with spherical waves: W at step n is sqrt(beta(d_m)) exp(-j 2 pi d_m / lambda) with d_m the
    distance from BS antenna m to the user's moved position, computed here from the positions alone. The user
    moved v t, horizontally."""
    speed = 3.0
    cfg = load_config(
        [*SMALL, "channel=los", "channel.k_factor_db=null", "channel.wavefront=spherical"]
        + [f"speed_m_s={speed}", "precision=complex128"]
    )
    sequence = draw_sequence(cfg)
    n = sequence.steps - 1
    step_set = sequence.at(n)
    start = sequence.at(0).extras["user_positions_m"]
    moved = step_set.extras["user_positions_m"]
    travelled = np.linalg.norm(moved - start, axis=-1)
    np.testing.assert_allclose(travelled, speed * n * sequence.interval_s, rtol=1e-9)
    np.testing.assert_array_equal(moved[..., 2], start[..., 2])
    wavelength = C_M_S / cfg.system.frequency_hz
    antennas = ula_offsets_m(cfg.system.antennas, cfg.system.bs_spacing_wavelengths * wavelength)
    d = np.linalg.norm(moved[:, :, None, :] - antennas[None, None], axis=-1)  # [R, K, M]
    expected_phase = np.exp(-2j * np.pi * d / wavelength)
    np.testing.assert_allclose(step_set.W / np.abs(step_set.W), expected_phase, atol=1e-6)
    # the path length changed by up to v t = 1.5 cm = 6 wavelengths: the phases did move
    assert not np.allclose(step_set.W, sequence.at(0).W, atol=1e-3 * np.abs(step_set.W).max())


def test_a_moving_user_keeps_its_drawn_gain_unless_told_to_carry_it_along():
    """Pure plane-wave LOS, every entry of power beta: held (the default), |W|^2 is step 0's beta at every step,
    though the user walked 1.5 cm (its centre distance changed); with motion.hold_gain=false it is the beta of
    the moved distance, which the gains in the extras then say."""
    keys = [*SMALL, "channel=los", "channel.k_factor_db=null", "speed_m_s=3", "precision=complex128"]
    held, carried = (draw_sequence(load_config([*keys, f"motion.hold_gain={v}"])) for v in ("true", "false"))
    n = held.steps - 1
    drawn = held.at(0).extras["gain_W"]
    np.testing.assert_allclose(
        np.abs(held.at(n).W) ** 2, np.broadcast_to(drawn[..., None], held.at(n).W.shape), rtol=1e-9
    )
    moved = carried.at(n)
    assert not np.allclose(moved.extras["gain_W"], drawn, rtol=1e-4, atol=0)
    np.testing.assert_allclose(
        np.abs(moved.W) ** 2, np.broadcast_to(moved.extras["gain_W"][..., None], moved.W.shape), rtol=1e-9
    )
    np.testing.assert_allclose(np.angle(held.at(n).W), np.angle(moved.W), atol=1e-9)


def test_the_timeline_lands_each_decision_after_its_latency_and_refuses_one_past_the_sequence():
    plan = timeline(0.35e-3, 1e-4, 51, 20, 64, warm_start=False)
    assert plan.lag == 4  # ceil(0.35 / 0.1): it lands on the fourth frame
    assert plan.scored[0] == 4 and plan.scored[-1] == 50 and len(plan.scored) == 47
    for step in plan.scored:
        j = plan.in_force(int(step))
        assert plan.lag <= step - j * plan.lag < 2 * plan.lag  # the channel it was made on is k to 2k - 1 old
    capped = timeline(0.35e-3, 1e-4, 51, 4, 64, warm_start=False)  # 4 decisions in force: steps 4..19
    assert list(capped.scored) == list(range(4, 20)) and list(capped.decisions) == [0, 1, 2, 3]
    assert timeline(0.0, 1e-4, 51, 4, 64, False).lag == 1  # no latency still waits for the next frame
    assert timeline(0.3e-3, 1e-4, 51, 4, 64, False).lag == 3  # 0.3 / 0.1 is 3, not 4, despite rounding
    sparse = timeline(0.05, 1e-4, 2001, 3, 8, warm_start=False)  # k = 500: steps 500..1999, 8 of them
    assert len(sparse.scored) == 8 and sparse.scored[-1] == 1999 and list(sparse.decisions) == [0, 1, 2]
    chained = timeline(0.1e-3, 1e-4, 51, 100, 4, warm_start=True)
    assert list(chained.decisions) == list(range(50))  # scored steps 1, 17, 34, 50: every decision up to 49
    with pytest.raises(RistoolError, match="longer than the sequence"):
        timeline(5.1e-3, 1e-4, 51, 4, 64, False)


@pytest.mark.parametrize("method", ["zf", "manifold", "unfolded"])
def test_at_speed_0_the_moving_evaluation_equals_the_static_one_exactly(tmp_path, method):
    keys = [*SMALL, f"method={method}"] + (["method.max_iterations=5"] if method == "manifold" else [])
    static = api.evaluate(*keys, output_dir=str(tmp_path / "static"))
    still = api.evaluate(*keys, "speed_m_s=0", "latency_ms=0.3", output_dir=str(tmp_path / "still"))
    np.testing.assert_array_equal(still.metrics["sum_rate_bps_hz"], static.metrics["sum_rate_bps_hz"])
    np.testing.assert_array_equal(still.metrics["static_bps_hz"], static.metrics["sum_rate_bps_hz"])
    assert still.summary["kept"] == 1.0 and still.summary["decisions"] == 4 and not still.metrics["latency_measured"][0]


def test_a_stale_decision_loses_rate_as_the_user_speeds_up(tmp_path):
    """ZF with a set latency of 0.5 ms on 16 draws: at 0.01 m/s (f_D = 4 Hz) it keeps nearly all of its static rate;
    at 1 m/s the channel it was made on is 0.5-0.9 ms old, J0 <= 0.64: it keeps far less, and at 3 m/s (J0 of the
    same lags at most 0.06 in magnitude past the first zero) as little: both have lost the channel."""
    kept = {}
    for speed in (0.01, 1, 3):
        result = api.evaluate(
            *SMALL,
            "profile.realizations=16",
            f"speed_m_s={speed}",
            "latency_ms=0.5",
            output_dir=str(tmp_path / str(speed)),
        )
        kept[speed] = result.summary["kept"]
        assert result.summary["latency"] == "set" and result.summary["latency_ms"] == 0.5
    assert kept[0.01] > 0.99 and kept[1] < 0.8 * kept[0.01] and kept[3] < 0.8 * kept[0.01]


def test_a_measured_latency_is_the_methods_own_and_the_run_folder_keeps_every_scored_rate(tmp_path):
    result = api.evaluate(*SMALL, "speed_m_s=1", "motion.samples=10", output_dir=str(tmp_path / "m"))
    metrics = result.metrics
    assert bool(metrics["latency_measured"].all()) and result.summary["latency"] == "measured"
    latency_ms = float(metrics["latency_ms"][0])
    assert 0 < latency_ms < 5 and int(metrics["lag_steps"][0]) == max(1, math.ceil(latency_ms / 0.1 - 1e-9))
    solution = np.load(tmp_path / "m" / "solution.npz")
    assert solution["rates_bps_hz"].shape == (6, len(solution["scored_steps"])) and len(solution["scored_steps"]) <= 10
    np.testing.assert_allclose(solution["rates_bps_hz"].mean(-1), metrics["sum_rate_bps_hz"], rtol=1e-12)
    assert (tmp_path / "m" / "config.yaml").read_text().count("speed_m_s: 1.0") == 1
    # a cold decision is timed on the static draw, the same at every speed: measured once in a process
    faster = api.evaluate(*SMALL, "speed_m_s=3", "motion.samples=10", output_dir=str(tmp_path / "f"))
    assert faster.summary["latency_ms"] == result.summary["latency_ms"]


def _optimum(channels: Channels):
    cfg = METHODS["manifold"].schema(restarts=1)
    return get_method("manifold")(cfg, channels, torch.Generator().manual_seed(0))


def _rate(channels: Channels, solution) -> float:
    h = effective_channel(channels.W, channels.H, channels.G, solution.thetas)
    return float(sum_rate(h, solution.F, channels.noise_w).mean())


def test_each_warm_start_starts_from_the_phases_it_is_given():
    """From manifold's optimum phases: one manifold iteration stays at the optimum (a cold one does not reach it);
    es's start candidates include them (no search steps, so its answer is its best candidate); the policy's
    start sweeps begin from them."""
    channels = Channels.from_set(draw_channels(load_config(SMALL)), torch.device("cpu"), torch.complex64)
    optimum = _optimum(channels)
    one = METHODS["manifold"].schema(restarts=1, max_iterations=1)
    full = _rate(channels, optimum)
    warm = _rate(channels, get_method("manifold")(one, channels, torch.Generator().manual_seed(0), start=optimum))
    cold = _rate(channels, get_method("manifold")(one, channels, torch.Generator().manual_seed(0)))
    assert warm >= 0.999 * full and cold < 0.98 * full

    es = METHODS["es"].schema(evaluations=2, reference=None)
    es_cold = get_method("es")(es, channels, torch.Generator().manual_seed(0))
    es_warm = get_method("es")(es, channels, torch.Generator().manual_seed(0), start=optimum)
    assert _rate(channels, es_warm) > 1.01 * _rate(channels, es_cold)  # its F is its own precoder's, not manifold's
    assert int(es_warm.extras["evaluations"][0]) == int(es_cold.extras["evaluations"][0]) + 1

    policy = METHODS["unfolded"].schema(layers=1, start_sweeps=0, reference=None, climb_iterations=0)
    decided = get_method("unfolded")(policy, channels, torch.Generator().manual_seed(0), start=optimum)
    plain = get_method("unfolded")(policy, channels, torch.Generator().manual_seed(0))
    assert _rate(channels, decided) > 1.05 * _rate(channels, plain)


def test_a_warm_moving_evaluation_chains_every_decision(tmp_path):
    result = api.evaluate(
        *SMALL,
        "method=unfolded",
        "method.reference=null",
        "speed_m_s=0.1",
        "latency_ms=1",
        "motion.samples=2",
        "motion.warm_start=true",
        output_dir=str(tmp_path / "w"),
    )
    solution = np.load(tmp_path / "w" / "solution.npz")
    # scored steps 10 and 49 need decisions 0 and 3; the warm start makes 1 and 2 as well, to chain them
    assert list(solution["decision_steps"]) == [0, 10, 20, 30] and result.summary["decisions"] == 4
    assert bool(result.metrics["warm_start"].all())


def test_generate_writes_the_time_axis_and_step_0_is_the_static_file(tmp_path):
    keys = [*SMALL, "speed_m_s=1", "motion.duration_ms=1"]
    moving = api.generate(*keys, output_dir=str(tmp_path / "moving"))
    static = api.generate(*SMALL, output_dir=str(tmp_path / "static"))
    data, plain = np.load(tmp_path / "moving" / "channels.npz"), np.load(tmp_path / "static" / "channels.npz")
    np.testing.assert_allclose(data["times_s"], np.arange(11) * 1e-4)
    assert data["W_t"].shape == (11, 6, 3, 4) and data["G2_t"].shape == (11, 6, 3, 16)
    np.testing.assert_array_equal(data["W_t"][0], plain["W"])
    np.testing.assert_array_equal(data["W"], plain["W"])
    np.testing.assert_array_equal(data["G2_t"][5], draw_sequence(load_config(keys)).at(5).G[1])
    assert moving.channel_set.realizations == static.channel_set.realizations


def test_the_instant_oracle_decides_each_frame_on_its_own_channel(tmp_path):
    """`instant_rates`: standing still, every frame's own decision is the static one; walking, ZF decided on each
    scored frame's own channel keeps at least what ZF decided 0.5 ms earlier keeps there (ZF nulls the
    interference of the channel it is given)."""
    from ristool.evaluation.moving import instant_rates

    keys = [*SMALL, "method=zf"]
    static = api.evaluate(*keys, output_dir=str(tmp_path / "static")).metrics["sum_rate_bps_hz"].to_numpy()
    keys.append("latency_ms=0.5")
    still = instant_rates(load_config([*keys, "speed_m_s=0"]), np.array([0, 3]), torch.device("cpu"))
    np.testing.assert_allclose(still, np.stack([static, static], -1), rtol=1e-6)
    late = api.evaluate(*keys, "speed_m_s=1", output_dir=str(tmp_path / "late"))
    arrays = np.load(late.run_dir / "solution.npz")
    steps = arrays["scored_steps"][:3]
    oracle = instant_rates(load_config([*keys, "speed_m_s=1"]), steps, torch.device("cpu"))
    assert oracle.shape == (6, 3)
    assert oracle.mean() > arrays["rates_bps_hz"][:, :3].mean() * 1.05
