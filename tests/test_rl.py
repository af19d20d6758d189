"""The DDPG agent: environment API, exact output constraints, replay memory, learning, checkpoints, determinism."""

from __future__ import annotations

import shutil

import numpy as np
import pandas as pd
import pytest
import torch
from conftest import train_killed_and_resumed
from gymnasium.utils.env_checker import check_env
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from ristool.channels.channel_set import Channels
from ristool.channels.draw import draw_channels
from ristool.cli import app
from ristool.config.compose import load_config
from ristool.rl.buffer import ReplayBuffer
from ristool.rl.env import RisBeamformingEnv
from ristool.rl.spaces import Layout, action_to_solution, project
from ristool.system_model import transmit_power

SMALL = ["antennas=4", "users=2", "elements=8", "hop=2", "method=ddpg"]
TRAIN = [
    *SMALL,
    "profile.episodes=2",
    "profile.steps_per_episode=40",
    "profile.checkpoint_every=20",
    "method.buffer_size=1000",
]
runner = CliRunner()


def small_channels(R: int = 3) -> Channels:
    cfg = load_config([*SMALL, f"profile.realizations={R}"])
    return Channels.from_set(draw_channels(cfg), torch.device("cpu"), torch.complex64)


def test_gymnasium_env_checker_passes():
    env = RisBeamformingEnv(small_channels(), steps=5)
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (env.layout.state_dim,)
    # the paper's D_a = 2MK + 2 sum N_i; the state adds the whitened W, H1, H2, G2
    assert env.layout.action_dim == 2 * 4 * 2 + 2 * (8 + 8)
    assert env.layout.channel_dim == 2 * (2 * 4 + 8 * 4 + 8 * 8 + 2 * 8)


LAYOUT = Layout(antennas=4, users=2, elements=(8, 8), links=("W", "H1", "H2", "G2"), channel_dim=240)


@pytest.mark.fuzz
@given(st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=48, max_size=48), st.floats(0.1, 50.0))
def test_output_layer_meets_the_constraints_exactly(values, pt_w):
    layout = LAYOUT
    raw = torch.tensor(values, dtype=torch.float64)[None]
    F, thetas = action_to_solution(project(raw, layout), layout, pt_w, torch.complex128)
    assert float(transmit_power(F)[0]) == pytest.approx(pt_w, rel=1e-9)
    for theta in thetas:
        np.testing.assert_allclose(theta.abs().numpy(), 1.0, atol=1e-9)


def test_buffer_memory_per_transition_does_not_grow_with_the_channel():
    small = ReplayBuffer(1000, 48, 100, 100, 1, torch.device("cpu"))
    large = ReplayBuffer(1000, 48, 100_000, 100, 1, torch.device("cpu"))
    assert small.bytes_per_transition() == large.bytes_per_transition() == (2 * 48 + 1) * 4 + 8
    assert large.slots == 12  # one channel row per episode still referenced, not one per transition


def test_a_buffer_saved_before_the_features_rename_loads():
    generator = torch.Generator().manual_seed(0)
    buffer = ReplayBuffer(50, 4, 6, 10, 1, torch.device("cpu"))
    slots = buffer.add_features(torch.randn(1, 6, generator=generator))
    buffer.add(torch.randn(1, 4), torch.randn(1, 4), torch.ones(1), slots)
    state = buffer.state_dict()
    old = {("channels" if key == "features" else key): value for key, value in state.items()}
    for saved in (state, old):
        loaded = ReplayBuffer(50, 4, 6, 10, 1, torch.device("cpu"))
        loaded.load_state_dict(saved)
        rows = buffer.rows_in_use()  # the tables are uninitialised elsewhere (tests/test_checkpoint_size.py)
        assert torch.equal(loaded.features[rows], buffer.features[rows]) and loaded.size == 1


