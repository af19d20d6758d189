"""The learners the episode loop (`rl.loop`) steps: each begins an episode on a channel, takes a step (its
reward [P] and losses [2] on the device), ends the episode, holds the best action it has evaluated, and writes and
reads its checkpoint.

    DdpgLearner        Algorithm 1 (method=ddpg, ddpg_hybrid): one `rl.rollout.rollout_step` a step,
                       one reward evaluation a step per episode (and one for the episode's initial action)
    PopulationLearner  method=es (`rl.es_search`): one ES step a step, P + 1 reward evaluations
                       (and one per starting candidate)
    PolicyLearner      method=unfolded (`rl.unfolded_training`): one Adam step a step on the sum rate's gradient over a
                       minibatch of the episode's pool (B rates evaluated), every `validate_every` steps its
                       fraction of the reference on held-out draws

A step's reward is the rate of the action the learner stands on: DDPG's exploring action, ES's current phases,
the policy's mean rate on its minibatch. P episodes are played side by side: R channel realizations (a learner
method in `ristool evaluate`), or one realization (`ristool train`), for DDPG optionally `copies` times over; the
policy's episode is a pool of fresh draws (`training_data`).

A new learner implements `Learner` and is made by `make_learner` from its config.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import astuple, dataclass, replace
from pathlib import Path
from typing import Protocol

import torch

from ristool.beamforming.unfolded_layers import Decision
from ristool.channels.channel_set import Channels
from ristool.channels.draw import episode_channels
from ristool.config.schema import DdpgConfig, EsConfig, RootConfig, UnfoldedConfig
from ristool.errors import RistoolError
from ristool.rl.agent import DdpgAgent
from ristool.rl.checkpoint import TrainingState, check_compatible, checkpoint_payload, trained_networks
from ristool.rl.env import make_env
from ristool.rl.es_search import START_CANDIDATES, PopulationSearch
from ristool.rl.rollout import Episodes, begin_episodes, rollout_step
from ristool.rl.spaces import Layout
from ristool.rl.unfolded_training import UnfoldedPolicy, policy_loss, training_pool, validation_draws


class Learner(Protocol):
    start_evaluations: int  # reward evaluations before the first step of an episode
    evaluations_per_step: int  # per episode

    def load(self, state: dict, path: Path) -> None: ...
    def begin_episode(self, channels: Channels, run: TrainingState) -> None: ...
    def step(self, run: TrainingState) -> tuple[torch.Tensor, torch.Tensor]: ...
    def end_episode(self) -> None: ...
    def payload(self, run: TrainingState) -> dict: ...
    def best_rate(self) -> float: ...  # the best sum rate among the episode's evaluated actions so far
    def initial_rate(self) -> torch.Tensor: ...  # [P] the rate of each episode's start (learning off)
    def solution(self) -> Decision[torch.Tensor]: ...  # the best action: F [P, M, K] and thetas
    def validation(self) -> Validated: ...  # the latest measure on held-out draws (NaN where none is taken)


@dataclass(frozen=True)
class Validated:
    """A learner's latest measure on held-out draws: its mean sum rate there (bit/s/Hz), the reference's, and the
    mean over the draws of its fraction of the reference's; NaN where it takes none (Algorithm 1's agents, es)."""

    rate_bps_hz: float = math.nan
    reference_bps_hz: float = math.nan
    over_reference: float = math.nan


@dataclass(frozen=True)
class HeldOut:
    """Held-out draws and `method.reference`'s sum rates [V] on them (None: no reference)."""

    channels: Channels
    reference: torch.Tensor | None


@dataclass(frozen=True)
class TrainingData:
    """What `ristool train` gives a learner: the channels of episode e, and the held-out draws it is validated on."""

    episode: Callable[[int], Channels]
    held_out: HeldOut | None = None


def training_data(
    cfg: RootConfig, device: torch.device, reference_rates: Callable[[Channels], torch.Tensor] | None
) -> TrainingData:
    """Algorithm 1's agents and es play one fresh draw an episode (`episode_channels`); the unfolded policy an
    episode's pool of fresh draws (`rl.unfolded_training.training_pool`), validated on its held-out draws with
    `reference_rates` on them (None: no reference)."""
    if isinstance(cfg.method, UnfoldedConfig):
        held_out = validation_draws(cfg, device)
        reference = reference_rates(held_out) if reference_rates is not None else None
        return TrainingData(lambda e: training_pool(cfg, e, device), HeldOut(held_out, reference))
    return TrainingData(lambda e: episode_channels(cfg, e, device))


