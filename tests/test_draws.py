"""A draw is a draw: realization r's channel and every method's result on it are the same whether it is solved
alone, among a few or among many, and whatever the chunk size: bit for bit on the CPU for zf, random, ao, manifold
(compiled: each draw solved alone, on any number of workers), the policy and ddpg_hybrid; for es, whose
perturbations and stopping are per realization too, to the rounding of torch's batched kernels (the backward pass
of a batched complex product rounds differently at some batch sizes, which tens of iterations carry into the last
digits: up to 2e-5 of the rate measured). Table I's DDPG is the exception, said in docs/model.md ("Draws and their streams"): its one agent
learns from every realization's episode at once, as Algorithm 1 plays them."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ristool import api
from ristool.channels.channel_set import Channels
from ristool.channels.draw import draw_channels
from ristool.config.compose import load_config
from ristool.methods import get_method

SMALL = ["system=fig3", "antennas=4", "users=2", "elements=8", "hop=2", "seed=3"]
EXTRA = {
    "ddpg_hybrid": ["method.steps_per_episode=5"],
    "manifold": ["method.restarts=3"],
    "es": ["method.evaluations=300"],
    "ao": ["method.max_iterations=3"],
}


@pytest.mark.parametrize("method", ["zf", "random", "manifold", "unfolded", "ddpg_hybrid", "es", "ao"])
def test_a_realization_solved_alone_is_the_same_as_among_others(method):
    """Realizations 0 and 3 of 5, each solved alone: the same F and phases as among the five (es: the same sum rate
    to 1e-4 of itself)."""
    hop = ["hop=1"] if method == "ao" else []
    cfg = load_config([*SMALL, *hop, f"method={method}", "profile.realizations=5", *EXTRA.get(method, [])])
    channels = Channels.from_set(draw_channels(cfg), torch.device("cpu"), torch.complex64)
    solve = get_method(method)
    together = solve(cfg.method, channels, torch.Generator().manual_seed(cfg.seed))
    for r in (0, 3):
        one = channels.realization(r)
        alone = solve(cfg.method, one, torch.Generator().manual_seed(cfg.seed))
        if method == "es":
            rate = one.sum_rates(together.F[r : r + 1], [t[r : r + 1] for t in together.thetas])
            torch.testing.assert_close(one.sum_rates(alone.F, alone.thetas), rate, rtol=1e-4, atol=0)
            continue
        torch.testing.assert_close(alone.F, together.F[r : r + 1], rtol=0, atol=0)
        for mine, theirs in zip(alone.thetas, together.thetas, strict=True):
            torch.testing.assert_close(mine, theirs[r : r + 1], rtol=0, atol=0)


def test_the_first_draws_of_an_evaluation_are_the_draws_of_a_smaller_one(tmp_path):
    """random phases (with ZF) on profile.realizations=2 and on 5, unchunked and in chunks of one realization: the
    rows of the first two draws are the same numbers, bit for bit, for manifold too."""
    from ristool.channels.draw import realization_bytes

    one_mb = realization_bytes(load_config(SMALL)) / 2**20
    sizes = {
        "two": ["profile.realizations=2"],
        "five": ["profile.realizations=5"],
        "chunked": ["profile.realizations=5", f"profile.chunk_mb={one_mb}"],
    }
    for method in ("random", "manifold"):
        runs = {
            label: api.evaluate(f"method={method}", *SMALL, *extra, output_dir=str(tmp_path / f"{method}_{label}"))
            for label, extra in sizes.items()
        }
        rates = {label: run.metrics["sum_rate_bps_hz"].to_numpy() for label, run in runs.items()}
        np.testing.assert_array_equal(rates["two"], rates["five"][:2])
        np.testing.assert_array_equal(rates["five"], rates["chunked"])


def test_an_evaluation_from_a_later_realization_is_the_tail_of_a_longer_one(tmp_path):
    """profile.first_realization=3 with 2 realizations: rows 3 and 4 of an evaluation of 5, numbered so, bit for
    bit for random phases, in chunks of one realization too, with a CSI error, and on the moving channel; a
    generated channel file holds those draws."""
    from ristool.channels.draw import realization_bytes

    one_mb = realization_bytes(load_config(SMALL)) / 2**20
    settings = {
        "static": ["method=random", "csi_error=0.1"],
        "chunked": ["method=random", f"profile.chunk_mb={one_mb}"],
        "moving": ["method=zf", "speed_m_s=1", "latency_ms=0.3", "motion.duration_ms=2"],
    }
    for label, keys in settings.items():
        whole = api.evaluate(*SMALL, *keys, "profile.realizations=5", output_dir=str(tmp_path / f"{label}5"))
        tail = api.evaluate(
            *SMALL, *keys, "profile.realizations=2", "profile.first_realization=3", output_dir=str(tmp_path / label)
        )
        assert list(tail.metrics["realization"]) == [3, 4], label
        np.testing.assert_array_equal(tail.metrics["sum_rate_bps_hz"], whole.metrics["sum_rate_bps_hz"][3:], label)
    generated = api.generate(
        *SMALL, "profile.realizations=2", "profile.first_realization=3", output_dir=str(tmp_path / "g")
    )
    drawn = draw_channels(load_config([*SMALL, "profile.realizations=5"]))
    np.testing.assert_array_equal(generated.channel_set.W, drawn.W[3:])


def test_a_draws_channel_estimate_is_the_same_alone_and_among_others():
    from ristool.channels.csi import estimated_channels

    cfg = load_config([*SMALL, "profile.realizations=4"])
    channels = Channels.from_set(draw_channels(cfg), torch.device("cpu"), torch.complex64)
    together = estimated_channels(channels, 0.1, torch.Generator().manual_seed(7))
    alone = estimated_channels(channels.realization(2), 0.1, torch.Generator().manual_seed(7))
    torch.testing.assert_close(alone.W, together.W[2:3], rtol=0, atol=0)
    torch.testing.assert_close(alone.H[1], together.H[1][2:3], rtol=0, atol=0)
    assert not torch.equal(together.W, channels.W)
