r"""Probes of a learner as it stands, for the diagnosis of why Table I's agent stalls (`python -m ristool.bench
diagnose`, docs/ablation.md "Diagnosis"), the learners' ascent directions (`bench/learners.py`, part equal) and
the cost of one DDPG step (`make bench`):

    saturation     mean norm of the actor's raw (pre-projection) F' and mean modulus of each RIS element's raw
                   (Re, Im) pair (the projection's Jacobian scales as 1 / modulus)
    dead units     the share of each hidden ReLU layer's units that are zero on every state of a minibatch
    critic         cos(dQ/da, dr/da) at the noise-free action, both in the constraints' tangent space (`tangent`)
    sensitivity    how far the policy moves when its previous action, or the channel, changes
    ascent         cos between the direction a learner ascends and the true dr/dphi in the phases' angles
    step cost      flops of the agent's action and update; peak memory with a full replay buffer

The action's coordinates are read through `rl.spaces`' layout (`action_to_solution`, `solution_to_action`), so
that every RIS of a chain is paired as the output layer pairs it.
"""

from __future__ import annotations

from collections.abc import Iterator
from itertools import islice

import numpy as np
import torch

from ristool.channels.channel_set import Channels
from ristool.rl.agent import DdpgAgent
from ristool.rl.env import BatchedEnv
from ristool.rl.es_search import angles_to_thetas
from ristool.rl.learners import DdpgLearner, Learner, PopulationLearner
from ristool.rl.rollout import Episodes
from ristool.rl.spaces import Layout, action_to_solution, project, solution_to_action


def raw_action(agent: DdpgAgent, previous: torch.Tensor, features: torch.Tensor) -> torch.Tensor:
    """The actor's output [P, D_a] before the projection onto the constraints (buffer slot 0 for every state)."""
    agent.actor.eval()
    with torch.no_grad():
        return agent.actor.body(agent.actor.inp(previous, features, torch.zeros(len(previous), dtype=torch.long)))


def saturation(agent: DdpgAgent, previous: torch.Tensor, features: torch.Tensor) -> tuple[float, float]:
    """(mean ||F'|| of the raw action, mean modulus of a raw RIS pair over every element of every RIS)."""
    raw = raw_action(agent, previous, features)
    _, pairs = action_to_solution(raw, agent.layout, 1.0, raw.dtype.to_complex())  # a pair as Re + j Im
    modulus = torch.cat([pair.abs() for pair in pairs], -1) if pairs else raw[:, :0]
    return float(raw[:, : agent.layout.precoder_dim].norm(dim=-1).mean()), float(modulus.mean())


def dead_fraction(agent: DdpgAgent, previous: torch.Tensor, features: torch.Tensor) -> list[float]:
    """Per ReLU layer of the actor, the share of its units that are zero on every one of the states."""
    agent.actor.eval()
    out = []
    with torch.no_grad():
        x = agent.actor.inp(previous, features, torch.zeros(len(previous), dtype=torch.long))
        for layer in agent.actor.body:
            x = layer(x)
            if isinstance(layer, torch.nn.ReLU):
                out.append(float((x.amax(0) <= 0).float().mean()))
    return out


def tangent(g: torch.Tensor, a: torch.Tensor, layout: Layout) -> torch.Tensor:
    """g [D_a] without the components that the projection at the feasible action a [D_a] discards: the radial
    one of F' and, per RIS element, the one along its unit theta."""
    P = layout.precoder_dim
    f = a[:P] / a[:P].norm() if P else a[:0]
    precoder = g[:P] - (g[:P] @ f) * f
    dtype = g.dtype.to_complex()
    _, moved = action_to_solution(g[None], layout, 1.0, dtype)
    _, unit = action_to_solution(a[None], layout, 1.0, dtype)
    along = [m - (m * t.conj()).real * t for m, t in zip(moved, unit, strict=True)]
    return torch.cat([precoder, solution_to_action(None, along, 1.0)[0]])


def critic_alignment(agent: DdpgAgent, env: BatchedEnv, episodes: Episodes) -> float:
    """cos(dQ_1/da, dr/da) at the noise-free action of the first episode, both in the tangent space; dr/da by
    autograd through the environment's sum rate."""
    a = agent.act(episodes.previous, episodes.features, explore=False).detach().requires_grad_(True)
    (true_gradient,) = torch.autograd.grad(env.rate(a).sum(), a)
    true = tangent(true_gradient[0], a[0].detach(), agent.layout)
    a2 = a.detach().clone().requires_grad_(True)
    agent.critics[0].eval()
    q = agent.critics[0](episodes.previous, episodes.features, torch.zeros(1, dtype=torch.long), a2).sum()
    (learnt_gradient,) = torch.autograd.grad(q, a2)
    learnt = tangent(learnt_gradient[0], a2[0].detach(), agent.layout)
    return float(torch.nn.functional.cosine_similarity(true, learnt, dim=0))


