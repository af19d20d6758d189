r"""The one episode loop every learner runs: `ristool train`, the learner methods (`method=ddpg`, `ddpg_hybrid`,
`es` in `ristool evaluate`), the benchmarks and the diagnosis all iterate it.

    for each episode e (from `run.episode`, a resumed one from `run.episode_step`):
        learner.begin_episode(channels_of(e), run)        (the episode's start: its initial action, evaluated)
        for t < T:  reward, losses = learner.step(run)     (act, reward, store, update, keep the best)
                    yield Step(...)
        learner.end_episode()                              (per-episode schedules)

`run` (a `TrainingState`) is advanced before each yield, so a caller that checkpoints on a yielded step saves
the state after that step. What the caller does with the steps (rows, checkpoints, TensorBoard, marks of a
benchmark) is its own; the loop never reads a device value, so a step never waits for a GPU.

A new learner plugs in by implementing `rl.learners.Learner` (begin_episode, step, end_episode, solution, ...).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import torch

from ristool.channels.channel_set import Channels
from ristool.rl.checkpoint import TrainingState
from ristool.rl.learners import Learner


def evaluations_after(learner: Learner, steps: int) -> int:
    """Reward evaluations an episode has spent after `steps` steps: its start's, then the learner's per step."""
    return learner.start_evaluations + steps * learner.evaluations_per_step


@dataclass(frozen=True)
class Step:
    """One step the loop has played."""

    episode: int
    step: int  # over the run: episode * T + episode_step
    episode_step: int
    reward: torch.Tensor  # [P] on the device: the rate (reward) of the action the learner stands on
    losses: torch.Tensor  # [2] on the device: (critic, actor) of the step's last update; zeros without one
    evaluations: int  # reward evaluations spent in the episode so far, its start's included
    channels: Channels  # the episode's channel


def run_episodes(
    learner: Learner,
    channels_of: Callable[[int], Channels],
    steps: int,
    episodes: int = 1,
    run: TrainingState | None = None,
) -> Iterator[Step]:
    """Play episodes `run.episode` .. `episodes - 1` of `steps` steps each, episode e on `channels_of(e)`."""
    run = run if run is not None else TrainingState()
    while run.episode < episodes:
        channels = channels_of(run.episode)
        learner.begin_episode(channels, run)
        while run.episode_step < steps:
            reward, losses = learner.step(run)
            run.episode_step += 1
            yield Step(
                episode=run.episode,
                step=run.episode * steps + run.episode_step - 1,
                episode_step=run.episode_step - 1,
                reward=reward,
                losses=losses,
                evaluations=evaluations_after(learner, run.episode_step),
                channels=channels,
            )
        learner.end_episode()
        run.next_episode()


def run_episode(learner: Learner, channels: Channels, steps: int) -> Iterator[Step]:
    """One episode of `steps` steps on `channels` (one realization, or R played side by side)."""
    return run_episodes(learner, lambda _: channels, steps)


def play(learner: Learner, channels: Channels, steps: int) -> Learner:
    """Play one episode to its end (the learner methods' use: only the best action matters); returns `learner`."""
    for _ in run_episode(learner, channels, steps):
        pass
    return learner
