"""method=es, the reward-only population learner: batched rewards equal one-by-one ones, feasible answers never
below the start, learning on a seeded case, train's rows and checkpoints (resume after SIGKILL), determinism."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import torch
from conftest import random_channels, train_killed_and_resumed
from typer.testing import CliRunner

from ristool.beamforming.precoding import closed_form_precoder
from ristool.channels.channel_set import Channels
from ristool.cli import app
from ristool.config.compose import load_config
from ristool.errors import RistoolError
from ristool.methods import get_method
from ristool.rl.es_search import PopulationSearch, action_rates
from ristool.system_model import effective_channel, sum_rate, transmit_power

runner = CliRunner()
SMALL = ["antennas=4", "users=2", "elements=8", "hop=2", "method=es"]


def channels_of(seed: int, R: int = 4) -> Channels:
    ch = random_channels(np.random.default_rng(seed), R, 3, 4, [12, 10])
    ch.W = ch.W * 0.1
    ch.noise_w = 2.0
    return ch


def es_config(*overrides: str):
    return load_config(["method=es", *overrides]).method


def test_batched_rewards_equal_the_rates_of_each_action_alone():
    channels = channels_of(0, R=2)
    angles = torch.rand((2, 5, 22), generator=torch.Generator().manual_seed(1), dtype=torch.float64) * 6.28
    rates, F = action_rates(channels, angles, None, "zf", 0)
    for r in range(2):
        for q in range(5):
            thetas = [torch.exp(1j * angles[r : r + 1, q, :12]), torch.exp(1j * angles[r : r + 1, q, 12:])]
            one = channels.realization(r)
            h = effective_channel(one.W, one.H, one.G, thetas)
            F_alone = closed_form_precoder(h, one.pt_w, one.noise_w)
            assert float(rates[r, q]) == pytest.approx(float(sum_rate(h, F_alone, one.noise_w)[0]), rel=1e-9)
            assert float(transmit_power(F[r, q : q + 1])[0]) <= one.pt_w * (1 + 1e-9)


@pytest.mark.parametrize("precoder", ["zf", "wmmse", "tracking"])
@pytest.mark.parametrize("start", ["ones", "spectral", "best"])
def test_the_answer_is_feasible_and_never_below_the_start(precoder, start):
    channels = channels_of(2)
    cfg = es_config(f"method.precoder={precoder}", f"method.start={start}", "method.evaluations=700")
    solution = get_method("es")(cfg, channels, torch.Generator().manual_seed(0))
    h = effective_channel(channels.W, channels.H, channels.G, solution.thetas)
    rate = sum_rate(h, solution.F, channels.noise_w).numpy()
    for theta in solution.thetas:
        np.testing.assert_allclose(theta.abs().numpy(), 1.0, atol=1e-12)
    assert float(transmit_power(solution.F).max()) <= channels.pt_w * (1 + 1e-9)
    assert np.all(rate >= solution.extras["initial_bps_hz"] * (1 - 1e-12))
    assert np.all(solution.extras["evaluations"] <= 700)


def test_the_best_start_is_the_better_of_ones_and_spectral():
    channels = channels_of(3)
    starts = {
        s: PopulationSearch.begin(es_config(f"method.start={s}"), channels).initial_rate
        for s in ("ones", "spectral", "best")
    }
    np.testing.assert_allclose(starts["best"].numpy(), torch.maximum(starts["ones"], starts["spectral"]).numpy())


def test_the_search_learns_from_rewards_on_a_seeded_case():
    """From theta = 1, 3,000 evaluations of a 2-hop case: well above the start and above random phases' best."""
    channels = channels_of(4)
    cfg = es_config("method.start=ones", "method.evaluations=3000")
    solution = get_method("es")(cfg, channels, torch.Generator().manual_seed(0))
    h = effective_channel(channels.W, channels.H, channels.G, solution.thetas)
    rate = sum_rate(h, solution.F, channels.noise_w)
    random = get_method("random")(load_config(["method=random"]).method, channels, torch.Generator().manual_seed(0))
    random_rate = sum_rate(
        effective_channel(channels.W, channels.H, channels.G, random.thetas), random.F, channels.noise_w
    )
    assert float(rate.mean()) > 1.2 * float(torch.as_tensor(solution.extras["initial_bps_hz"]).mean())
    assert bool((rate > random_rate).all())


def test_the_same_seed_gives_the_same_answer():
    channels = channels_of(5)
    cfg = es_config("method.evaluations=400")
    a = get_method("es")(cfg, channels, torch.Generator().manual_seed(7))
    b = get_method("es")(cfg, channels, torch.Generator().manual_seed(7))
    assert torch.equal(a.F, b.F) and all(torch.equal(x, y) for x, y in zip(a.thetas, b.thetas, strict=True))


