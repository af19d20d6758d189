"""`ristool train`: Algorithm 1, or another learner. Z episodes of T steps, one channel realization per episode;
each step is one `rl.learners` step (DDPG: one action and one minibatch update; es: one ES step over P + 1
actions). Writes rewards.csv (one row per step, with the reward evaluations spent so far in the episode) and
checkpoints atomically so that `resume=true` continues.

The checkpoint holds the learner (DDPG: networks, optimisers, the replay buffer's filled rows; es: the search), the
random-generator state, step counters and the episode's current action. Each row of rewards.csv also holds
`method.reference`'s sum rate on that episode's channel (manifold by default), the line a learning curve is
judged against. rewards.csv is appended at every checkpoint, and the checkpoint records how many rows it covers:
a resumed run truncates the file to that count, so the curve has neither gaps nor repeated steps.
"""

from __future__ import annotations

import csv
import io
import math
import os
import sys
from collections.abc import Callable
from dataclasses import astuple, dataclass, field, fields
from itertools import islice
from pathlib import Path
from typing import Any

import pandas as pd
import torch
import yaml
from tqdm import tqdm

from ristool.channels.channel_set import Channels
from ristool.channels.draw import episode_channels
from ristool.config.compose import require_learner, to_yaml
from ristool.config.schema import DdpgConfig, EsConfig, RootConfig, UnfoldedConfig
from ristool.errors import RistoolError
from ristool.io_atomic import atomic_write_text
from ristool.jobs.run_folder import config_document, default_run_dir, run_dir_of, run_files
from ristool.methods.base import REFERENCE_SEED_OFFSET, fraction_of, reference_rate, reference_sum_rates
from ristool.rl.checkpoint import TrainingState, load_checkpoint, save_checkpoint
from ristool.rl.learners import Learner, TrainingData, Validated, make_learner, training_data
from ristool.rl.loop import Step, evaluations_after, run_episodes
from ristool.system_model import resolve_device
from ristool.tables import read_table

CHECKPOINT = "checkpoint.pt"
REWARDS = "rewards.csv"
SYNC_EVERY = 50  # steps between reads of the device-side rewards and losses


@dataclass
class RewardRow:
    """One row of rewards.csv (its columns, in this order)."""

    episode: int
    step: int
    episode_step: int
    reward: float
    average_reward: float  # the episode's mean reward up to this step
    pt_w: float
    seed: int
    reference_bps_hz: float  # method.reference's sum rate on the episode's channel (the policy: on its held-out draws)
    evaluations: int  # reward evaluations spent in the episode up to this step, its start's included
    validation_bps_hz: float  # the policy's latest mean sum rate on its held-out draws (NaN for the others)
    validation_over_reference: float  # ... as the mean over those draws of its fraction of the reference's


COLUMNS = [f.name for f in fields(RewardRow)]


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
    validated: Validated = field(default_factory=Validated)  # the latest measure on held-out draws (the policy)

    @property
    def rewards(self) -> pd.DataFrame:
        """rewards.csv: one row per step (`RewardRow`'s columns), rewards in bit/s/Hz."""
        return read_table(self.run_dir / REWARDS)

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
        if math.isfinite(self.validated.rate_bps_hz):  # a learner validated on held-out draws
            out["validation_bps_hz"] = self.validated.rate_bps_hz
            out["validation_over_reference"] = self.validated.over_reference
        out["run_dir"] = str(self.run_dir)
        return out


