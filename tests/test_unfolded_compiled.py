"""The compiled ascent (`beamforming.unfolded_compiled`) is the numpy reference (`unfolded_layers.decide`) to float
tolerance: on one and two hops, complex128 and complex64, the plain and learned coefficients, cold and warm
starts; every phase of unit modulus and tr(F F^H) = P_t; `method.compiled=false` gives the same evaluation to
float tolerance. Channels and coefficients seeded."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ristool import api
from ristool.beamforming.unfolded_compiled import compiled_decisions
from ristool.beamforming.unfolded_layers import decide, neutral
from ristool.channels.channel_set import Channels

SETTINGS = {
    "fig3, two hops": ["system=fig3", "pt=20"],
    "fig2, one hop": ["system=fig2", "hop=1", "distance=10", "elements=32"],
    "fig2, two hops": ["system=fig2", "hop=2", "distance=10", "elements=32"],
}
TOLERANCE = {"complex128": 1e-10, "complex64": 2e-3}  # relative to F's largest entry; phases absolute
QUICK = {("fig3, two hops", "complex128", True), ("fig2, one hop", "complex64", True)}
SLOW = pytest.mark.slow


def arrays(keys: list[str], precision: str) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray | None], Channels]:
    channel_set = api.draw(*keys, f"precision={precision}", "profile.realizations=3")
    dtype = torch.complex128 if precision == "complex128" else torch.complex64
    channels = Channels.from_set(channel_set, torch.device("cpu"), dtype)
    H = [h.numpy() for h in channels.H]
    return channels.W.numpy(), H, [None if g is None else g.numpy() for g in channels.G], channels


CASES = [
    pytest.param(
        setting, precision, learned, warm, marks=[] if (setting, precision, learned == warm) in QUICK else [SLOW]
    )
    for setting in SETTINGS
    for precision in ("complex128", "complex64")
    for learned in (False, True)
    for warm in (False, True)
]
"""Every case runs in `make test-all`; the default run keeps those of QUICK: each hop count and each precision
once, plain and cold or learned and warm (each (precision, hop count) compiles the kernel where `make install`
has not)."""


@pytest.mark.parametrize("setting, precision, learned, warm", CASES)
def test_the_compiled_decision_is_the_numpy_one(setting, precision, learned, warm):
    W, H, G, channels = arrays(SETTINGS[setting], precision)
    rng = np.random.default_rng(7)
    coefficients = 0.2 * rng.standard_normal((4, 4, 2)) if learned else neutral(3)
    start = [np.exp(1j * rng.uniform(0, 2 * np.pi, h.shape[:2])).astype(W.dtype) for h in H] if warm else None
    one = compiled_decisions(W, H, G, channels.pt_w, channels.noise_w, coefficients, 2, start)
    decisions = [one(r) for r in range(W.shape[0])]  # all first: each must keep its own row
    for r, got in enumerate(decisions):
        G_r = [None if g is None else g[r] for g in G]
        initial = None if start is None else [t[r] for t in start]
        ref = decide(W[r], [h[r] for h in H], G_r, channels.pt_w, channels.noise_w, coefficients, 2, initial)
        scale = np.abs(ref.F).max()
        assert np.abs(got.F - ref.F).max() <= TOLERANCE[precision] * scale, (r, np.abs(got.F - ref.F).max() / scale)
        for theta, expected in zip(got.thetas, ref.thetas, strict=True):
            assert np.abs(theta - expected).max() <= TOLERANCE[precision] * 10
            assert np.allclose(np.abs(theta), 1.0, atol=1e-5)
        power = float((np.abs(got.F) ** 2).sum())
        assert power == pytest.approx(channels.pt_w, rel=1e-5)
        assert got.F.dtype == W.dtype and all(t.dtype == W.dtype for t in got.thetas)


def test_an_evaluation_is_the_same_compiled_or_not():
    keys = ["system=fig3", "method=unfolded", "profile.realizations=4", "precision=complex128", "method.reference=null"]
    fast = api.evaluate(*keys, "method.compiled=true").metrics["sum_rate_bps_hz"].to_numpy()
    reference = api.evaluate(*keys, "method.compiled=false").metrics["sum_rate_bps_hz"].to_numpy()
    assert np.allclose(fast, reference, rtol=1e-9), (fast, reference)


def test_the_climbs_never_lower_the_policy_and_keep_the_constraints():
    """`method.climb_iterations`: the policy's decision, then manifold's monotone ascent from it and from the
    other starts, the best kept: never below the policy's rate, every phase of unit modulus, tr(F F^H) = P_t, and
    a draw decided alone the same to the bit as among others."""
    from ristool.config.compose import load_config
    from ristool.methods.unfolded import solve_unfolded

    _, _, _, channels = arrays(SETTINGS["fig3, two hops"], "complex128")
    plain = load_config(
        ["method=unfolded", "method.reference=null", "method.layers=2", "method.climb_iterations=0"]
    ).method
    cfg = load_config(
        ["method=unfolded", "method.reference=null", "method.layers=2", "method.climb_iterations=4"]
    ).method
    solve = lambda ch, c: solve_unfolded(c, ch, torch.Generator().manual_seed(3))  # noqa: E731
    policy, climbed = solve(channels, plain), solve(channels, cfg)
    before = channels.sum_rates(policy.F, policy.thetas).double()
    after = channels.sum_rates(climbed.F, climbed.thetas).double()
    assert bool((after >= before * (1 - 1e-12)).all()), (before, after)
    assert float((after / before).max()) > 1.0 + 1e-6  # the climbs do move
    assert float((torch.cat(climbed.thetas, -1).abs() - 1).abs().amax()) < 1e-12
    power = climbed.F.abs().square().sum((-2, -1))
    np.testing.assert_allclose(power.numpy(), channels.pt_w, rtol=1e-9)
    alone = solve(channels.realization(1), cfg)
    torch.testing.assert_close(alone.F, climbed.F[1:2], rtol=0, atol=0)