def previous_sensitivity(agent: DdpgAgent, episodes: Episodes, generator: torch.Generator) -> float:
    """||mu(s_a', c) - mu(s_a, c)|| / ||s_a' - s_a|| for a random feasible s_a' near s_a (0: the policy ignores
    its previous action)."""
    prev = episodes.previous
    other = project(prev + 0.3 * torch.randn(prev.shape, generator=generator), agent.layout)
    a = agent.act(prev, episodes.features, explore=False)
    b = agent.act(other, episodes.features, explore=False)
    return float((b - a).norm() / (other - prev).norm())


def channel_sensitivity(agent: DdpgAgent, episodes: Episodes, features: torch.Tensor) -> float:
    """||mu(s_a, c_1) - mu(s_a, c_0)|| / ||mu(s_a, c_0)||: the policy's change when the channel part of the
    state becomes `features` (0: the policy ignores the channel)."""
    with torch.no_grad():
        a0 = agent.act(episodes.previous, episodes.features, explore=False)
        a1 = agent.act(episodes.previous, features, explore=False)
    return float((a1 - a0).norm() / a0.norm())


def _cosine(a: torch.Tensor, b: torch.Tensor) -> float:
    return float(torch.nn.functional.cosine_similarity(a.double().reshape(-1), b.double().reshape(-1), dim=0))


def ascent_cosine(learner: Learner, channels: Channels, repeats: int = 8) -> tuple[float, float]:
    """Mean cosine, in the space of the RIS angles phi, between the direction the learner ascends and the true
    gradient dr/dphi of the sum rate with F held at the current phases' F (ES) or given by its closed form (DDPG):
    for ES its gradient estimate (one step's P perturbations; `repeats` draws), for DDPG the critic's dQ/dphi at
    the noise-free action mu(s) (a phases-only agent, method=ddpg_hybrid). Also the norm of that direction (0: the
    critic's action gradient has vanished)."""
    elements = [h.shape[1] for h in channels.H]
    if isinstance(learner, PopulationLearner):
        search = learner.search
        assert search is not None
        angles = search.angles.detach().clone().requires_grad_(True)
        channels.sum_rates(search.F.detach(), angles_to_thetas(angles, elements, channels.W.dtype)).sum().backward()
        probe = torch.Generator().manual_seed(12345)
        true = angles.grad
        assert true is not None
        estimates = [search.evaluate_population(probe)[0] for _ in range(repeats)]
        norms = [float(g.norm()) for g in estimates]
        return float(np.mean([_cosine(g, true) for g in estimates])), float(np.mean(norms))
    assert isinstance(learner, DdpgLearner) and learner.episodes is not None
    agent, episodes = learner.agent, learner.episodes
    previous, features = episodes.previous[:1], episodes.features[:1]
    action = agent.act(previous, features, explore=False).detach()
    _, thetas = action_to_solution(action, agent.layout, channels.pt_w, action.dtype.to_complex())
    angles = torch.cat([torch.atan2(t.imag, t.real) for t in thetas], -1).requires_grad_(True)

    def as_action(phi: torch.Tensor) -> torch.Tensor:
        """The phases-only action of the angles phi."""
        return solution_to_action(
            None, [torch.complex(p.cos(), p.sin()) for p in phi.split(elements, -1)], channels.pt_w
        )

    true = torch.autograd.grad(episodes.env.rate(as_action(angles)).sum(), angles)[0]
    agent.critics[0].eval()
    slots = torch.zeros(1, dtype=torch.long)
    q = agent.critics[0](previous, features, slots, as_action(angles)).sum()
    learnt = torch.autograd.grad(q, angles)[0]
    agent.critics[0].train()
    return _cosine(learnt, true), float(learnt.norm())


def step_flops(learner: DdpgLearner, played: Iterator[object]) -> float:
    """Flops of the agent's part of one step (the action, one minibatch update: forward and backward passes), as
    torch's flop counter counts them (2 per multiply-add); `played`, the learner's episode in the shared loop, is
    stepped until the buffer holds a minibatch."""
    from torch.utils.flop_counter import FlopCounterMode

    agent = learner.agent
    while not agent.ready():
        next(played)
    episodes = learner.episodes
    assert episodes is not None
    with FlopCounterMode(display=False) as counter:
        agent.act(episodes.previous, episodes.features, explore=True)
        agent.update()
    return float(counter.get_total_flops())


def full_buffer_peak_mib(learner: DdpgLearner, played: Iterator[object], steps: int = 30) -> float:
    """Peak resident memory (MiB) of this process after `steps` steps of `played` with the learner's replay
    buffer full (every page touched); run in a fresh process, it is the agent's."""
    import resource

    buffer = learner.agent.buffer
    for name in ("previous", "action", "reward", "slot", "features"):
        getattr(buffer, name).fill_(1)
    buffer.size = buffer.capacity
    for _ in islice(played, steps):
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
