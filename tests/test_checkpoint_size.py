"""Checkpoints the size of what they hold, and a replay buffer whose memory is the rows it filled: a checkpoint
grows with the transitions held, not with `method.buffer_size`; old checkpoints (whole tables) still load; the
networks `method.checkpoint` reads come without the buffer and optimisers."""

from __future__ import annotations

import io
import math
import sys

import pytest
import torch
from typer.testing import CliRunner

from ristool.cli import app
from ristool.rl.buffer import ReplayBuffer

SMALL = ["antennas=4", "users=2", "elements=8", "hop=2", "method=ddpg"]
CPU = torch.device("cpu")
runner = CliRunner()


def filled(capacity: int, transitions: int, steps: int = 10, action_dim: int = 4, channel_dim: int = 6) -> ReplayBuffer:
    """A buffer of `capacity` with `transitions` transitions, one episode of `steps` steps at a time, seeded."""
    generator = torch.Generator().manual_seed(0)
    buffer = ReplayBuffer(capacity, action_dim, channel_dim, steps, 1, CPU)
    slots = buffer.add_features(torch.randn(1, channel_dim, generator=generator))
    for t in range(transitions):
        if t and t % steps == 0:
            slots = buffer.add_features(torch.randn(1, channel_dim, generator=generator))
        previous, action = torch.randn(2, 1, action_dim, generator=generator)
        buffer.add(previous, action, torch.randn(1, generator=generator), slots)
    return buffer


def saved_bytes(state: object) -> int:
    written = io.BytesIO()
    torch.save(state, written)
    return written.tell()


def test_a_saved_buffer_grows_with_its_transitions_not_with_its_capacity():
    """The same 30 transitions in a buffer of 100 and of 100,000 write the same bytes; 60 write about 30
    transitions' more (2 D_a + 2 numbers each, and one channel row per episode), not a table's."""
    small, large = filled(100, 30), filled(100_000, 30)
    assert saved_bytes(small.state_dict()) == saved_bytes(large.state_dict())
    grown = saved_bytes(filled(100_000, 60).state_dict()) - saved_bytes(large.state_dict())
    per_transition = large.bytes_per_transition()
    assert 30 * per_transition <= grown <= 30 * per_transition + 3 * 6 * 4 + 2048  # + 3 rows, zip records' padding


def test_a_checkpoint_grows_with_the_transitions_held_not_with_the_buffer_size(tmp_path):
    """`ristool train`'s checkpoint: the same with method.buffer_size 1,000 and 1,000,000 (whose preallocated
    tables alone are 200 MB here), larger by the transitions' bytes after 40 steps than after 20."""
    sizes = {}
    for steps, buffer_size in ((20, 1000), (20, 1_000_000), (40, 1_000_000)):
        out = tmp_path / f"{steps}_{buffer_size}"
        args = ["train", *SMALL, "profile.episodes=1", f"profile.steps_per_episode={steps}", "method.reference=null"]
        result = runner.invoke(app, [*args, f"method.buffer_size={buffer_size}", f"output_dir={out}"])
        assert result.exit_code == 0, result.output
        sizes[steps, buffer_size] = (out / "checkpoint.pt").stat().st_size
    assert sizes[20, 1000] == sizes[20, 1_000_000]
    action_dim = 2 * 4 * 2 + 2 * (8 + 8)
    per_transition = (2 * action_dim + 1) * 4 + 8
    grown = sizes[40, 1_000_000] - sizes[20, 1_000_000]
    assert 20 * per_transition <= grown <= 20 * per_transition + 2048


def test_the_buffer_reads_only_rows_it_wrote():
    """Its tables are left uninitialised: poisoned with NaN, a minibatch of a partly filled buffer holds none."""
    buffer = ReplayBuffer(1000, 4, 6, 10, 1, CPU)
    for table in (buffer.previous, buffer.action, buffer.reward, buffer.features):
        table.fill_(math.nan)
    buffer.slot.fill_(10**9)  # a slot number out of the channel table's range
    generator = torch.Generator().manual_seed(1)
    for _ in range(3):
        slots = buffer.add_features(torch.randn(1, 6, generator=generator))
        for _ in range(10):
            buffer.add(torch.randn(1, 4), torch.randn(1, 4), torch.ones(1), slots)
    for sampled in buffer.sample(64, generator)[:4]:
        assert torch.isfinite(sampled).all()


