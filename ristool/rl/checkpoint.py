"""Checkpoints of Algorithm 1: the agent, what it was made for, and the training loop's state.

A checkpoint is one torch file written atomically (`io_atomic.atomic_write`) and read with weights_only=True:
{"agent": the learner's state (`DdpgAgent.state_dict()`, or es's search), "learner": its method, "layout":
`Layout.describe()`, "hidden": [h_1, h_2] (DDPG), "training": `TrainingState`'s record}.
`ristool train` writes and resumes them; `method.checkpoint=PATH` starts an agent's networks from one.
"""

from __future__ import annotations

import copy
import functools
import math
from dataclasses import dataclass, fields
from pathlib import Path

import torch

from ristool.config.schema import DDPG_METHODS, DdpgConfig
from ristool.errors import RistoolError
from ristool.io_atomic import atomic_write
from ristool.rl.agent import DdpgAgent, critic_count, upgraded_state
from ristool.rl.spaces import Layout


@dataclass
class TrainingState:
    """Where a training run stands: the episode and its step, the rows of rewards.csv a checkpoint covers, the
    running reward sum and best of the episode, and the episode's current action [1, D_a], buffer slot [1] and
    initial action's rate [1] (None between episodes); the latest episode's references (bit/s/Hz: its initial
    action's rate and the reference method's, NaN if none), which a summary of a finished run still reports.

    A checkpoint holds it as one record (`payload`, read back by `from_payload`), field by field."""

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

    def next_episode(self) -> None:
        """Step on to the next episode's start (nothing of the finished episode's action is kept)."""
        self.episode, self.episode_step = self.episode + 1, 0
        self.previous = self.slot = self.initial_rate = None

    def payload(self) -> dict[str, object]:
        """{"training": every field}; a tensor field that is None is stored as an empty tensor."""
        record = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in _TENSORS:
                value = value.cpu() if value is not None else torch.zeros(0, dtype=_TENSORS[f.name])
            record[f.name] = value
        return {"training": record}

    @classmethod
    def from_payload(cls, state: dict, device: torch.device) -> TrainingState:
        """The record of `payload` (or of a checkpoint that kept the fields at its top level, before the record);
        a field it lacks keeps its default."""
        record = state.get("training", state)
        values: dict[str, object] = {}
        for f in fields(cls):
            if f.name not in record:
                continue
            value = record[f.name]
            if f.name in _TENSORS:
                if value is None or not value.numel():
                    value = None
                elif f.name != "slot":  # buffer slots stay on the host, where the buffer's table is indexed
                    value = value.to(device)
            else:
                value = int(value) if isinstance(f.default, int) else float(value)
            values[f.name] = value
        return cls(**values)  # type: ignore[arg-type]


_TENSORS = {"previous": torch.float32, "slot": torch.long, "initial_rate": torch.float32}  # TrainingState's tensors


def save_checkpoint(path: Path, payload: dict) -> None:
    atomic_write(path, lambda f: torch.save(payload, f))


def checkpoint_payload(agent_state: dict, learner: str, layout: Layout, run: TrainingState, **made_for: object) -> dict:
    """One checkpoint: the learner's state, what it was made for (method name, layout, and e.g. DDPG's hidden
    widths) and the training run's record."""
    return {"agent": agent_state, "learner": learner, "layout": layout.describe(), **made_for, **run.payload()}


NOT_A_CHECKPOINT = "not a ristool checkpoint (expected the checkpoint.pt a `ristool train` run writes)"


def load_checkpoint(path: Path, mapped: bool = False) -> dict:
    """The checkpoint at `path`; anything else (missing, a folder, a truncated or foreign file: an .npz, a text
    file, a torch file of another program) is refused in one line that names the file and what was expected,
    not in torch's words. `mapped`: its tensors mapped from the file (torch.load's mmap), read from the disk only
    where touched, so that what a caller drops (a replay buffer) is never in memory."""
    path = Path(path)
    if not path.is_file():
        raise RistoolError(f"checkpoint {path}: {'not a file' if path.exists() else 'no such file'}")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True, mmap=mapped)
    except Exception:  # a truncated or foreign file: torch's reason (a zip record, an unpickler's index) says nothing
        raise RistoolError(f"checkpoint {path}: {NOT_A_CHECKPOINT}; torch could not read it") from None
    if not isinstance(state, dict) or "agent" not in state:
        raise RistoolError(f"checkpoint {path}: {NOT_A_CHECKPOINT}; it holds no learner's state")
    return state


def trained_networks(path: Path) -> dict:
    """A trained run's checkpoint as `method.checkpoint` uses it, read once per process and version of the file
    (its path, size and modification time), without the agent's replay buffer: a frozen policy deciding channel
    after channel (a moving evaluation) reads it once. Shared: its users copy from it (`load_state_dict`).

    A DDPG agent's state is kept as its networks alone (`DdpgAgent.NETWORKS`, in today's layout of
    `upgraded_state`): the file is mapped, those copied out, and the buffer and optimisers never read, so that
    the memory it takes is the networks' whatever the file holds (a checkpoint written before buffers were saved
    by their filled rows holds the whole preallocated tables, 1.6 GB on Fig. 2's two hops)."""
    resolved = Path(path).resolve()
    if not resolved.is_file():
        return load_checkpoint(path)  # its one-line error
    stat = resolved.stat()
    return _trained_networks(str(resolved), stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=8)
def _trained_networks(path: str, modified_ns: int, size: int) -> dict:
    state = load_checkpoint(Path(path), mapped=True)
    agent = state.get("agent")
    if isinstance(agent, dict):
        if "critics" in agent or "critic" in agent:  # a DDPG agent
            agent = upgraded_state(agent)
            agent = {name: agent[name] for name in DdpgAgent.NETWORKS}
        else:
            agent = {key: value for key, value in agent.items() if key != "buffer"}
        state = {**state, "agent": agent}
    # copied out of the mapping (state dicts keep their metadata): the file may be replaced while the process runs
    return copy.deepcopy(state)


def check_compatible(state: dict, layout: Layout, cfg: DdpgConfig, path: Path) -> None:
    """Refuse a checkpoint that another learner made (`learner`: es, unfolded), then one of another layout, hidden
    widths or critic count, each in one line naming the file."""
    learner = state.get("learner", "ddpg")  # a checkpoint from before the learner was recorded is the agent's
    if learner not in DDPG_METHODS:
        raise RistoolError(
            f"checkpoint {path}: made by {learner}, not by the DDPG agent ({' or '.join(DDPG_METHODS)}); give "
            f"it to method={learner}"
        )
    saved = state.get("layout")
    if saved != layout.describe() or state.get("hidden") != list(cfg.hidden):
        raise RistoolError(
            f"checkpoint {path}: made for {saved} with hidden widths {state.get('hidden')}, "
            f"but this config has {layout.describe()} with hidden widths {list(cfg.hidden)}"
        )
    twin = critic_count(state.get("agent", {})) == 2
    if twin != cfg.twin_critics:
        raise RistoolError(
            f"checkpoint {path}: made with method.twin_critics={str(twin).lower()}, "
            f"but this config has {str(cfg.twin_critics).lower()}"
        )