def test_an_odd_population_is_refused_by_name():
    with pytest.raises(RistoolError, match="method.population: expected an even count"):
        load_config(["method=es", "method.population=33"])


def test_train_rows_count_the_evaluations_and_a_killed_run_resumes_to_the_same_curve(tmp_path):
    args = [*SMALL, "profile.episodes=2", "profile.steps_per_episode=40", "profile.checkpoint_every=7"]
    reference_dir = tmp_path / "reference"
    result = runner.invoke(app, ["train", *args, f"output_dir={reference_dir}"])
    assert result.exit_code == 0, result.output
    reference = pd.read_csv(reference_dir / "rewards.csv")
    population = load_config(args).method.population
    first = reference[reference["episode_step"] == 0]["evaluations"]
    assert list(first) == [2 + population + 1] * 2  # the two starting candidates, then one step
    assert np.all(np.diff(reference["evaluations"][reference["episode"] == 0]) == population + 1)

    curve = train_killed_and_resumed(args, tmp_path / "killed", kill_at_rows=(14, 49))
    assert list(curve["step"]) == list(range(80))
    np.testing.assert_allclose(curve["reward"].to_numpy(), reference["reward"].to_numpy(), rtol=1e-6)
    assert list(curve["evaluations"]) == list(reference["evaluations"])


def test_train_refuses_a_ddpg_checkpoint(tmp_path):
    out = tmp_path / "ddpg"
    ddpg = [
        *SMALL[:-1],
        "method=ddpg",
        "profile.episodes=1",
        "profile.steps_per_episode=10",
        "profile.checkpoint_every=10",
    ]
    assert runner.invoke(app, ["train", *ddpg, f"output_dir={out}"]).exit_code == 0
    es = [*SMALL, "profile.episodes=1", "profile.steps_per_episode=10", f"output_dir={out}", "resume=true"]
    result = runner.invoke(app, ["train", *es])
    assert result.exit_code == 2 and "made for method.name='ddpg', not 'es'" in result.output
    assert not math.isnan(pd.read_csv(out / "rewards.csv")["reward"].iloc[0])


def test_ddpg_given_several_copies_of_a_channel_spends_one_evaluation_per_copy_and_step():
    from ristool.channels.draw import draw_channels
    from ristool.rl.learners import DdpgLearner
    from ristool.rl.loop import run_episode

    cfg = load_config([*SMALL[:-1], "method=ddpg_hybrid", "method.warmup=8", "method.batch_size=8"])
    channels = Channels.from_set(draw_channels(cfg, 1), torch.device("cpu"), torch.complex64)
    learner = DdpgLearner(cfg.method, channels, 10, torch.Generator().manual_seed(0), copies=4)
    steps = list(run_episode(learner, channels, 10))
    assert learner.episodes is not None and learner.episodes.previous.shape[0] == 4
    assert [s.reward.shape for s in steps] == [(4,)] * 10
    assert [s.evaluations for s in steps] == [1 + 4 * (t + 1) for t in range(10)]
    assert learner.evaluations_per_step == 4 and learner.agent.buffer.size == 40
    assert learner.best_rate() >= float(learner.initial_rate().max())


def test_a_learners_evaluation_reports_its_fractions_of_its_start_and_of_the_reference(tmp_path):
    """The yardsticks are part of the evaluation (a sweep's rows carry them too: tests/test_sweep.py)."""
    from ristool.jobs.evaluate import evaluate

    common = ["system=fig3", "elements=16", "profile.realizations=2", "device=cpu"]
    manifold = evaluate(load_config(["method=manifold", *common, f"output_dir={tmp_path / 'm'}"]), [])
    one = evaluate(load_config(["method=es", *common, "method.evaluations=300", f"output_dir={tmp_path / 'e'}"]), [])
    reference = manifold.metrics["sum_rate_bps_hz"]
    np.testing.assert_allclose(one.metrics["reference_bps_hz"], reference, rtol=1e-6)  # float32 rates
    rate = one.metrics["sum_rate_bps_hz"].mean()
    assert one.summary["reference"] == "manifold" and one.summary["evaluations"] == 2 + 9 * 33
    assert one.summary["sum_rate_over_reference"] == pytest.approx(rate / reference.mean(), rel=1e-6)
    initial = one.metrics["initial_bps_hz"].mean()
    assert one.summary["sum_rate_over_initial"] == pytest.approx(rate / initial, rel=1e-12) and rate >= initial