def test_an_agent_saved_with_separate_critics_loads_into_the_critic_list():
    """Checkpoints written before the critics were one list (critic, critic2, each with its own target and Adam)
    load into today's agent with the same weights and optimiser moments."""
    import copy

    from ristool.rl.agent import DdpgAgent
    from ristool.rl.networks import Critic

    cfg = load_config([*SMALL, "method=ddpg", "method.twin_critics=true"]).method
    channels = Channels.from_set(draw_channels(load_config(SMALL), 1), torch.device("cpu"), torch.complex64)
    layout = Layout.of(channels)
    generator = torch.Generator().manual_seed(3)
    critics = [Critic(layout, cfg.hidden, generator, cfg.critic_activation.value) for _ in range(2)]
    optimisers = [torch.optim.Adam(c.parameters(), lr=1e-3) for c in critics]
    for critic, optimiser in zip(critics, optimisers, strict=True):  # one step each: moments to carry over
        for p in critic.parameters():
            p.grad = torch.randn(p.shape, generator=generator)
        optimiser.step()
    agent = DdpgAgent(cfg, layout, 10, 1, torch.device("cpu"), torch.Generator().manual_seed(0))
    old = {key: value for key, value in agent.state_dict().items() if not key.startswith("critic")}
    for name, critic, optimiser in zip(("critic", "critic2"), critics, optimisers, strict=True):
        old[name], old[f"{name}_target"] = critic.state_dict(), copy.deepcopy(critic.state_dict())
        old[f"{name}_optim"] = optimiser.state_dict()
    loaded = DdpgAgent(cfg, layout, 10, 1, torch.device("cpu"), torch.Generator().manual_seed(1))
    loaded.load_state_dict(old)
    for critic, new in zip(critics, loaded.critics, strict=True):
        for p, q in zip(critic.parameters(), new.parameters(), strict=True):
            assert torch.equal(p, q)
    moments = [optimisers[i].state[p]["exp_avg"] for i in range(2) for p in critics[i].parameters()]
    loaded_moments = [loaded.critic_optim.state[p]["exp_avg"] for p in loaded.critics.parameters()]
    assert len(moments) == len(loaded_moments) and all(
        torch.equal(a, b) for a, b in zip(moments, loaded_moments, strict=True)
    )


def run_train(tmp_path, name, *extra):
    out = tmp_path / name
    result = runner.invoke(app, ["train", *TRAIN, f"output_dir={out}", *extra])
    assert result.exit_code == 0, result.output
    return out, pd.read_csv(out / "rewards.csv")


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """One finished run of TRAIN (its folder and rewards.csv), trained once for the tests that read it; a test
    that writes into a run folder works on a copy."""
    return run_train(tmp_path_factory.mktemp("trained"), "run")


def test_training_is_deterministic_and_complete(tmp_path, trained):
    _, a = trained
    _, b = run_train(tmp_path, "b")
    assert list(a["step"]) == list(range(80)) and list(a["episode"].unique()) == [0, 1]
    np.testing.assert_array_equal(a["reward"].to_numpy(), b["reward"].to_numpy())
    assert {"episode", "step", "reward", "average_reward"} <= set(a.columns)


def test_resume_continues_without_gap_or_repeat(tmp_path, trained):
    _, full = trained
    out, first = run_train(tmp_path, "part", "profile.episodes=1")  # stops after episode 0 (40 steps)
    assert len(first) == 40
    # pretend the process died after the checkpoint at step 20: extra rows past it must be dropped on resume
    lines = (out / "rewards.csv").read_text().splitlines(keepends=True)
    (out / "rewards.csv").write_text("".join(lines[:41] + lines[21:41]))
    result = runner.invoke(app, ["train", *TRAIN, f"output_dir={out}", "resume=true"])
    assert result.exit_code == 0, result.output
    resumed = pd.read_csv(out / "rewards.csv")
    assert list(resumed["step"]) == list(range(80))
    np.testing.assert_allclose(resumed["reward"].to_numpy(), full["reward"].to_numpy(), rtol=1e-5, atol=1e-7)