class RewardLog:
    """What train writes from the steps the loop yields: rows of rewards.csv, checkpoints, TensorBoard scalars.

    Per step, the reward and losses stay on the device; they are read every SYNC_EVERY steps and at each
    checkpoint, so that a step never waits for a GPU. A non-finite value stops the run there, naming its step,
    before its rows or a checkpoint are written: the last checkpoint stays good. rewards.csv is appended at every
    checkpoint, and the checkpoint records how many rows it covers."""

    def __init__(self, cfg: RootConfig, run_dir: Path, learner: Learner, run: TrainingState) -> None:
        self.cfg, self.run_dir, self.learner, self.run = cfg, run_dir, learner, run
        self.writer = tensorboard_writer(cfg, run_dir)
        self.rows: list[RewardRow] = []
        self.pending: list[tuple[Step, float, Validated]] = []  # (the step, its episode's reference, validation)
        self.references: dict[int, float] = {}  # per episode, computed once

    def add(self, step: Step) -> None:
        if step.episode not in self.references:  # the episode's reference, read once
            own = self.learner.validation().reference_bps_hz  # a validated learner's, on its held-out draws
            reference = own if math.isfinite(own) else reference_rate(self.cfg, step.channels, step.episode)
            self.references[step.episode] = reference
            assert self.run.initial_rate is not None
            self.run.last_reference_bps_hz = self.references[step.episode]
            self.run.last_initial_bps_hz = float(self.run.initial_rate[0])
        self.pending.append((step, self.references[step.episode], self.learner.validation()))
        if (step.step + 1) % self.cfg.profile.checkpoint_every == 0:
            self.checkpoint()
        elif len(self.pending) >= SYNC_EVERY:
            self.drain()

    def drain(self) -> None:
        """Read the pending steps' rewards and losses (one transfer) and turn them into rows."""
        if not self.pending:
            return
        run = self.run
        values = torch.stack([torch.cat([s.reward[:1].to(s.losses.dtype), s.losses]) for s, _, _ in self.pending])
        for (s, reference, valid), (r, *losses) in zip(self.pending, values.double().cpu().tolist(), strict=True):
            if not all(math.isfinite(x) for x in (r, *losses)):  # a non-finite weight shows in the next loss
                raise RistoolError(
                    f"training diverged at episode {s.episode}, step {s.episode_step}: non-finite reward or loss "
                    f"(last checkpoint kept in {self.run_dir})"
                )
            run.reward_sum = r if s.episode_step == 0 else run.reward_sum + r
            run.best = max(run.best, r)
            run.last_reward = r
            average = run.reward_sum / (s.episode_step + 1)
            pt_w = self.cfg.system.pt_w  # the configured P_t (a normalised pool's own is 1)
            row = RewardRow(
                s.episode,
                s.step,
                s.episode_step,
                r,
                average,
                pt_w,
                self.cfg.seed,
                reference,
                s.evaluations,
                valid.rate_bps_hz,
                valid.over_reference,
            )
            self.rows.append(row)
            if self.writer is not None:
                self.writer.add_scalar("reward", r, s.step)
                self.writer.add_scalar("average_reward", average, s.step)
        self.pending.clear()

    def checkpoint(self) -> None:
        self.drain()
        _append_rows(self.run_dir / REWARDS, self.rows)
        self.run.rows += len(self.rows)
        self.rows.clear()
        save_checkpoint(self.run_dir / CHECKPOINT, self.learner.payload(self.run))

    def close(self) -> None:
        self.checkpoint()
        if self.writer is not None:
            self.writer.close()


def _append_rows(path: Path, rows: list[RewardRow]) -> None:
    new = not path.exists()
    with open(path, "a", newline="") as f:
        writer = csv.writer(f)
        if new:
            writer.writerow(COLUMNS)
        writer.writerows(astuple(row) for row in rows)
        f.flush()
        os.fsync(f.fileno())


def _truncate_rows(path: Path, rows: int) -> None:
    """Keep the header and the first `rows` data rows of rewards.csv (those a checkpoint covers). A file of a
    run begun before columns were added is rewritten with today's header, NaN in the new columns, so that the
    rows the resumed run appends line up with it."""
    if not path.exists():
        return
    lines = path.read_text().splitlines(keepends=True)
    header = next(csv.reader(lines[:1]), [])
    if header == COLUMNS:
        atomic_write_text(path, "".join(lines[: rows + 1]))
        return
    if not header or not set(header) <= set(COLUMNS):
        raise RistoolError(f"{path}: its columns {header} are not those of rewards.csv ({', '.join(COLUMNS)})")
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(COLUMNS)
    for values in islice(csv.reader(lines[1:]), rows):
        given = dict(zip(header, values, strict=True))
        writer.writerow([given.get(column, "nan") for column in COLUMNS])
    atomic_write_text(path, out.getvalue())


def tensorboard_writer(cfg: RootConfig, run_dir: Path) -> Any:
    """A TensorBoard SummaryWriter under run_dir/tb for logger=tb, else None."""
    if cfg.logger.value != "tb":
        return None
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        raise RistoolError("logger=tb: the tensorboard package is not installed (pip install 'ristool[tb]')") from None
    return SummaryWriter(log_dir=str(run_dir / "tb"))


def held_out_reference(cfg: RootConfig) -> Callable[[Channels], torch.Tensor] | None:
    """`method.reference`'s sum rates on a learner's held-out draws (its default settings, a generator of its own
    seeded seed + REFERENCE_SEED_OFFSET); None without a reference."""
    name = cfg.method.reference
    if name is None:
        return None
    return lambda channels: reference_sum_rates(
        name, channels, torch.Generator().manual_seed(cfg.seed + REFERENCE_SEED_OFFSET)
    )


TRAINED_ON = ("seed", "precision", "csi_error", "ris", "system", "scenario", "channel", "method")
"""The config.yaml sections that say what a run trains on; a resume may change the rest (profile.episodes to
train on, device, logger, ...)."""


def refuse_another_run(cfg: RootConfig, saved_path: Path) -> None:
    """A resume with a config that trains on something else than the run's own config.yaml (TRAINED_ON) is a
    `RistoolError` naming the first key that differs; a folder without config.yaml is taken as it is."""
    if not saved_path.is_file():
        return
    try:
        saved = yaml.safe_load(saved_path.read_text())
    except yaml.YAMLError:
        raise RistoolError(
            f"{saved_path}: unreadable YAML; resume it with its own config or use another output_dir"
        ) from None
    current = yaml.safe_load(to_yaml(cfg))
    for key in TRAINED_ON:
        differs = _first_difference(saved.get(key) if isinstance(saved, dict) else None, current.get(key), key)
        if differs is not None:
            name, old, new = differs
            raise RistoolError(
                f"resume=true: {saved_path.parent} holds a run made for {name}={old!r}, not {new!r}; "
                "resume it with its own config or use another output_dir"
            )


