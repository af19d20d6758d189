"""Learning tests that can fail: the improved agent (method=ddpg_hybrid) must learn the RIS phases of a small
Fig. 2-like system, beating its own initial action and random phases by a margin, within a few hundred steps.
Seeded and deterministic; the thresholds are requirements, not measured values (docs/ablation.md has those)."""

from __future__ import annotations

import pandas as pd
import pytest
import torch
from typer.testing import CliRunner

from ristool.channels.channel_set import Channels
from ristool.channels.draw import draw_channels
from ristool.cli import app
from ristool.config.compose import load_config
from ristool.errors import RistoolError
from ristool.methods import get_method
from ristool.rl.checkpoint import check_compatible
from ristool.rl.env import BatchedEnv, phases_precoder
from ristool.rl.spaces import Layout
from ristool.system_model import effective_channel, sum_rate

# one hop of 32 elements at 10 m: the phases carry a large part of the sum rate; 5 draws, since a mean of 3 moved
# by 0.04 when the draws became per realization (0.848 on the new first three, 0.866 on five, 0.885 on eight)
SMALL = ["system=fig2", "antennas=4", "users=2", "elements=32", "hop=1", "distance=10", "profile.realizations=5"]
STEPS = 300
MARGIN = 0.08  # of manifold's sum rate
runner = CliRunner()


@pytest.fixture(scope="module")
def case() -> dict[str, torch.Tensor]:
    """Per-realization sum rates / manifold's, on the same draws: the agents, theta = 1 and random phases (both
    with the hybrid's closed-form F)."""
    cfg = load_config([*SMALL, "method=manifold"])
    channels = Channels.from_set(draw_channels(cfg), torch.device("cpu"), torch.complex64)

    def rate(method: str, overrides: list[str] = ()) -> torch.Tensor:
        mcfg = load_config([*SMALL, f"method={method}", *overrides]).method
        solution = get_method(method)(mcfg, channels, torch.Generator().manual_seed(0))
        h = effective_channel(channels.W, channels.H, channels.G, solution.thetas)
        return sum_rate(h, solution.F, channels.noise_w)

    def closed_form(thetas: list[torch.Tensor]) -> torch.Tensor:
        h = effective_channel(channels.W, channels.H, channels.G, thetas)
        hybrid = load_config([*SMALL, "method=ddpg_hybrid"]).method
        F = phases_precoder(h, channels.pt_w, channels.noise_w, hybrid.precoder.value, hybrid.wmmse_steps)
        return sum_rate(h, F, channels.noise_w)

    R = channels.shape[0]
    g = torch.Generator().manual_seed(1)
    ones = [torch.ones((R, h.shape[1]), dtype=channels.W.dtype) for h in channels.H]
    random = [
        torch.exp(2j * torch.pi * torch.rand((R, h.shape[1]), generator=g)).to(channels.W.dtype) for h in channels.H
    ]
    reference = rate("manifold")
    steps = [f"method.steps_per_episode={STEPS}"]
    return {
        "hybrid": rate("ddpg_hybrid", steps) / reference,
        "table1": rate("ddpg", steps) / reference,
        "initial": closed_form(ones) / reference,
        "random": closed_form(random) / reference,
    }


def test_the_improved_agent_beats_its_initial_action_and_random_phases(case):
    hybrid = case["hybrid"].mean()
    assert hybrid >= case["initial"].mean() + MARGIN, case
    assert hybrid >= case["random"].mean() + MARGIN, case
    assert bool((case["hybrid"] >= case["initial"]).all()), case  # never worse than where it starts


def test_the_improved_agent_reaches_85_percent_of_manifold_in_300_steps(case):
    assert case["hybrid"].mean() >= 0.85, case


def test_the_table1_agent_stays_below_the_improved_one(case):
    """What Table I as written reaches here: something (above a third of manifold), but less than the hybrid."""
    assert case["table1"].mean() >= 0.33, case
    assert case["table1"].mean() <= case["hybrid"].mean() - MARGIN, case