def make_learner(
    cfg: DdpgConfig | EsConfig | UnfoldedConfig,
    channels: Channels,
    steps_per_episode: int,
    generator: torch.Generator,
    held_out: HeldOut | None = None,
) -> Learner:
    """The learner of `cfg`'s method, made for the system of `channels` (the policy: validated on `held_out`)."""
    if isinstance(cfg, UnfoldedConfig):
        return PolicyLearner(cfg, steps_per_episode, generator, held_out)
    if isinstance(cfg, EsConfig):
        return PopulationLearner(cfg, channels, generator)
    return DdpgLearner(cfg, channels, steps_per_episode, generator)


class DdpgLearner:
    """Algorithm 1 on P = R episodes side by side (R = channels' realizations), or, with `copies` > 1 and one
    realization, on that many copies of it (P exploratory actions a step in the buffer: DDPG given a population
    learner's evaluations per step). `online=False` plays the policy frozen: no exploration noise, no updates."""

    start_evaluations = 1

    def __init__(
        self,
        cfg: DdpgConfig,
        channels: Channels,
        steps: int,
        generator: torch.Generator,
        copies: int = 1,
        online: bool = True,
    ) -> None:
        self.cfg, self.generator, self.copies, self.online = cfg, generator, copies, online
        self.evaluations_per_step = copies
        self.layout = make_env(cfg, channels).layout
        parallel = channels.shape[0] * copies
        # a frozen policy stores no transition: the smallest buffer (the default one, of one slot per step, would
        # hold 100,000 channel features at one step an episode: 15 GB on Fig. 2's two hops)
        agent_cfg = cfg if online else replace(cfg, buffer_size=cfg.batch_size)
        self.agent = DdpgAgent(agent_cfg, self.layout, steps, parallel, channels.W.device, generator)
        self.episodes: Episodes | None = None

    def load(self, state: dict, path: Path) -> None:
        check_compatible(state, self.layout, self.cfg, path)
        self.agent.load_state_dict(state["agent"])

    def start_from(self, path: Path) -> None:
        """The networks of a trained run's checkpoint (`method.checkpoint`), refused if made for another setup."""
        state = trained_networks(path)
        check_compatible(state, self.layout, self.cfg, path)
        self.agent.load_networks(state["agent"])

    def begin_episode(self, channels: Channels, run: TrainingState) -> None:
        """A new episode on `channels`, or the resumed one (`run` holds its previous action, slot, initial rate)."""
        resumed = run.episode_step > 0 and run.previous is not None
        if self.copies > 1:
            channels = channels.map(lambda link: link.expand(self.copies, *link.shape[1:]))
        self.episodes = begin_episodes(
            self.agent,
            make_env(self.cfg, channels),
            self.generator,
            run.previous if resumed else None,
            run.slot if resumed else None,
            run.initial_rate if resumed else None,
        )
        run.slot, run.initial_rate = self.episodes.slots, self.episodes.initial_rate
        self.best = self.episodes.initial_rate.clone()
        self.best_action = self.episodes.previous.clone()

    def step(self, run: TrainingState) -> tuple[torch.Tensor, torch.Tensor]:
        assert self.episodes is not None
        action, reward, update_losses = rollout_step(self.agent, self.episodes, self.online, self.online)
        run.previous = self.episodes.previous
        rate = reward if not self.cfg.penalty else self.episodes.env.rate(action)
        better = rate > self.best
        self.best = torch.where(better, rate, self.best)
        self.best_action = torch.where(better[:, None], action, self.best_action)
        losses = torch.stack(update_losses) if update_losses is not None else reward.new_zeros(2)
        return reward, losses

    def end_episode(self) -> None:
        self.agent.end_episode()

    def best_rate(self) -> float:
        return float(self.best.max())

    def initial_rate(self) -> torch.Tensor:
        assert self.episodes is not None
        return self.episodes.initial_rate

    def solution(self) -> Decision[torch.Tensor]:
        assert self.episodes is not None
        F, thetas, _ = self.episodes.env.solution(self.best_action)
        return Decision(F, thetas)

    def payload(self, run: TrainingState) -> dict:
        return checkpoint_payload(
            self.agent.state_dict(), self.cfg.name, self.layout, run, hidden=list(self.cfg.hidden)
        )

    def validation(self) -> Validated:
        return Validated()