def _first_difference(saved: object, current: object, name: str) -> tuple[str, object, object] | None:
    """The first dotted key (below `name`) where two config.yaml values differ, with both values."""
    if isinstance(saved, dict) and isinstance(current, dict):
        for key in dict.fromkeys([*saved, *current]):
            differs = _first_difference(saved.get(key), current.get(key), f"{name}.{key}")
            if differs is not None:
                return differs
        return None
    return None if saved == current else (name, saved, current)


def claim_run(cfg: RootConfig) -> tuple[Path, dict | None]:
    """The run folder and, for a run that resumes, its checkpoint, checked before any work: a resume against the
    run's own config.yaml (`refuse_another_run`) and its checkpoint read (`load_checkpoint`), a new run against
    what its output_dir holds (`run_folder.run_dir_of`: another run is refused unless overwrite=true; resume=true
    restarts a run killed before its first checkpoint)."""
    run_dir = Path(cfg.output_dir) if cfg.output_dir else default_run_dir("train")
    resume = cfg.resume and (run_dir / CHECKPOINT).is_file()
    if resume:
        refuse_another_run(cfg, run_dir / "config.yaml")
        return run_dir, load_checkpoint(run_dir / CHECKPOINT)
    if not (cfg.resume and set(run_files(run_dir)) <= {"config.yaml", REWARDS}):
        run_dir = run_dir_of(cfg, "train")
    if cfg.resume:  # killed before its first checkpoint, or never started: nothing to resume
        tqdm.write(
            f"resume=true: no finished {CHECKPOINT} in {run_dir}, so nothing to resume; starting afresh",
            file=sys.stderr,
        )
    return run_dir, None


def open_run(
    cfg: RootConfig, overrides: list[str], device: torch.device, run_dir: Path, state: dict | None
) -> tuple[Learner, TrainingState, TrainingData]:
    """The learner, where the run stands and what it trains on: a new run in `run_dir` (config.yaml written), or
    the one there resumed from its checkpoint `state` (rewards.csv cut to the rows it covers)."""
    checkpoint_path, rewards_path = run_dir / CHECKPOINT, run_dir / REWARDS
    for stale in run_dir.glob(".*.tmp") if run_dir.is_dir() else []:
        stale.unlink(missing_ok=True)  # a temporary file of a write that a kill interrupted
    generator = torch.Generator().manual_seed(cfg.seed)
    data = training_data(cfg, device, held_out_reference(cfg))
    steps = cfg.profile.steps_per_episode
    learner = make_learner(cfg.method, episode_channels(cfg, 0, device), steps, generator, data.held_out)
    if state is None:
        run_dir.mkdir(parents=True, exist_ok=True)
        checkpoint_path.unlink(missing_ok=True)  # an overwritten run's: its steps are not this run's
        rewards_path.unlink(missing_ok=True)  # rows of a run killed before its first checkpoint: none is covered
        atomic_write_text(run_dir / "config.yaml", config_document(cfg, overrides, str(device)))
        return learner, TrainingState(), data
    learner.load(state, checkpoint_path)
    run = TrainingState.from_payload(state, device)
    _truncate_rows(rewards_path, run.rows)
    return learner, run, data


def train(cfg: RootConfig, overrides: list[str]) -> Training:
    """Compose the run, play its episodes through the shared loop, write what they yield. On a terminal a bar
    counts the steps (stderr; quiet elsewhere), and says what it waits for before the first: the learner's
    channels (a policy's training pool, its held-out draws and their reference), then each episode."""
    require_learner(cfg)
    device = resolve_device(cfg.device.value)
    run_dir, state = claim_run(cfg)
    Z, T = cfg.profile.episodes, cfg.profile.steps_per_episode
    with tqdm(total=Z * T, desc="train: its channels and learner", unit="step", disable=None) as progress:
        learner, run, data = open_run(cfg, overrides, device, run_dir, state)
        progress.set_description(f"train: episode {min(run.episode + 1, Z)} of {Z}", refresh=False)
        progress.update(run.episode * T + run.episode_step)
        log = RewardLog(cfg, run_dir, learner, run)
        for step in run_episodes(learner, data.episode, T, Z, run):
            log.add(step)
            progress.update(1)
            if step.episode_step == T - 1 and step.episode + 1 < Z:
                progress.set_description(f"train: episode {step.episode + 2} of {Z}")
    log.close()
    mcfg: DdpgConfig | EsConfig | UnfoldedConfig = cfg.method
    return Training(
        method=mcfg.name,
        run_dir=run_dir,
        steps=Z * T,
        final_average_reward=run.reward_sum / T,
        best_reward=run.best,
        reference=mcfg.reference,
        final_reference_bps_hz=run.last_reference_bps_hz,
        final_initial_bps_hz=run.last_initial_bps_hz,
        final_reward=run.last_reward,
        evaluations=evaluations_after(learner, T),
        validated=learner.validation(),
    )