def test_a_run_begun_before_the_validation_columns_resumes_with_them(tmp_path, trained):
    _, full = trained
    out, first = run_train(tmp_path, "old", "profile.episodes=1")
    (out / "rewards.csv").write_text("step,a column of another file\n0,1\n")
    refused = runner.invoke(app, ["train", *TRAIN, f"output_dir={out}", "resume=true"])
    assert refused.exit_code == 2 and "rewards.csv" in refused.output and "Traceback" not in refused.output
    old = first.drop(columns=["validation_bps_hz", "validation_over_reference"])  # rewards.csv before they came
    old.to_csv(out / "rewards.csv", index=False)
    result = runner.invoke(app, ["train", *TRAIN, f"output_dir={out}", "resume=true"])
    assert result.exit_code == 0, result.output
    resumed = pd.read_csv(out / "rewards.csv")
    assert list(resumed.columns) == list(full.columns)
    assert list(resumed["step"]) == list(range(80))
    np.testing.assert_allclose(resumed["reward"].to_numpy(), full["reward"].to_numpy(), rtol=1e-5, atol=1e-7)


@pytest.mark.slow
def test_reward_rises_over_training_at_the_fig3_size(tmp_path):
    out = tmp_path / "fig3"
    args = [
        "train",
        "system=fig3",
        "profile.episodes=1",
        "profile.steps_per_episode=400",
        "profile.checkpoint_every=400",
    ]
    result = runner.invoke(app, [*args, f"output_dir={out}"])
    assert result.exit_code == 0, result.output
    rewards = pd.read_csv(out / "rewards.csv")["reward"].to_numpy()
    assert rewards[-50:].mean() > 1.5 * rewards[:50].mean()


def test_train_refuses_bad_runs(tmp_path, trained):
    shutil.copytree(trained[0], tmp_path / "done")
    again = runner.invoke(app, ["train", *TRAIN, f"output_dir={tmp_path / 'done'}"])
    assert again.exit_code == 2 and "already holds a training run" in again.output
    other = runner.invoke(app, ["train", *TRAIN, "elements=16", f"output_dir={tmp_path / 'done'}", "resume=true"])
    assert other.exit_code == 2 and "made for" in other.output
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "checkpoint.pt").write_bytes(b"garbage")
    broken = runner.invoke(app, ["train", *TRAIN, f"output_dir={tmp_path / 'bad'}", "resume=true"])
    assert broken.exit_code == 2 and "not a ristool checkpoint" in broken.output


def test_evaluate_ddpg_writes_feasible_solutions_and_loads_checkpoints(tmp_path, trained):
    for name, extra in (("fresh", []), ("warm", [f"method.checkpoint={trained[0] / 'checkpoint.pt'}"])):
        out = tmp_path / name
        args = ["evaluate", *SMALL, "profile.steps_per_episode=20", "profile.realizations=3", f"output_dir={out}"]
        result = runner.invoke(app, [*args, *extra])
        assert result.exit_code == 0, result.output
        metrics = pd.read_csv(out / "metrics.csv")
        with np.load(out / "solution.npz") as data:
            np.testing.assert_allclose(np.abs(data["theta1"]), 1.0, atol=1e-5)
            np.testing.assert_allclose(np.abs(data["theta2"]), 1.0, atol=1e-5)
        np.testing.assert_allclose(metrics["power_w"], metrics["pt_w"], rtol=1e-5)
        assert (metrics["sum_rate_bps_hz"] > 0).all()


def test_resume_after_sigkill_gives_the_uninterrupted_curve(tmp_path):
    """Kill `ristool train` with SIGKILL at several moments, resume each time; the curve equals one uninterrupted run."""
    args = [*TRAIN, "profile.checkpoint_every=7"]  # two episodes of 40 steps
    _, reference = run_train(tmp_path, "reference", "profile.checkpoint_every=7")
    out = tmp_path / "killed"
    # kill soon after these many rows are on disk (checkpoints every 7 steps): a fresh run in episode 0, then the
    # resumed run after it crossed into episode 1; the last run resumes in the middle of episode 1
    curve = train_killed_and_resumed(args, out, kill_at_rows=(14, 49))
    assert list(curve["step"]) == list(range(80))
    np.testing.assert_allclose(curve["reward"].to_numpy(), reference["reward"].to_numpy(), rtol=1e-5, atol=1e-7)
    leftovers = [p.name for p in out.iterdir() if p.name.startswith(".")]
    assert not leftovers, leftovers


