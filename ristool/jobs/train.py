"""`ristool train`: Algorithm 1, or another learner. Z episodes of T steps, one channel realization per episode;
each step is one `rl.learners` step (DDPG: one action and one minibatch update; es: one ES step over P + 1
actions). Writes rewards.csv (one row per step, with the reward evaluations spent so far in the episode) and
checkpoints atomically so that `resume=true` continues.

The checkpoint holds the learner (DDPG: networks, optimisers, replay buffer; es: the search), the
random-generator state, step counters and the episode's current action. Each row of rewards.csv also holds
`method.reference`'s sum rate on that episode's channel (manifold by default), the line a learning curve is
judged against. rewards.csv is appended at every checkpoint, and the checkpoint records how many rows it covers:
a resumed run truncates the file to that count, so the curve has neither gaps nor repeated steps.
"""

from __future__ import annotations

import csv
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from tqdm import tqdm

from ristool.channels.channel_set import Channels
from ristool.channels.draw import draw_channels
from ristool.config.compose import require_learner
from ristool.config.schema import DdpgConfig, EsConfig, RootConfig
from ristool.errors import RistoolError
from ristool.io_atomic import atomic_write_text
from ristool.jobs.run_folder import config_document, default_run_dir
from ristool.methods.base import fraction_of, reference_sum_rates
from ristool.rl.checkpoint import TrainingState, load_checkpoint, save_checkpoint
from ristool.rl.learners import make_learner
from ristool.system_model import DTYPES, resolve_device

CHECKPOINT = "checkpoint.pt"
REWARDS = "rewards.csv"
COLUMNS = [
    "episode",
    "step",
    "episode_step",
    "reward",
    "average_reward",
    "pt_w",
    "seed",
    "reference_bps_hz",
    "evaluations",  # reward evaluations spent in the episode up to this step, its start's included
]
SYNC_EVERY = 50  # steps between reads of the device-side rewards and losses
REFERENCE_SEED_OFFSET = 104_729  # the reference method's generator: seed + this + episode


@dataclass
class Training:
    method: str
    run_dir: Path
    steps: int
    final_average_reward: float
    best_reward: float
    reference: str | None = None  # method.reference
    final_reference_bps_hz: float = math.nan  # its sum rate on the final episode's channel
    final_initial_bps_hz: float = math.nan  # the rate of the final episode's initial action (learning off)
    final_reward: float = math.nan  # the reward of the final step: the action the learner ends on
    evaluations: int = 0  # reward evaluations per episode, its start's included

    @property
    def summary(self) -> dict[str, object]:
        """What `ristool train` prints and a sweep's results table holds for a train job (rewards in bit/s/Hz):
        the final episode's average reward, the best, and the final average as a fraction of its own initial
        action's rate and (with a reference) of the reference method's on the same channel."""
        out: dict[str, object] = {
            "method": self.method,
            "steps": self.steps,
            "final_average_reward": self.final_average_reward,
            "best_reward": self.best_reward,
            "final_over_initial": fraction_of(self.final_average_reward, self.final_initial_bps_hz),
            "evaluations": self.evaluations,
        }
        if self.reference:
            out["reference"] = self.reference
            out["final_over_reference"] = fraction_of(self.final_average_reward, self.final_reference_bps_hz)
            out["final_reward_over_reference"] = fraction_of(self.final_reward, self.final_reference_bps_hz)
        out["run_dir"] = str(self.run_dir)
        return out


def episode_channels(cfg: RootConfig, episode: int, device: torch.device) -> Channels:
    return Channels.from_set(draw_channels(cfg, 1, stream=(episode,)), device, DTYPES[cfg.precision.value])


def reference_rate(cfg: RootConfig, channels: Channels, episode: int) -> float:
    """`method.reference`'s sum rate (bit/s/Hz) on the episode's channel, with its default settings; NaN if none."""
    name = cfg.method.reference
    if name is None:
        return float("nan")
    generator = torch.Generator().manual_seed(cfg.seed + REFERENCE_SEED_OFFSET + episode)
    return float(reference_sum_rates(name, channels, generator)[0])


def _append_rows(path: Path, rows: list[list[object]]) -> None:
    new = not path.exists()
    with open(path, "a", newline="") as f:
        writer = csv.writer(f)
        if new:
            writer.writerow(COLUMNS)
        writer.writerows(rows)
        f.flush()
        os.fsync(f.fileno())


def _truncate_rows(path: Path, rows: int) -> None:
    """Keep the header and the first `rows` data rows of rewards.csv (those a checkpoint covers)."""
    if not path.exists():
        return
    lines = path.read_text().splitlines(keepends=True)
    atomic_write_text(path, "".join(lines[: rows + 1]))


def tensorboard_writer(cfg: RootConfig, run_dir: Path) -> Any:
    """A TensorBoard SummaryWriter under run_dir/tb for logger=tb, else None."""
    if cfg.logger.value != "tb":
        return None
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        raise RistoolError("logger=tb: the tensorboard package is not installed (pip install 'ristool[tb]')") from None
    return SummaryWriter(log_dir=str(run_dir / "tb"))


