"""The learners the episode loop (`rl.loop`) steps: each begins an episode on a channel, takes a step (its
reward [P] and losses [2] on the device), ends the episode, holds the best action it has evaluated, and writes and
reads its checkpoint.

    DdpgLearner        Algorithm 1 (method=ddpg, ddpg_hybrid): one `rl.rollout.rollout_step` a step,
                       one reward evaluation a step per episode (and one for the episode's initial action)
    PopulationLearner  method=es (`rl.population`): one ES step a step, P + 1 reward evaluations
                       (and one per starting candidate)

A step's reward is the rate of the action the learner stands on: DDPG's exploring action, ES's current phases.
P episodes are played side by side: R channel realizations (a learner method in `ristool evaluate`), or one
realization (`ristool train`), for DDPG optionally `copies` times over.

A new learner implements `Learner` and is made by `make_learner` from its config.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import torch

from ristool.channels.channel_set import Channels
from ristool.config.schema import DdpgConfig, EsConfig
from ristool.errors import RistoolError
from ristool.rl.agent import DdpgAgent
from ristool.rl.checkpoint import TrainingState, check_compatible, checkpoint_payload, load_checkpoint
from ristool.rl.env import make_env
from ristool.rl.population import START_CANDIDATES, PopulationSearch
from ristool.rl.rollout import Episodes, begin_episodes, rollout_step
from ristool.rl.spaces import Layout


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
    def solution(self) -> tuple[torch.Tensor, list[torch.Tensor]]: ...  # the best action: (F [P, M, K], thetas)


def make_learner(
    cfg: DdpgConfig | EsConfig, channels: Channels, steps_per_episode: int, generator: torch.Generator
) -> Learner:
    """The learner of `cfg`'s method, made for the system of `channels`."""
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
        self.agent = DdpgAgent(cfg, self.layout, steps, parallel, channels.W.device, generator)
        self.episodes: Episodes | None = None

    def load(self, state: dict, path: Path) -> None:
        check_compatible(state, self.layout, self.cfg, path)
        self.agent.load_state_dict(state["agent"])

    def start_from(self, path: Path) -> None:
        """The networks of a trained run's checkpoint (`method.checkpoint`), refused if made for another setup."""
        state = load_checkpoint(path)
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

    def solution(self) -> tuple[torch.Tensor, list[torch.Tensor]]:
        assert self.episodes is not None
        F, thetas, _ = self.episodes.env.solution(self.best_action)
        return F, thetas

    def payload(self, run: TrainingState) -> dict:
        return checkpoint_payload(
            self.agent.state_dict(), self.cfg.name, self.layout, run, hidden=list(self.cfg.hidden)
        )


class PopulationLearner:
    """method=es on P = R episodes side by side (`rl.population.PopulationSearch`)."""

    evaluations_per_step: int

    def __init__(self, cfg: EsConfig, channels: Channels, generator: torch.Generator) -> None:
        self.cfg, self.generator = cfg, generator
        self.layout = Layout.of(channels, phases_only=True, channel_state=False)
        self.start_evaluations = len(START_CANDIDATES[cfg.start.value])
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
            self.search = PopulationSearch.begin(self.cfg, channels)
        self.saved = None
        run.initial_rate = self.search.initial_rate

    def step(self, run: TrainingState) -> tuple[torch.Tensor, torch.Tensor]:
        reward = self._search().step(self.generator)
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

    def solution(self) -> tuple[torch.Tensor, list[torch.Tensor]]:
        F, thetas = self._search().solution()
        return F.detach(), [t.detach() for t in thetas]

    def payload(self, run: TrainingState) -> dict:
        search = self.search.state_dict() if self.search is not None and run.episode_step > 0 else None
        return checkpoint_payload(
            {"generator": self.generator.get_state(), "search": search}, self.cfg.name, self.layout, run
        )
