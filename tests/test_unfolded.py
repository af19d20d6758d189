"""The unfolded policy (method=unfolded) and the maths it runs on: the phase gradients against autograd of a sum
rate written here, the regularised WMMSE step against its closed form, the start's monotone total gain, unit
modulus and power in numpy and torch alike, the training (the learned coefficients beat the neutral ones on
held-out draws, resume continues the same run), the disjoint seed streams, and the checkpoint read once."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pandas as pd
import pytest
import torch
from conftest import random_channels
from typer.testing import CliRunner

import ristool.rl.unfolded_training as unfolded_rl
from ristool.beamforming.unfolded_layers import decide, neutral, start_phases
from ristool.beamforming.wmmse import regularised_wmmse_step
from ristool.channels.channel_set import Channels
from ristool.cli import app
from ristool.config.compose import load_config
from ristool.methods.unfolded import parameters, solve_unfolded
from ristool.rl.unfolded_training import training_pool, validation_draws
from ristool.system_model import cascade, phase_gradients

runner = CliRunner()
SMALL = ["antennas=4", "users=3", "elements=16", "hop=2", "distance=6"]


def chain(rng: np.random.Generator, elements: list[int], hops: list[int] | None = None) -> Channels:
    """Unit-variance channels, complex128; with `hops`, user k is served by RIS hops[k] only."""
    ch = random_channels(rng, R=3, K=3, M=4, elements=elements)
    if hops is not None:
        for i, G_i in enumerate(ch.G, start=1):
            ch.G[i - 1] = G_i * torch.tensor([h == i for h in hops], dtype=G_i.dtype)[None, :, None]
    return ch


def rate_written_here(W, H, G, phases, F, noise):
    """sum_k log2(1 + SINR_k) with h built by explicit loops over the chain (torch, differentiable)."""
    thetas = [torch.polar(torch.ones_like(p), p) for p in phases]
    h = W.clone()
    product = None
    for H_i, G_i, theta in zip(H, G, thetas, strict=True):
        product = H_i if product is None else H_i @ product
        product = torch.diag_embed(theta) @ product
        if G_i is not None:
            h = h + G_i @ product
    gains = (h @ F).abs() ** 2
    signal = torch.diagonal(gains, dim1=-2, dim2=-1)
    return torch.log2(1 + signal / (gains.sum(-1) - signal + noise)).sum()


@pytest.mark.parametrize(("elements", "hops"), [([6], None), ([5, 7], None), ([4, 6, 5], [1, 2, 3])])
def test_phase_gradients_are_autograds_of_the_sum_rate(elements, hops):
    rng = np.random.default_rng(4)
    ch = chain(rng, elements, hops)
    phases = [torch.as_tensor(rng.uniform(0, 2 * np.pi, (3, n))) for n in elements]
    F = torch.as_tensor(rng.standard_normal((3, 4, 3)) + 1j * rng.standard_normal((3, 4, 3)))
    noise = 0.3
    leaves = [p.clone().requires_grad_(True) for p in phases]
    expected = torch.autograd.grad(rate_written_here(ch.W, ch.H, ch.G, leaves, F, noise), leaves)
    # the chain rule by hand: dC/dh^* of the sum rate, then dC/dphi_n = 2 Im(conj(theta_n) dC/dtheta_n^*)
    thetas = [torch.polar(torch.ones_like(p), p) for p in phases]
    h, upstream = cascade(ch.W, ch.H, ch.G, thetas)
    X = h @ F
    T = (X.abs() ** 2).sum(-1) + noise
    interference = T - torch.diagonal(X, dim1=-2, dim2=-1).abs() ** 2
    off = 1 - torch.eye(3)
    dh = ((X / T[..., None] - off * X / interference[..., None]) @ F.mH) / math.log(2)
    gradients = phase_gradients(dh, ch.H, ch.G, thetas, upstream)
    for want, theta, g in zip(expected, thetas, gradients, strict=True):
        np.testing.assert_allclose((2 * (theta.conj() * g).imag).numpy(), want.numpy(), rtol=1e-9, atol=1e-12)


def test_a_ris_that_reaches_no_user_has_no_gradient_and_keeps_its_phases():
    rng = np.random.default_rng(5)
    ch = random_channels(rng, R=2, K=3, M=4, elements=[5, 6], g_present=[True, False])
    thetas = [torch.ones(2, 5, dtype=torch.complex128), torch.ones(2, 6, dtype=torch.complex128)]
    h, upstream = cascade(ch.W, ch.H, ch.G, thetas)
    assert phase_gradients(h, ch.H, ch.G, thetas, upstream)[1] is None
    assert torch.equal(start_phases(ch.W, ch.H, ch.G, 2)[1], thetas[1])


def test_the_regularised_wmmse_step_is_its_closed_form_at_full_power():
    rng = np.random.default_rng(6)
    h = rng.standard_normal((4, 6)) + 1j * rng.standard_normal((4, 6))
    F = rng.standard_normal((6, 4)) + 1j * rng.standard_normal((6, 4))
    pt, noise, kappa, gamma = 3.0, 0.5, 1.7, 0.6
    # the step written out: receivers, weights w^kappa, mu = gamma sigma^2 sum a / P_t
    X = h @ F
    T = (abs(X) ** 2).sum(1) + noise
    u = np.diag(X).conj() / T
    w = (T / (T - abs(np.diag(X)) ** 2)) ** kappa
    A = h.conj().T @ np.diag(w * abs(u) ** 2) @ h
    B = h.conj().T @ np.diag(w * u.conj())
    want = np.linalg.solve(A + gamma * noise * (w * abs(u) ** 2).sum() / pt * np.eye(6), B)
    want *= np.sqrt(pt / (abs(want) ** 2).sum())
    for channel, precoder in ((h, F), (torch.as_tensor(h), torch.as_tensor(F))):
        got, _, _ = regularised_wmmse_step(channel, precoder, pt, noise, kappa, gamma)
        np.testing.assert_allclose(np.asarray(got), want, rtol=1e-10)


def test_every_start_sweep_raises_the_total_gain():
    rng = np.random.default_rng(7)
    ch = chain(rng, [6, 5, 7], [3, 3, 3])
    gains = [
        float((cascade(ch.W, ch.H, ch.G, start_phases(ch.W, ch.H, ch.G, s))[0].abs() ** 2).sum()) for s in range(5)
    ]
    assert all(b >= a * (1 - 1e-12) for a, b in zip(gains, gains[1:], strict=False)), gains
    assert gains[-1] > 1.5 * gains[0]


@pytest.fixture(scope="module")
def small_draws():
    cfg = load_config([*SMALL, "method=unfolded", "profile.realizations=6"])
    from ristool.channels.draw import draw_channels

    return Channels.from_set(draw_channels(cfg), torch.device("cpu"), torch.complex128)


@pytest.mark.parametrize("kind", ["learned", "neutral"])
def test_a_decision_has_unit_moduli_and_full_power_and_is_the_same_in_numpy_and_torch(small_draws, kind):
    """Per channel in numpy (numbers: the neutral layers take the plain step's shortcuts), batched in numpy, and
    batched in torch with the coefficients as a tensor (no shortcut): one decision."""
    ch = small_draws
    coefficients = np.random.default_rng(8).normal(0, 0.3, neutral(3).shape) if kind == "learned" else neutral(3)
    batch = decide(ch.W, ch.H, ch.G, ch.pt_w, ch.noise_w, torch.as_tensor(coefficients), 2)
    numpy_G = [None if g is None else g.numpy() for g in ch.G]
    numpy_batch = decide(ch.W.numpy(), [h.numpy() for h in ch.H], numpy_G, ch.pt_w, ch.noise_w, coefficients, 2)
    np.testing.assert_allclose(numpy_batch.F, batch.F.numpy(), rtol=1e-8, atol=1e-12)
    for r in range(ch.shape[0]):
        G = [None if g is None else g[r] for g in numpy_G]
        one = decide(ch.W[r].numpy(), [h[r].numpy() for h in ch.H], G, ch.pt_w, ch.noise_w, coefficients, 2)
        assert isinstance(one.F, np.ndarray)
        np.testing.assert_allclose(one.F, batch.F[r].numpy(), rtol=1e-8, atol=1e-12)
        for theta, batched in zip(one.thetas, batch.thetas, strict=True):
            np.testing.assert_allclose(abs(theta), 1.0, atol=1e-12)
            np.testing.assert_allclose(theta, batched[r].numpy(), rtol=1e-8, atol=1e-12)
        assert (abs(one.F) ** 2).sum() == pytest.approx(ch.pt_w, rel=1e-12)


def test_normalised_channels_keep_every_rate(small_draws):
    ch = small_draws
    d = decide(ch.W, ch.H, ch.G, ch.pt_w, ch.noise_w, torch.as_tensor(neutral(2)), 1)
    normal = ch.normalised()
    assert (normal.pt_w, normal.noise_w) == (1.0, 1.0)
    from ristool.system_model import effective_channel, sum_rate

    before = sum_rate(effective_channel(ch.W, ch.H, ch.G, d.thetas), d.F, ch.noise_w)
    F = d.F / math.sqrt(ch.pt_w)
    after = sum_rate(effective_channel(normal.W, normal.H, normal.G, d.thetas), F, 1.0)
    np.testing.assert_allclose(after.numpy(), before.numpy(), rtol=1e-10)


def test_the_training_pools_the_validation_and_evaluate_draw_different_channels():
    cfg = load_config(
        [*SMALL, "method=unfolded", "method.draws_per_episode=4", "method.validation_draws=4"], job="train"
    )
    cpu = torch.device("cpu")
    from ristool.channels.draw import draw_channels

    drawn = {
        "pool 0": training_pool(cfg, 0, cpu).W,
        "pool 1": training_pool(cfg, 1, cpu).W,
        "validation": validation_draws(cfg, cpu).W,
        "evaluate": Channels.from_set(draw_channels(cfg, 4), cpu, torch.complex64).normalised().W,
    }
    names = list(drawn)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert not torch.allclose(drawn[a], drawn[b]), (a, b)


def test_a_pool_spreads_over_the_training_distances():
    cfg = load_config(
        [*SMALL, "method=unfolded", "method.draws_per_episode=6", "method.train_distances_m=[2,20]"], job="train"
    )
    pool = training_pool(cfg, 0, torch.device("cpu"))
    power = (pool.W.abs() ** 2).mean((-2, -1))  # the direct link's gain falls with distance
    assert pool.shape[0] == 6
    assert float(power[:3].min()) > 100 * float(power[3:].max())


def test_a_pool_spreads_over_the_training_channel_models():
    """rayleigh and los at K = 0 and 30 dB: three models, two draws each; the strongly Rician draws' direct links
    vary far less over the users than the Rayleigh ones (their LOS ray the same magnitude at every antenna)."""
    from ristool.rl.unfolded_training import training_channels

    keys = [*SMALL, "method=unfolded", "method.draws_per_episode=6", "method.train_channels=[rayleigh,los]",
            "method.train_k_factors_db=[0,30]"]  # fmt: skip
    cfg = load_config(keys, job="train")
    models = training_channels(cfg)
    assert [m.name for m in models] == ["rayleigh", "los", "los"] and [m.k_factor_db for m in models[1:]] == [0, 30]
    pool = training_pool(cfg, 0, torch.device("cpu"))
    spread = pool.W.abs().std(-1) / pool.W.abs().mean(-1)  # [R, K]: over the antennas
    assert pool.shape[0] == 6 and float(spread[4:].max()) < 0.5 * float(spread[:2].min())
    refused = runner.invoke(app, ["train", *SMALL, "method=unfolded", "method.train_channels=[no_such_model]"])
    assert refused.exit_code == 2 and "method.train_channels: expected null or a non-empty list of" in refused.output


TRAIN = [*SMALL, "method=unfolded", "method.layers=2", "method.start_sweeps=0", "method.draws_per_episode=64",
         "method.validation_draws=8", "method.validate_every=10", "method.batch_size=16", "method.lr=0.1",
         "profile.steps_per_episode=40", "profile.checkpoint_every=20"]  # fmt: skip


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """One training run of the small policy: 2 episodes of 40 steps."""
    out = tmp_path_factory.mktemp("unfolded") / "run"
    result = runner.invoke(app, ["train", *TRAIN, "profile.episodes=2", f"output_dir={out}"])
    assert result.exit_code == 0, result.output
    return out


def test_training_writes_the_validation_fraction_and_beats_the_untrained_layers(trained):
    rewards = pd.read_csv(trained / "rewards.csv")
    assert list(rewards["step"]) == list(range(80))
    assert rewards["validation_over_reference"].notna().all()  # every row carries the latest validation
    assert (rewards["validation_over_reference"].between(0.3, 1.2)).all()
    assert (rewards["evaluations"] == 16 * (rewards["episode_step"] + 1)).all()
    cfg = load_config([*TRAIN, f"method.checkpoint={trained / 'checkpoint.pt'}"]).method
    held_out = validation_draws(load_config(TRAIN, job="train"), torch.device("cpu"))
    from ristool.methods.unfolded import decide_all

    learned_decision = decide_all(held_out, parameters(cfg))
    plain_decision = decide_all(held_out, parameters(load_config(TRAIN).method))
    learned = held_out.sum_rates(learned_decision.F, learned_decision.thetas).mean()
    plain = held_out.sum_rates(plain_decision.F, plain_decision.thetas).mean()
    assert float(learned) > 1.005 * float(plain), (float(learned), float(plain))
    # the curve starts at the untrained layers' rate on the held-out draws and ends at the trained policy's
    assert rewards["validation_bps_hz"].iloc[0] == pytest.approx(float(plain), rel=1e-5)
    assert rewards["validation_bps_hz"].iloc[-1] == pytest.approx(float(learned), rel=1e-5)


def test_a_resumed_training_continues_the_same_run(trained, tmp_path):
    out = tmp_path / "halves"
    first = runner.invoke(app, ["train", *TRAIN, "profile.episodes=1", f"output_dir={out}"])
    assert first.exit_code == 0, first.output
    second = runner.invoke(app, ["train", *TRAIN, "profile.episodes=2", "resume=true", f"output_dir={out}"])
    assert second.exit_code == 0, second.output
    whole, halves = pd.read_csv(trained / "rewards.csv"), pd.read_csv(out / "rewards.csv")
    np.testing.assert_allclose(halves["reward"], whole["reward"], rtol=1e-6)
    np.testing.assert_allclose(halves["validation_bps_hz"], whole["validation_bps_hz"], rtol=1e-6)


def test_a_resume_that_would_train_on_other_channels_is_refused_and_changes_nothing(trained, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(trained, run)
    before = {path.name: path.read_bytes() for path in run.iterdir() if path.is_file()}
    for changed, named in (
        ("method.train_distances_m=[5,10]", "method.train_distances_m=None"),
        ("pt=5", "system.pt_w=10.0"),
        ("method.lr=0.5", "method.lr=0.1"),
    ):
        refused = runner.invoke(
            app, ["train", *TRAIN, changed, "profile.episodes=3", "resume=true", f"output_dir={run}"]
        )
        assert refused.exit_code == 2 and named in refused.output and "Traceback" not in refused.output, refused.output
    assert {path.name: path.read_bytes() for path in run.iterdir() if path.is_file()} == before
    more = runner.invoke(app, ["train", *TRAIN, "profile.episodes=3", "resume=true", f"output_dir={run}"])
    assert more.exit_code == 0, more.output  # more episodes on the same channels: a resume
    assert len(pd.read_csv(run / "rewards.csv")) == 120


def test_evaluate_decides_unseen_draws_and_reads_the_checkpoint_once(trained, tmp_path, monkeypatch):
    checkpoint = trained / "checkpoint.pt"
    out = tmp_path / "evaluate"
    result = runner.invoke(app, ["evaluate", *TRAIN, f"method.checkpoint={checkpoint}", f"output_dir={out}"])
    assert result.exit_code == 0, result.output
    metrics = pd.read_csv(out / "metrics.csv")
    assert (metrics["decision_s"] > 0).all() and (metrics["evaluations"] == 0).all()
    assert {"reference_bps_hz", "initial_bps_hz"} <= set(metrics.columns)
    assert "decision_ms" in result.output and "sum_rate_over_reference" in result.output
    reads = []
    real = unfolded_rl.load_checkpoint
    monkeypatch.setattr(unfolded_rl, "load_checkpoint", lambda path: reads.append(path) or real(path))
    copy = tmp_path / "copy.pt"
    copy.write_bytes(checkpoint.read_bytes())
    cfg = load_config([*TRAIN, f"method.checkpoint={copy}"]).method
    channels = validation_draws(load_config(TRAIN, job="train"), torch.device("cpu"))
    for _ in range(2):
        solve_unfolded(cfg, channels, torch.Generator())
    assert len(reads) == 1


def test_a_checkpoint_of_another_depth_or_learner_is_refused_in_one_line(trained, tmp_path):
    deeper = runner.invoke(
        app, ["evaluate", *TRAIN, "method.layers=3", f"method.checkpoint={trained / 'checkpoint.pt'}"]
    )
    assert deeper.exit_code == 2 and "method.layers=2" in deeper.output and "Traceback" not in deeper.output
    ddpg = tmp_path / "ddpg"
    made = runner.invoke(
        app,
        [
            "train",
            *SMALL,
            "method=ddpg",
            "profile.episodes=1",
            "profile.steps_per_episode=4",
            "method.reference=null",
            f"output_dir={ddpg}",
        ],  # fmt: skip
    )
    assert made.exit_code == 0, made.output
    foreign = runner.invoke(app, ["evaluate", *TRAIN, f"method.checkpoint={ddpg / 'checkpoint.pt'}"])
    assert foreign.exit_code == 2 and "not by the unfolded policy" in foreign.output


def test_es_started_from_the_policy_starts_where_the_policy_decides(trained, small_draws):
    ch = small_draws
    cfg = load_config([*TRAIN, f"method.checkpoint={trained / 'checkpoint.pt'}"]).method
    from ristool.methods.unfolded import decide_all
    from ristool.rl.learners import PopulationLearner

    decision = decide_all(ch, parameters(cfg))
    policy = ch.sum_rates(decision.F, decision.thetas)
    es = load_config(
        [*SMALL, "method=es", "method.start=unfolded", f"method.start_checkpoint={trained / 'checkpoint.pt'}"]
    )
    learner = PopulationLearner(es.method, ch, torch.Generator().manual_seed(0))
    from ristool.rl.loop import play

    play(learner, ch, 1)
    assert learner.start_evaluations == 1
    np.testing.assert_array_less(0.999 * policy.numpy(), learner.initial_rate().numpy())
