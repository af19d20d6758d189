"""Replay buffer that stores the channel part of the state once per episode, not once per transition.

A transition is (previous action s_a, action a, reward r, channel slot c); its state is (s_a, channels[c]) and
its next state (a, channels[c]), since the channel is constant within an episode. Memory per transition is
2 D_a + 2 numbers whatever the channel size; the channel table holds one row per episode still referenced.

The tables are allocated for the whole capacity but left uninitialised (`torch.empty`): the buffer only reads rows
it wrote (a minibatch draws from the first `size` transitions, and their slots' channel rows were written when
their episode began), and on the CPU a page never written takes no memory, so a process holds the rows it has
filled, not the capacity. A checkpoint (`state_dict`) likewise holds the filled rows only: the `size`
transitions and the channel rows they or the episodes in play refer to.
"""

from __future__ import annotations

import math

import torch


class ReplayBuffer:
    def __init__(
        self,
        capacity: int,
        action_dim: int,
        channel_dim: int,
        steps_per_episode: int,
        parallel: int,
        device: torch.device,
    ) -> None:
        self.capacity, self.parallel = capacity, parallel
        # distinct episodes that a window of `capacity` transitions can touch, plus the ones being played
        self.slots = parallel * (math.ceil(capacity / (parallel * max(1, steps_per_episode))) + 2)
        # uninitialised (module docstring): [D, D_a], [D, D_a], [D], [D] slot numbers, [slots, D_ch]
        self.previous = torch.empty((capacity, action_dim), device=device)
        self.action = torch.empty((capacity, action_dim), device=device)
        self.reward = torch.empty(capacity, device=device)
        self.slot = torch.empty(capacity, dtype=torch.long)  # on the host: sampling never waits for a device
        self.features = torch.empty((self.slots, channel_dim), device=device)
        self.playing = torch.zeros(0, dtype=torch.long)  # [P] the slots of the latest episodes begun (host)
        self.size = 0
        self.cursor = 0
        self.next_slot = 0

    def add_features(self, features: torch.Tensor) -> torch.Tensor:
        """Store the channel features [P, D_ch] of P new episodes; returns their slots [P] (a host tensor)."""
        P = features.shape[0]
        slots = (torch.arange(P) + self.next_slot) % self.slots
        self.features[slots.to(self.features.device)] = features.to(self.features.dtype)
        self.next_slot = int((self.next_slot + P) % self.slots)
        self.playing = slots
        return slots

    def add(self, previous: torch.Tensor, action: torch.Tensor, reward: torch.Tensor, slots: torch.Tensor) -> None:
        """Append P transitions; `slots` [P] is the host tensor `add_features` returned. Index arithmetic stays
        on the host, so that on a GPU nothing here waits for the device."""
        P = previous.shape[0]
        index = (torch.arange(P) + self.cursor) % self.capacity
        self.slot[index] = slots.cpu()
        device_index = index.to(self.previous.device)
        self.previous[device_index], self.action[device_index] = previous, action
        self.reward[device_index] = reward.to(self.reward.dtype)
        self.cursor = int((self.cursor + P) % self.capacity)
        self.size = min(self.size + P, self.capacity)

    def sample(self, batch: int, generator: torch.Generator) -> tuple[torch.Tensor, ...]:
        """(previous, action, reward, distinct channel rows [E, D_ch], index into them [B])."""
        index = torch.randint(0, self.size, (batch,), generator=generator)
        unique, inverse = torch.unique(self.slot[index], return_inverse=True)  # on the host: no device sync
        device = self.previous.device
        index, unique, inverse = index.to(device), unique.to(device), inverse.to(device)
        return self.previous[index], self.action[index], self.reward[index], self.features[unique], inverse

    def bytes_per_transition(self) -> int:
        return sum(t[0].numel() * t.element_size() for t in (self.previous, self.action, self.reward, self.slot))

    def rows_in_use(self) -> torch.Tensor:
        """The channel rows [E] (sorted slot numbers, host) that the buffer may still read: those the `size`
        transitions refer to and those of the episodes in play (whose next transitions will)."""
        return torch.unique(torch.cat([self.slot[: self.size], self.playing]))

    def state_dict(self) -> dict[str, object]:
        """The filled part only, on the host: transitions [n, D_a], [n, D_a], [n], [n] (`host_rows`: on the CPU
        views of the buffer's memory, as a module's state_dict is of its parameters), and copies of the channel
        rows in use `features` [E, D_ch], with their slot numbers `feature_slots` [E] and the episodes in play."""
        n = self.size
        rows = self.rows_in_use()
        return {
            "previous": host_rows(self.previous, n),
            "action": host_rows(self.action, n),
            "reward": host_rows(self.reward, n),
            "slot": host_rows(self.slot, n),
            "features": self.features[rows.to(self.features.device)].cpu(),
            "feature_slots": rows,
            "playing": self.playing.clone(),
            "size": n,
            "cursor": self.cursor,
            "next_slot": self.next_slot,
        }

    def load_state_dict(self, state: dict[str, object]) -> None:
        """A `state_dict`, or one saved before it held only the rows in use (`features` then the whole table
        [slots, D_ch], or `channels` before the rename)."""
        n = int(state["size"])  # type: ignore[call-overload]
        device = self.previous.device
        for name in ("previous", "action", "reward", "slot"):
            getattr(self, name)[:n] = state[name].to(device)  # type: ignore[attr-defined]
        saved = state["features"] if "features" in state else state["channels"]  # "channels": before the rename
        self.size, self.cursor, self.next_slot = n, int(state["cursor"]), int(state["next_slot"])  # type: ignore[call-overload]
        if "feature_slots" in state:
            self.features[state["feature_slots"].to(device)] = saved.to(device)  # type: ignore[attr-defined]
            self.playing = state["playing"].clone()  # type: ignore[attr-defined]
        else:  # the whole table; the episodes in play are the `parallel` begun last, just before next_slot
            self.features.copy_(saved.to(device))  # type: ignore[attr-defined]
            self.playing = (torch.arange(-self.parallel, 0) + self.next_slot) % self.slots


def host_rows(table: torch.Tensor, n: int) -> torch.Tensor:
    """The first n rows of `table` [D, ...] on the host, in a storage of their own size, so that torch.save writes
    those rows and not the table (it writes a view's whole storage). On the CPU they are a view of the table's
    memory, so that a checkpoint of a nearly full buffer takes no second copy of it; from a GPU, a copy."""
    rows = table[:n]
    if table.device.type != "cpu":
        return rows.cpu()
    start = table.storage_offset() * table.element_size()
    storage = table.untyped_storage()[start : start + rows.numel() * table.element_size()]
    return torch.empty(0, dtype=table.dtype).set_(storage, 0, rows.shape, rows.stride())
