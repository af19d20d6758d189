"""Checkpoints of Algorithm 1: the agent, what it was made for, and the training loop's state.

A checkpoint is one torch file written atomically (`io_atomic.atomic_write`) and read with weights_only=True:
{"agent": DdpgAgent.state_dict(), "layout": Layout.describe(), "hidden": [h_1, h_2], **TrainingState fields}.
`ristool train` writes and resumes them; `method.checkpoint=PATH` starts an agent's networks from one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import torch

from ristool.config.schema import DdpgConfig
from ristool.errors import RistoolError
from ristool.io_atomic import atomic_write
from ristool.rl.spaces import Layout


@dataclass
class TrainingState:
    """Where a training run stands: the episode and its step, the rows of rewards.csv a checkpoint covers, the
    running reward sum and best of the episode, and the episode's current action [1, D_a], buffer slot [1] and
    initial action's rate [1] (None between episodes); the latest episode's yardsticks (bit/s/Hz: its initial
    action's rate and the reference method's, NaN if none), which a summary of a finished run still reports."""

    episode: int = 0
    episode_step: int = 0
    rows: int = 0
    reward_sum: float = 0.0
    best: float = -math.inf
    previous: torch.Tensor | None = None
    slot: torch.Tensor | None = None
    initial_rate: torch.Tensor | None = None
    last_initial_bps_hz: float = math.nan
    last_reference_bps_hz: float = math.nan
    last_reward: float = math.nan  # the latest row's reward

    def payload(self) -> dict[str, object]:
        def tensor(x: torch.Tensor | None, dtype: torch.dtype = torch.float32) -> torch.Tensor:
            return x.cpu() if x is not None else torch.zeros(0, dtype=dtype)

        return {
            "episode": self.episode,
            "episode_step": self.episode_step,
            "rows": self.rows,
            "reward_sum": self.reward_sum,
            "best": self.best,
            "previous": tensor(self.previous),
            "slot": tensor(self.slot, torch.long),
            "initial_rate": tensor(self.initial_rate),
            "last_initial_bps_hz": self.last_initial_bps_hz,
            "last_reference_bps_hz": self.last_reference_bps_hz,
            "last_reward": self.last_reward,
        }

    @classmethod
    def from_payload(cls, state: dict, device: torch.device) -> TrainingState:
        def tensor(name: str) -> torch.Tensor | None:
            x = state.get(name)
            return x if x is not None and x.numel() else None

        previous, initial_rate = tensor("previous"), tensor("initial_rate")
        return cls(
            episode=int(state["episode"]),
            episode_step=int(state["episode_step"]),
            rows=int(state["rows"]),
            reward_sum=float(state["reward_sum"]),
            best=float(state["best"]),
            previous=previous.to(device) if previous is not None else None,
            slot=tensor("slot"),
            initial_rate=initial_rate.to(device) if initial_rate is not None else None,
            last_initial_bps_hz=float(state.get("last_initial_bps_hz", math.nan)),  # absent before they were kept
            last_reference_bps_hz=float(state.get("last_reference_bps_hz", math.nan)),
            last_reward=float(state.get("last_reward", math.nan)),
        )


def save_checkpoint(path: Path, payload: dict) -> None:
    atomic_write(path, lambda f: torch.save(payload, f))


def checkpoint_payload(agent_state: dict, layout: Layout, cfg: DdpgConfig, training: TrainingState) -> dict:
    return {"agent": agent_state, "layout": layout.describe(), "hidden": list(cfg.hidden), **training.payload()}


def load_checkpoint(path: Path) -> dict:
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # a truncated or foreign file
        raise RistoolError(
            f"checkpoint {path}: unreadable ({type(error).__name__}: {' '.join(str(error).split())[:120]})"
        ) from None


def check_compatible(state: dict, layout: Layout, cfg: DdpgConfig, path: Path) -> None:
    saved = state.get("layout")
    if saved != layout.describe() or state.get("hidden") != list(cfg.hidden):
        raise RistoolError(
            f"checkpoint {path}: made for {saved} with hidden widths {state.get('hidden')}, "
            f"but this config has {layout.describe()} with hidden widths {list(cfg.hidden)}"
        )
    twin = "critic2" in state.get("agent", {})
    if twin != cfg.twin_critics:
        raise RistoolError(
            f"checkpoint {path}: made with method.twin_critics={str(twin).lower()}, "
            f"but this config has {str(cfg.twin_critics).lower()}"
        )
