r"""Measurements behind docs/ablation.md "Diagnosis": why the Table I agent learns nothing after its first channel,
and why it plateaus on the first one. Fig. 3 setting; one agent trained `--steps` on episode 0, then:

  carry-over: episode 1 for `--later` steps with (a) everything kept, (b) a fresh buffer only, (c) fresh
              networks and optimisers but the old buffer, (d) everything fresh; reward over the last tenth / manifold
  saturation: mean modulus of the actor's raw (pre-projection) RIS pairs and norm of its raw F, at the start and
              after episode 0 (the projection's Jacobian scales as 1 / modulus)
  dead units: fraction of the actor's hidden ReLUs that are zero on every state of a minibatch of episode 1
  channel:    ||mu(s_a, c_1) - mu(s_a, c_0)|| / ||mu(s_a, c_0)||, the policy's change when the channel changes
  critic:     cosine between the critic's action gradient dQ/da and the true reward gradient dr/da (autograd
              through the sum rate), at the noise-free action, in the constraint's tangent space
  previous:   ||mu(s_a', c) - mu(s_a, c)|| / ||s_a' - s_a|| for random s_a' (0: the policy ignores s_a)

    python -m ristool.bench diagnose --pt 30 --seed 0 --steps 2000 --later 1000
"""

from __future__ import annotations

import copy

import torch

from ristool.channels.channel_set import Channels
from ristool.channels.draw import episode_channels
from ristool.config.compose import load_config
from ristool.methods.base import reference_rate
from ristool.rl.agent import DdpgAgent
from ristool.rl.buffer import ReplayBuffer
from ristool.rl.diagnostics import (
    channel_sensitivity,
    critic_alignment,
    dead_fraction,
    previous_sensitivity,
    saturation,
)
from ristool.rl.env import make_env
from ristool.rl.learners import DdpgLearner
from ristool.rl.loop import run_episode
from ristool.rl.rollout import Episodes, begin_episodes
from ristool.rl.spaces import project
from ristool.timing import on_one_thread


def play(learner: DdpgLearner, channels: Channels, steps: int) -> tuple[torch.Tensor, Episodes]:
    """One episode through the shared loop: its rewards [T] and the episode as it ends."""
    rewards = torch.empty(steps)
    for step in run_episode(learner, channels, steps):
        rewards[step.episode_step] = step.reward[0]
    assert learner.episodes is not None
    return rewards, learner.episodes


@on_one_thread
def run(pt_w: float, seed: int, steps: int, later_steps: int, overrides: list[str]) -> None:
    """Print every measurement (Fig. 3, `pt_w`, `seed`, Table I's agent with `overrides`), on one thread."""
    cfg = load_config(["system=fig3", f"pt={pt_w}", f"seed={seed}", "method=ddpg", "device=cpu", *overrides])
    device = torch.device("cpu")
    generator = torch.Generator().manual_seed(seed)
    ch0, ch1 = episode_channels(cfg, 0, device), episode_channels(cfg, 1, device)
    ref0, ref1 = reference_rate(cfg, ch0, 0), reference_rate(cfg, ch1, 1)
    learner = DdpgLearner(cfg.method, ch0, steps, generator)
    agent = learner.agent
    start = begin_episodes(copy.deepcopy(agent), make_env(cfg.method, ch0), torch.Generator().manual_seed(0))
    sat0 = saturation(agent, start.previous, start.features)
    rewards0, ep0 = play(learner, ch0, steps)
    env0, env1 = ep0.env, make_env(cfg.method, ch1)
    tenth = max(1, steps // 10)
    print(f"episode 0: reward over the last tenth / manifold {float(rewards0[-tenth:].mean()) / ref0:.3f}")
    sat1 = saturation(agent, ep0.previous, ep0.features)
    print(f"saturation: raw |F| {sat0[0]:.2f} -> {sat1[0]:.2f}, raw RIS pair modulus {sat0[1]:.2f} -> {sat1[1]:.2f}")
    print(f"critic: cos(dQ/da, dr/da) at the policy's action {critic_alignment(agent, env0, ep0):+.3f}")
    print(f"previous: ||d mu|| / ||d s_a|| = {previous_sensitivity(agent, ep0, generator):.4f}")
    f1 = env1.features.float()
    print(f"channel: ||mu(s_a, c_1) - mu(s_a, c_0)|| / ||mu(s_a, c_0)|| = {channel_sensitivity(agent, ep0, f1):.4f}")
    batch = ep0.previous + 0.1 * torch.randn((64, ep0.previous.shape[1]), generator=generator)
    print(
        f"dead ReLUs (episode 1 states): {[round(x, 3) for x in dead_fraction(agent, project(batch, agent.layout), f1)]}"
    )

    def later(name: str, change) -> None:
        other = copy.deepcopy(learner)  # its agent and generator together
        change(other.agent)
        rewards, _ = play(other, ch1, later_steps)
        tail = max(1, later_steps // 10)
        print(
            f"episode 1, {name}: reward over the last tenth / manifold {float(rewards[-tail:].mean()) / ref1:.3f}"
            f" (first tenth {float(rewards[:tail].mean()) / ref1:.3f})",
            flush=True,
        )

    def fresh_buffer(a: DdpgAgent) -> None:
        a.buffer = ReplayBuffer(a.cfg.buffer_size, a.layout.action_dim, a.layout.channel_dim, later_steps, 1, device)

    def fresh_networks(a: DdpgAgent) -> None:
        buffer = a.buffer
        a.fresh()
        a.buffer = buffer

    later("everything kept", lambda a: None)
    later("fresh buffer only", fresh_buffer)
    later("fresh networks and optimisers, old buffer", fresh_networks)
    later("everything fresh", lambda a: a.fresh())