TINY = ["antennas=2", "users=1", "elements=8", "hop=1", "profile.steps_per_episode=2000"]


def test_ddpg_beats_random_phases_on_a_small_seeded_case(tmp_path):
    rates = {}
    for method in ("random", "ddpg"):
        out = tmp_path / method
        result = runner.invoke(
            app, ["evaluate", f"method={method}", *TINY, "profile.realizations=4", f"output_dir={out}"]
        )
        assert result.exit_code == 0, result.output
        rates[method] = pd.read_csv(out / "metrics.csv")["sum_rate_bps_hz"].mean()
    assert rates["ddpg"] > rates["random"]


def test_reward_rises_over_training_on_a_small_seeded_case(tmp_path):
    """Table I's agent, trained on four seeded channels of the tiny case for 500 steps each: its reward rises from
    the first 100 steps to the last 250 by a tenth of manifold's rate on the same channel (each run's
    reference_bps_hz), on average over the seeds, and ends above half of it. One seed's curve is chaotic
    (its verdict would turn on BLAS's summation order, that is on the thread count); the mean over four is not:
    measured on seeds 0-7 with one and two threads, the gain of four seeds averages 0.15-0.27."""
    gains, ends = [], []
    for seed in range(4):
        out = tmp_path / f"seed{seed}"
        args = ["train", *TINY, "profile.steps_per_episode=500", "profile.episodes=1", "profile.checkpoint_every=500"]
        result = runner.invoke(app, [*args, f"seed={seed}", f"output_dir={out}"])
        assert result.exit_code == 0, result.output
        rows = pd.read_csv(out / "rewards.csv")
        assert len(rows) == 500
        fraction = (rows["reward"] / rows["reference_bps_hz"]).to_numpy()  # one episode: one reference
        gains.append(fraction[-250:].mean() - fraction[:100].mean())
        ends.append(fraction[-250:].mean())
    assert np.mean(gains) >= 0.1, gains
    assert np.mean(ends) >= 0.5, ends


def test_tensorboard_logger(tmp_path):
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        result = runner.invoke(app, ["train", *TRAIN, "logger=tb", f"output_dir={tmp_path / 'tb'}"])
        assert result.exit_code == 2 and "tensorboard package is not installed" in result.output
        return
    out, _ = run_train(tmp_path, "tb", "logger=tb")
    assert list((out / "tb").glob("events.out.tfevents.*"))


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a GPU: the same code runs in the CPU tests")
def test_a_training_step_never_waits_for_the_gpu():
    """On a GPU, a DDPG step (act, reward, store, sample, update) makes no host-device synchronisation."""
    from ristool.bench.timing import channels_for
    from ristool.config.compose import load_config
    from ristool.rl.learners import DdpgLearner
    from ristool.rl.loop import run_episode

    device = torch.device("cuda")
    overrides = ["system=fig3", "device=cuda", "profile.realizations=1"]
    cfg = load_config([*overrides, "method=ddpg"])
    channels = channels_for(overrides, device)
    learner = DdpgLearner(cfg.method, channels, 100, torch.Generator().manual_seed(0))
    losses = []
    try:
        for step in run_episode(learner, channels, 40):
            if step.episode_step == 19:
                torch.cuda.set_sync_debug_mode("error")  # from the 21st step on, any synchronisation raises
            losses.append(step.losses)
    finally:
        torch.cuda.set_sync_debug_mode("default")
    assert (learner.agent.buffer.size, learner.agent.updates, len(losses)) == (40, 25, 40)
    assert learner.best_action.device.type == "cuda" and torch.isfinite(torch.stack(losses)).all()