class PopulationLearner:
    """method=es on P = R episodes side by side (`rl.es_search.PopulationSearch`)."""

    evaluations_per_step: int

    def __init__(
        self,
        cfg: EsConfig,
        channels: Channels,
        generator: torch.Generator,
        start: list[torch.Tensor] | None = None,
        per_realization: list[torch.Generator] | None = None,
    ) -> None:
        """`per_realization`: one generator a realization for the population's draws (an evaluation's, so that a
        realization's search is the same among any others), instead of `generator` (a training run's, whose
        state its checkpoints carry)."""
        self.cfg, self.generator, self.start = cfg, generator, start
        self.per_realization = per_realization
        self.layout = Layout.of(channels, phases_only=True, channel_state=False)
        self.start_evaluations = len(START_CANDIDATES[cfg.start.value]) + (start is not None)
        self.evaluations_per_step = cfg.population + 1
        self.search: PopulationSearch | None = None
        self.saved: dict | None = None  # a resumed episode's search, until its channel is there

    def load(self, state: dict, path: Path) -> None:
        if state.get("learner") != self.cfg.name or state.get("layout") != self.layout.describe():
            raise RistoolError(
                f"checkpoint {path}: made for {state.get('learner', 'ddpg')} on {state.get('layout')}, "
                f"but this config has {self.cfg.name} on {self.layout.describe()}"
            )
        self.generator.set_state(state["agent"]["generator"])
        self.saved = state["agent"].get("search")

    def begin_episode(self, channels: Channels, run: TrainingState) -> None:
        if run.episode_step > 0 and self.saved is not None:
            self.search = PopulationSearch.from_state(self.cfg, channels, self.saved)
        else:
            self.search = PopulationSearch.begin(self.cfg, channels, self.start)
        self.saved = None
        run.initial_rate = self.search.initial_rate

    def step(self, run: TrainingState) -> tuple[torch.Tensor, torch.Tensor]:
        reward = self._search().step(self.generator if self.per_realization is None else self.per_realization)
        return reward, reward.new_zeros(2)

    def end_episode(self) -> None:
        """Nothing decays between episodes; the search stays for `solution` until the next one begins."""

    def _search(self) -> PopulationSearch:
        assert self.search is not None, "no episode begun"
        return self.search

    def best_rate(self) -> float:
        return float(self._search().best_rate.max())

    def initial_rate(self) -> torch.Tensor:
        return self._search().initial_rate

    def solution(self) -> Decision[torch.Tensor]:
        F, thetas = self._search().solution()
        return Decision(F.detach(), [t.detach() for t in thetas])

    def payload(self, run: TrainingState) -> dict:
        search = self.search.state_dict() if self.search is not None and run.episode_step > 0 else None
        return checkpoint_payload(
            {"generator": self.generator.get_state(), "search": search}, self.cfg.name, self.layout, run
        )

    def validation(self) -> Validated:
        return Validated()