def old_state(buffer: ReplayBuffer) -> dict[str, object]:
    """`buffer`'s state as checkpoints wrote it before they held only the filled rows: the whole channel table."""
    state = buffer.state_dict()
    table = torch.zeros_like(buffer.features)
    rows = state["feature_slots"]
    table[rows] = state["features"]  # type: ignore[index]
    return {key: value for key, value in state.items() if key not in ("feature_slots", "playing")} | {"features": table}


@pytest.mark.parametrize("name", ["features", "channels"])  # "channels": before the rename
def test_a_buffer_saved_with_its_whole_tables_loads(name):
    """An old state (whole channel table, under either name) loads: the same minibatches as the buffer it was
    saved from, and saved again it holds the filled rows and the episode in play."""
    buffer = filled(50, 25)
    state = old_state(buffer)
    if name == "channels":
        state["channels"] = state.pop("features")
    loaded = ReplayBuffer(50, 4, 6, 10, 1, CPU)
    loaded.load_state_dict(state)
    for a, b in zip(
        buffer.sample(32, torch.Generator().manual_seed(2)),
        loaded.sample(32, torch.Generator().manual_seed(2)),
        strict=True,
    ):
        assert torch.equal(a, b)
    again = loaded.state_dict()
    assert torch.equal(again["feature_slots"], buffer.state_dict()["feature_slots"])  # type: ignore[arg-type]
    assert loaded.size == 25 and int(buffer.playing[0]) in again["feature_slots"].tolist()  # type: ignore[attr-defined]


def test_a_saved_buffer_holds_the_episode_in_play_before_its_first_transition():
    """A slot whose episode has begun but holds no transition yet (a buffer smaller than the episodes in play)
    keeps its channel row in the checkpoint."""
    buffer = ReplayBuffer(2, 4, 6, 10, 3, CPU)
    slots = buffer.add_features(torch.randn(3, 6))
    buffer.add(torch.randn(3, 4), torch.randn(3, 4), torch.ones(3), slots)  # capacity 2: one of the 3 is gone
    loaded = ReplayBuffer(2, 4, 6, 10, 3, CPU)
    loaded.load_state_dict(buffer.state_dict())
    assert torch.equal(loaded.features[slots], buffer.features[slots])


def test_trained_networks_hold_the_networks_alone(tmp_path):
    """`method.checkpoint` reads a run's networks, not its buffer or optimisers, and they load into an agent."""
    from ristool.rl.checkpoint import trained_networks

    out = tmp_path / "run"
    args = ["train", *SMALL, "profile.episodes=1", "profile.steps_per_episode=20", "method.reference=null"]
    result = runner.invoke(app, [*args, f"output_dir={out}"])
    assert result.exit_code == 0, result.output
    saved = torch.load(out / "checkpoint.pt", weights_only=True)
    state = trained_networks(out / "checkpoint.pt")
    assert sorted(state["agent"]) == sorted(["actor", "critics", "actor_target", "critics_target"])
    for name, network in state["agent"].items():
        for key, value in network.items():
            assert torch.equal(value, saved["agent"][name][key])
    assert state["layout"] == saved["layout"] and state["hidden"] == saved["hidden"]


def test_a_fig2_buffer_takes_the_memory_of_its_filled_rows(tmp_path):
    """Fig. 2's replay buffer (two hops, 100,000 transitions: 1.25 GB of tables) built and partly filled in a
    process of its own: its peak resident memory is torch's and the filled rows', not the tables'."""
    from ristool.bench.memory import peak_rss

    code = (
        "import torch; from ristool.rl.buffer import ReplayBuffer; "
        "b = ReplayBuffer(100_000, 640, 36992, 20, 1, torch.device('cpu')); "
        "s = b.add_features(torch.ones(1, 36992)); "
        "[b.add(torch.ones(1, 640), torch.ones(1, 640), torch.ones(1), s) for _ in range(100)]"
    )
    baseline = peak_rss([sys.executable, "-c", "import torch, ristool.rl.buffer"], tmp_path / "baseline.log")
    measured = peak_rss([sys.executable, "-c", code], tmp_path / "buffer.log")
    assert measured.peak_rss_mb - baseline.peak_rss_mb < 100, (measured, baseline)