def test_the_agent_draws_its_networks_from_its_generator_and_leaves_torchs_alone():
    from ristool.rl.agent import DdpgAgent

    cfg = load_config(["method=ddpg", "system=fig3", "profile.realizations=1"])
    layout = Layout.of(Channels.from_set(draw_channels(cfg), torch.device("cpu"), torch.complex64))
    torch.manual_seed(123)
    before = torch.get_rng_state()

    def agent(seed: int) -> DdpgAgent:
        return DdpgAgent(cfg.method, layout, 10, 1, torch.device("cpu"), torch.Generator().manual_seed(seed))

    a, b, c = agent(5), agent(5), agent(6)
    assert torch.equal(torch.get_rng_state(), before)
    weights = [torch.cat([p.detach().flatten() for p in x.actor.parameters()]) for x in (a, b, c)]
    assert torch.equal(weights[0], weights[1]) and not torch.equal(weights[0], weights[2])


def test_a_layer_starts_as_torchs_own_linear_layer_seeded_the_same():
    """The networks' weights are those nn.Linear draws after torch.manual_seed, so runs from before the agent
    stopped reseeding torch's generator reproduce."""
    from ristool.rl.networks import _linear

    for bias in (True, False):
        ours = _linear(7, 5, torch.Generator().manual_seed(11), bias=bias)
        with torch.random.fork_rng():
            torch.manual_seed(11)
            theirs = torch.nn.Linear(7, 5, bias=bias)
        assert torch.equal(ours.weight, theirs.weight)
        assert (ours.bias is None) == (theirs.bias is None) and (
            ours.bias is None or torch.equal(ours.bias, theirs.bias)
        )


def test_resuming_a_finished_run_reports_the_same_summary(tmp_path):
    from ristool.jobs.train import train

    overrides = [*TRAIN, f"output_dir={tmp_path / 'run'}", "method.reference=random"]
    first = train(load_config(overrides, job="train"), overrides).summary
    again = train(load_config([*overrides, "resume=true"], job="train"), overrides).summary
    assert 0 < float(first["final_over_initial"]) < 10 and 0 < float(first["final_over_reference"]) < 10
    assert again == first


def test_the_diagnosis_probes_pair_each_ris_element_as_the_output_layer_does():
    """On a chain of two RISs of unequal size, `tangent` leaves no component of a gradient along F' or along any
    element's unit theta (reading the phases as two rows (Re | Im) of all RISs pairs Re theta_1 with Re theta_2
    instead), keeps what is tangent as it is, and `saturation` reads each RIS's pairs (not N_1-sized blocks)."""
    from ristool.rl.agent import DdpgAgent
    from ristool.rl.diagnostics import raw_action, saturation, tangent

    layout = Layout(antennas=2, users=2, elements=(3, 5), links=("W", "H1", "H2", "G2"), channel_dim=0)
    generator = torch.Generator().manual_seed(0)
    a = project(torch.randn(1, layout.action_dim, generator=generator, dtype=torch.float64), layout)[0]
    g = torch.randn(layout.action_dim, generator=generator, dtype=torch.float64)
    t = tangent(g, a, layout)
    P = layout.precoder_dim
    assert float(t[:P] @ a[:P]) == pytest.approx(0.0, abs=1e-12)
    _, moved = action_to_solution(t[None], layout, 1.0, torch.complex128)
    _, unit = action_to_solution(a[None], layout, 1.0, torch.complex128)
    for m, u in zip(moved, unit, strict=True):
        np.testing.assert_allclose((m * u.conj()).real.numpy(), 0.0, atol=1e-12)
    torch.testing.assert_close(tangent(t, a, layout), t)
    assert float(g @ t) == pytest.approx(float(t @ t))  # an orthogonal projection

    cfg = load_config(["method=ddpg"]).method
    agent = DdpgAgent(cfg, layout, 10, 1, torch.device("cpu"), torch.Generator().manual_seed(1))
    previous = project(torch.randn(4, layout.action_dim, generator=generator), layout)
    features = torch.zeros(4, 0)
    raw = raw_action(agent, previous, features)
    pairs = [raw[:, P : P + 6].reshape(4, 2, 3), raw[:, P + 6 :].reshape(4, 2, 5)]
    modulus = torch.cat([p.norm(dim=1) for p in pairs], -1).mean()
    assert saturation(agent, previous, features) == pytest.approx(
        (float(raw[:, :P].norm(dim=-1).mean()), float(modulus))
    )
