"""The compiled manifold ascent (`beamforming.manifold_compiled`) is the torch reference (`methods.manifold`,
`method.compiled=false`): its iterates (F, every phase, the rate after each iteration) equal the reference's to
1e-9 in complex128 over the first iterations on 1, 2 and 3 hops, mixed hop counts, tangent and aligned steps and a
warm start; a draw's result is the same to the bit on one worker or two; the final rates agree over many draws;
a warm start of another shape and `method.compiled=true` off the CPU are refused. Channels and seeds fixed."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from ristool import api
from ristool.channels.channel_set import Channels
from ristool.config.compose import load_config
from ristool.config.schema import PhaseStep
from ristool.errors import RistoolError
from ristool.methods.base import Solution, runs_compiled
from ristool.methods.manifold import restart_rates, solve_manifold

SETTINGS = {
    "fig3, two hops": ["system=fig3", "pt=20"],
    "fig2, one hop": ["system=fig2", "hop=1", "distance=10", "elements=32"],
    "three hops": ["system=fig3", "hop=3", "elements=16", "distance=10"],
    "mixed hops": ["system=fig3", "hop=2", "elements=16", "scenario.user_hops=[0,1,2,2]"],
    "more users than antennas": ["system=fig3", "hop=1", "antennas=3", "elements=16"],
}
SEED = 5


def channels_of(keys: list[str], realizations: int = 3, precision: str = "complex128") -> Channels:
    channel_set = api.draw(*keys, f"precision={precision}", f"profile.realizations={realizations}", "seed=11")
    return Channels.from_set(channel_set, torch.device("cpu"), getattr(torch, precision))


def both(channels: Channels, start: Solution | None = None, **keys: object) -> tuple[Solution, Solution]:
    """(compiled, reference) from the same generator seed."""
    cfg = dataclasses.replace(load_config(["method=manifold"]).method, **keys)
    return tuple(  # type: ignore[return-value]
        solve_manifold(dataclasses.replace(cfg, compiled=c), channels, torch.Generator().manual_seed(SEED), start)
        for c in (True, False)
    )


def assert_same_iterates(fast: Solution, reference: Solution, tolerance: float = 1e-9) -> None:
    scale = reference.F.abs().amax()
    assert float((fast.F - reference.F).abs().amax() / scale) < tolerance
    for mine, theirs in zip(fast.thetas, reference.thetas, strict=True):
        assert float((mine - theirs).abs().amax()) < tolerance
    assert fast.history is not None and reference.history is not None
    assert fast.history.shape == reference.history.shape
    np.testing.assert_allclose(fast.history.numpy(), reference.history.numpy(), rtol=tolerance, atol=0)
    np.testing.assert_array_equal(fast.extras["iterations"], reference.extras["iterations"])


@pytest.mark.parametrize("setting", SETTINGS)
@pytest.mark.parametrize("step", ["tangent", "aligned"])
def test_the_first_iterations_are_the_reference_ones(setting, step):
    channels = channels_of(SETTINGS[setting])
    fast, reference = both(channels, max_iterations=4, restarts=3, phase_step=PhaseStep(step))
    assert_same_iterates(fast, reference)
    assert float((torch.cat(fast.thetas, -1).abs() - 1).abs().amax()) < 1e-12  # unit modulus
    power = fast.F.abs().square().sum((-2, -1))
    assert float(power.max()) <= channels.pt_w * (1 + 1e-12)


def test_a_warm_start_is_the_reference_one():
    channels = channels_of(SETTINGS["fig3, two hops"])
    rng = np.random.default_rng(2)
    R, K, M = channels.shape
    F = torch.from_numpy(rng.standard_normal((R, M, K)) + 1j * rng.standard_normal((R, M, K)))
    F = F * (channels.pt_w / F.abs().square().sum((-2, -1), keepdim=True)).sqrt()
    thetas = [torch.from_numpy(np.exp(1j * rng.uniform(0, 2 * np.pi, (R, h.shape[1])))) for h in channels.H]
    fast, reference = both(channels, Solution(F=F, thetas=thetas), max_iterations=4)
    assert_same_iterates(fast, reference)


def test_the_defaults_reach_the_reference_rate():
    """Every iteration and restart at the defaults: the same final rate per draw to 1e-9 in complex128."""
    channels = channels_of(SETTINGS["fig2, one hop"], realizations=4)
    fast, reference = both(channels)
    np.testing.assert_allclose(
        channels.sum_rates(fast.F, fast.thetas).numpy(),
        channels.sum_rates(reference.F, reference.thetas).numpy(),
        rtol=1e-9,
    )


def test_a_draw_is_the_same_on_any_number_of_workers():
    channels = channels_of(SETTINGS["fig3, two hops"], realizations=4, precision="complex64")
    cfg = load_config(["method=manifold", "method.max_iterations=20"]).method
    solve = lambda ch: solve_manifold(cfg, ch, torch.Generator().manual_seed(SEED))  # noqa: E731
    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        two = solve(channels)
        torch.set_num_threads(1)
        one = solve(channels)
    finally:
        torch.set_num_threads(threads)
    alone = solve(channels.realization(2))
    torch.testing.assert_close(two.F, one.F, rtol=0, atol=0)
    torch.testing.assert_close(alone.F, one.F[2:3], rtol=0, atol=0)
    for a, b, c in zip(two.thetas, one.thetas, alone.thetas, strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
        torch.testing.assert_close(c, b[2:3], rtol=0, atol=0)


MODELS = {
    "rayleigh": ["channel=rayleigh"],
    "los K = 7 dB": ["channel=los", "channel.k_factor_db=7"],
    "multiray": ["channel=multiray"],
}


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_the_final_rates_agree_over_many_draws(model):
    """64 draws of Fig. 3 20 W at the defaults, complex128: within 1e-3 of the reference's rate per draw, 1e-4 on
    the mean. (In complex64 the two round differently, and one multiray draw of 64 ends 0.85 % apart: a trajectory
    that rounding sends to another point.)"""
    channels = channels_of([*SETTINGS["fig3, two hops"], *MODELS[model]], realizations=64)
    fast, reference = both(channels)
    mine = channels.sum_rates(fast.F, fast.thetas).double().numpy()
    theirs = channels.sum_rates(reference.F, reference.thetas).double().numpy()
    assert np.abs(mine / theirs - 1).max() < 1e-3
    assert abs(mine.mean() / theirs.mean() - 1) < 1e-4


def test_a_warm_start_of_another_shape_is_refused():
    channels = channels_of(SETTINGS["fig2, one hop"], realizations=2)
    R, K, M = channels.shape
    wrong = Solution(F=torch.zeros(R, M, K, dtype=torch.complex128), thetas=[torch.ones(R, 7, dtype=torch.complex128)])
    with pytest.raises(RistoolError, match=r"warm start \(start=\): expected F and thetas of shapes"):
        solve_manifold(load_config(["method=manifold"]).method, channels, torch.Generator(), wrong)


def test_compiled_true_off_the_cpu_is_refused():
    on_meta = Channels(
        W=torch.zeros(1, 2, 2, dtype=torch.complex64, device="meta"),
        H=[],
        G=[],
        pt_w=1.0,
        noise_w=1.0,
        bandwidth_hz=1.0,
    )
    with pytest.raises(RistoolError, match=r"method.compiled=true: the compiled kernel runs on the CPU"):
        runs_compiled(True, on_meta)
    assert runs_compiled(None, on_meta) is False
    assert runs_compiled(None, channels_of(SETTINGS["fig2, one hop"], realizations=1)) is True


def test_a_negative_count_is_refused():
    from ristool.config.compose import check_values

    for key in ("restarts", "max_iterations", "phase_steps", "wmmse_steps", "warm_restarts", "warm_iterations"):
        with pytest.raises(RistoolError, match=rf"method.{key}"):
            check_values(load_config(["method=manifold", f"method.{key}=-1"]))


def test_every_restarts_rate_is_what_fewer_restarts_return():
    """Restart s starts from the same draw whatever the count after it, so the best of restart_rates' first S
    columns (and the floor, its last) is the rate `method.restarts=S` returns, to the bit."""
    channels = channels_of(SETTINGS["fig3, two hops"], realizations=3)
    cfg = load_config(["method=manifold", "method.max_iterations=15"]).method
    each = restart_rates(dataclasses.replace(cfg, restarts=4), channels, torch.Generator().manual_seed(SEED))
    assert each.shape == (3, 5)
    for count in (1, 2, 3):
        fewer = solve_manifold(dataclasses.replace(cfg, restarts=count), channels, torch.Generator().manual_seed(SEED))
        rate = channels.sum_rates(fewer.F, fewer.thetas).double().numpy()
        best = np.maximum(each[:, :count].max(1), each[:, -1])
        np.testing.assert_allclose(rate, best, rtol=1e-12)


def test_a_warm_decision_takes_the_warm_keys():
    """`warm_restarts` and `warm_iterations` replace `restarts` and `max_iterations` from a previous decision (a
    tracker's update), and the update does not lower the previous decision's rate; a cold decision ignores them."""
    channels = channels_of(SETTINGS["fig3, two hops"], realizations=3)
    keys = ["method=manifold", "method.warm_restarts=1", "method.warm_iterations=2", "method.max_iterations=30"]
    cfg = load_config(keys).method
    cold = solve_manifold(cfg, channels, torch.Generator().manual_seed(SEED))
    assert cold.history is not None and cold.history.shape[-1] > 3
    previous = solve_manifold(dataclasses.replace(cfg, max_iterations=3), channels, torch.Generator().manual_seed(SEED))
    warm = solve_manifold(cfg, channels, torch.Generator().manual_seed(SEED), previous)
    assert warm.history is not None and warm.history.shape[-1] <= 3
    assert (warm.extras["iterations"] <= 2).all()
    before = channels.sum_rates(previous.F, previous.thetas).double()
    after = channels.sum_rates(warm.F, warm.thetas).double()
    assert bool((after >= before * (1 - 1e-12)).all())