def test_a_later_episode_learns_as_well_as_the_first(tmp_path):
    """Training over two channels: with a fresh agent per channel the second is learnt like the first (the
    Table I agent's second episode stays near its start, docs/ablation.md)."""
    out = tmp_path / "run"
    args = ["train", *SMALL, "method=ddpg_hybrid", "profile.episodes=2", f"profile.steps_per_episode={STEPS}",
            f"profile.checkpoint_every={STEPS}", f"output_dir={out}"]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    rows = pd.read_csv(out / "rewards.csv")
    tail = rows[rows["episode_step"] >= STEPS - STEPS // 10]
    fraction = (tail.groupby("episode")["reward"].mean() / tail.groupby("episode")["reference_bps_hz"].first()).tolist()
    head = rows[rows["episode_step"] == 0]
    start = (head["reward"] / head["reference_bps_hz"]).tolist()
    assert len(fraction) == 2
    for first, last in zip(start, fraction, strict=True):
        assert last >= first + MARGIN / 2, (start, fraction)
    assert fraction[1] >= 0.8, fraction


def test_the_improved_agent_is_deterministic():
    cfg = load_config([*SMALL, "method=ddpg_hybrid", "method.steps_per_episode=60", "profile.realizations=1"])
    channels = Channels.from_set(draw_channels(cfg), torch.device("cpu"), torch.complex64)
    a, b = (get_method("ddpg_hybrid")(cfg.method, channels, torch.Generator().manual_seed(3)) for _ in range(2))
    assert torch.equal(a.F, b.F) and all(torch.equal(x, y) for x, y in zip(a.thetas, b.thetas, strict=True))


def test_method_ddpg_is_table1_with_every_option_off():
    cfg = load_config(["method=ddpg", "profile=paper"])
    m = cfg.method
    # Table I, written out: beta, mu_a, mu_c, tau_a = tau_c, lambda_a = lambda_c, D, W, U; Z and T (profile=paper)
    table1 = (m.gamma, m.actor_lr, m.critic_lr, m.tau, m.decay, m.buffer_size, m.batch_size, m.target_every)
    assert table1 == (0.99, 1e-3, 1e-3, 1e-3, 0.005, 100_000, 16, 1)
    assert (cfg.profile.episodes, cfg.profile.steps_per_episode, m.steps_per_episode) == (5000, 20000, 20000)
    # every option beyond Table I off (docs/model.md, "Beyond Table I")
    beyond = (m.precoder.value, m.residual_scale, m.actor_zero_init, m.fresh_per_episode, m.reward_normalisation.value)
    assert beyond == ("actor", 0.0, False, False, "none")
    td3 = (m.twin_critics, m.target_noise_std, m.policy_delay, m.updates_per_step, m.channel_state, m.penalty)
    assert td3 == (False, 0.0, 1, 1, True, 0.0)
    assert m.decay_mode.value == "weight_decay" and m.online


def test_a_checkpoint_of_another_architecture_is_refused(tmp_path):
    cfg = load_config([*SMALL, "method=ddpg_hybrid"])
    channels = Channels.from_set(draw_channels(cfg), torch.device("cpu"), torch.complex64)
    layout = BatchedEnv(channels, precoder="wmmse", channel_state=False).layout
    state = {"layout": layout.describe(), "hidden": list(cfg.method.hidden), "agent": {"actor": {}}}
    check_compatible(state, layout, cfg.method, tmp_path)
    with pytest.raises(RistoolError, match="twin_critics"):
        twin = load_config([*SMALL, "method=ddpg_hybrid", "method.twin_critics=true"]).method
        check_compatible(state, layout, twin, tmp_path)
    with pytest.raises(RistoolError, match="made for"):
        check_compatible(state, Layout.of(channels), cfg.method, tmp_path)