class PolicyLearner:
    """method=unfolded trained over pools of fresh draws: each step one Adam step on `rl.unfolded_training.policy_loss`
    over a minibatch of `batch_size` draws of the episode's pool (sampled with the learner's generator), its
    reward the minibatch's mean sum rate; before the first step (the neutral coefficients), every `validate_every`
    steps of the run and at each episode's last, the policy's rates on the held-out draws. The policy's coefficients hold for every system size (they act per
    layer, not per element or user), so its checkpoint records the layout it was trained on without requiring it."""

    start_evaluations = 0

    def __init__(
        self, cfg: UnfoldedConfig, steps_per_episode: int, generator: torch.Generator, held_out: HeldOut | None
    ) -> None:
        self.cfg, self.steps_per_episode, self.generator, self.held_out = cfg, steps_per_episode, generator, held_out
        self.evaluations_per_step = cfg.batch_size
        self.policy = UnfoldedPolicy(cfg.layers, cfg.start_sweeps)
        self.optimiser = torch.optim.Adam(self.policy.parameters(), lr=cfg.lr)
        self.pool: Channels | None = None
        self.best = -math.inf
        self.initial = torch.zeros(1)
        self.validated = self._validate()  # the untrained layers': the curve's start, before the first step

    def load(self, state: dict, path: Path) -> None:
        made_for = (state.get("learner"), state.get("layers"), state.get("start_sweeps"))
        if made_for != (self.cfg.name, self.cfg.layers, self.cfg.start_sweeps):
            raise RistoolError(
                f"checkpoint {path}: made for {made_for[0]} with layers={made_for[1]} and start_sweeps={made_for[2]}, "
                f"but this config has {self.cfg.name} with layers={self.cfg.layers} and "
                f"start_sweeps={self.cfg.start_sweeps}"
            )
        agent = state["agent"]
        self.policy.load_state_dict({"coefficients": agent["coefficients"]})
        self.optimiser.load_state_dict(agent["optimiser"])
        self.generator.set_state(agent["generator"])
        self.validated = Validated(*agent["validated"])

    def begin_episode(self, channels: Channels, run: TrainingState) -> None:
        """The episode's pool; its rate with the neutral coefficients (learning off) is the episode's start."""
        self.pool = channels
        with torch.no_grad():
            untrained = UnfoldedPolicy(self.cfg.layers, self.cfg.start_sweeps).sum_rates(channels).mean()
        self.initial = untrained.reshape(1)
        run.initial_rate = self.initial

    def step(self, run: TrainingState) -> tuple[torch.Tensor, torch.Tensor]:
        assert self.pool is not None, "no episode begun"
        R = self.pool.shape[0]
        index = torch.randint(R, (self.cfg.batch_size,), generator=self.generator).to(self.pool.W.device)
        rates = self.policy.sum_rates(self.pool.map(lambda link: link[index]))
        loss = policy_loss(rates)
        self.optimiser.zero_grad()
        loss.backward()
        self.optimiser.step()
        reward = rates.detach().mean()
        self.best = max(self.best, float(reward))
        step = run.episode * self.steps_per_episode + run.episode_step
        if (step + 1) % self.cfg.validate_every == 0 or run.episode_step + 1 == self.steps_per_episode:
            self.validated = self._validate()
        return reward.reshape(1), torch.stack([loss.detach(), loss.new_zeros(())])

    def _validate(self) -> Validated:
        if self.held_out is None:
            return Validated()
        with torch.no_grad():
            rates = self.policy.sum_rates(self.held_out.channels).double()
        reference = self.held_out.reference
        if reference is None:
            return Validated(float(rates.mean()))
        reference = reference.double().to(rates.device)
        fractions = torch.where(reference > 0, rates / reference.clamp_min(1e-300), math.nan)
        return Validated(float(rates.mean()), float(reference.mean()), float(fractions.nanmean()))

    def end_episode(self) -> None:
        """Nothing decays between episodes."""

    def best_rate(self) -> float:
        return self.best

    def initial_rate(self) -> torch.Tensor:
        return self.initial

    def solution(self) -> Decision[torch.Tensor]:
        """The policy's decision on every draw of the episode's pool."""
        assert self.pool is not None, "no episode begun"
        with torch.no_grad():
            return self.policy.decide(self.pool)

    def validation(self) -> Validated:
        return self.validated

    def coefficients(self) -> torch.Tensor:
        """The learned coefficients [L + 1, 4, 2] (`beamforming.unfolded_layers.PARAMETERS`)."""
        return self.policy.coefficients.detach().cpu()

    def payload(self, run: TrainingState) -> dict:
        agent = {
            "coefficients": self.coefficients(),
            "optimiser": self.optimiser.state_dict(),
            "generator": self.generator.get_state(),
            "validated": list(astuple(self.validated)),
        }
        layout = self.pool and Layout.of(self.pool, phases_only=True, channel_state=False)
        return {
            "agent": agent,
            "learner": self.cfg.name,
            "layers": self.cfg.layers,
            "start_sweeps": self.cfg.start_sweeps,
            "layout": layout.describe() if layout else None,
            **run.payload(),
        }