def train(cfg: RootConfig, overrides: list[str]) -> Training:
    require_learner(cfg)
    mcfg: DdpgConfig | EsConfig = cfg.method
    device = resolve_device(cfg.device.value)
    run_dir = Path(cfg.output_dir) if cfg.output_dir else default_run_dir("train")
    checkpoint_path, rewards_path = run_dir / CHECKPOINT, run_dir / REWARDS
    resume = cfg.resume and checkpoint_path.is_file()
    if cfg.resume and not resume:  # killed before its first checkpoint, or never started: nothing to resume
        tqdm.write(
            f"resume=true: no finished {CHECKPOINT} in {run_dir}, so nothing to resume; starting afresh",
            file=sys.stderr,
        )
    if not cfg.resume and checkpoint_path.exists():
        raise RistoolError(f"output_dir {run_dir} already holds a training run; use resume=true or another output_dir")

    for stale in run_dir.glob(".*.tmp") if run_dir.is_dir() else []:
        stale.unlink(missing_ok=True)  # a temporary file of a write that a kill interrupted
    Z, T = cfg.profile.episodes, cfg.profile.steps_per_episode
    channels = episode_channels(cfg, 0, device)
    generator = torch.Generator().manual_seed(cfg.seed)
    learner = make_learner(mcfg, channels, T, generator)
    run = TrainingState()
    if resume:
        state = load_checkpoint(checkpoint_path)
        learner.load(state, checkpoint_path)
        run = TrainingState.from_payload(state, device)
        _truncate_rows(rewards_path, run.rows)
    else:
        run_dir.mkdir(parents=True, exist_ok=True)
        rewards_path.unlink(missing_ok=True)  # rows of a run killed before its first checkpoint: none is covered
        atomic_write_text(run_dir / "config.yaml", config_document(cfg, overrides, str(device)))

    # Per step, the reward and losses stay on the device; they are read every SYNC_EVERY steps and at each
    # checkpoint, so that a step never waits for a GPU. A non-finite value stops the run there, naming its step,
    # before its rows or a checkpoint are written: the last checkpoint stays good.
    writer = tensorboard_writer(cfg, run_dir)
    rows: list[list[object]] = []
    pending: list[tuple[list[object], torch.Tensor]] = []  # (row without reward and average, [reward, losses])

    def drain() -> None:
        if not pending:
            return
        values = torch.stack([v for _, v in pending]).double().cpu()
        for (meta, _), (r, *losses) in zip(pending, values.tolist(), strict=True):
            ep, step, ep_step = meta[0], meta[1], meta[2]
            if not all(math.isfinite(x) for x in (r, *losses)):  # a non-finite weight shows in the next loss
                raise RistoolError(
                    f"training diverged at episode {ep}, step {ep_step}: non-finite reward or loss "
                    f"(last checkpoint kept in {run_dir})"
                )
            run.reward_sum = r if ep_step == 0 else run.reward_sum + r
            run.best = max(run.best, r)
            run.last_reward = r
            average = run.reward_sum / (int(ep_step) + 1)  # type: ignore[call-overload]
            rows.append([*meta[:3], r, average, *meta[3:]])
            if writer is not None:
                writer.add_scalar("reward", r, step)
                writer.add_scalar("average_reward", average, step)
        pending.clear()

    def checkpoint() -> None:
        drain()
        _append_rows(rewards_path, rows)
        run.rows += len(rows)
        rows.clear()
        save_checkpoint(checkpoint_path, learner.payload(run))

    total = Z * T
    progress = tqdm(total=total, initial=run.episode * T + run.episode_step, desc="train", unit="step", disable=None)
    while run.episode < Z:
        episode = run.episode
        channels = episode_channels(cfg, episode, device)
        reference = reference_rate(cfg, channels, episode)
        learner.begin_episode(channels, run)
        assert run.initial_rate is not None
        run.last_reference_bps_hz, run.last_initial_bps_hz = reference, float(run.initial_rate[0])  # one read
        while run.episode_step < T:
            reward, losses = learner.step(run)
            step = episode * T + run.episode_step
            values = torch.cat([reward[:1].to(losses.dtype), losses])
            evaluations = learner.start_evaluations + (run.episode_step + 1) * learner.evaluations_per_step
            meta: list[object] = [episode, step, run.episode_step, channels.pt_w, cfg.seed, reference, evaluations]
            pending.append((meta, values))
            run.episode_step += 1
            progress.update(1)
            if (step + 1) % cfg.profile.checkpoint_every == 0:
                checkpoint()
            elif len(pending) >= SYNC_EVERY:
                drain()
        learner.end_episode()
        run.episode, run.episode_step, run.previous, run.slot, run.initial_rate = episode + 1, 0, None, None, None
    progress.close()
    checkpoint()
    if writer is not None:
        writer.close()
    average = run.reward_sum / T
    return Training(
        method=mcfg.name,
        run_dir=run_dir,
        steps=total,
        final_average_reward=average,
        best_reward=run.best,
        reference=mcfg.reference,
        final_reference_bps_hz=run.last_reference_bps_hz,
        final_initial_bps_hz=run.last_initial_bps_hz,
        final_reward=run.last_reward,
        evaluations=learner.start_evaluations + T * learner.evaluations_per_step,
    )
