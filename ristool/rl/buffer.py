"""Replay buffer that stores the channel part of the state once per episode, not once per transition.

A transition is (previous action s_a, action a, reward r, channel slot c); its state is (s_a, channels[c]) and
its next state (a, channels[c]), since the channel is constant within an episode. Memory per transition is
2 D_a + 2 numbers whatever the channel size; the channel table holds one row per episode still referenced.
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
        self.capacity = capacity
        # distinct episodes that a window of `capacity` transitions can touch, plus the ones being played
        self.slots = parallel * (math.ceil(capacity / (parallel * max(1, steps_per_episode))) + 2)
        self.previous = torch.zeros((capacity, action_dim), device=device)
        self.action = torch.zeros((capacity, action_dim), device=device)
        self.reward = torch.zeros(capacity, device=device)
        self.slot = torch.zeros(capacity, dtype=torch.long)  # on the host: sampling never waits for a device
        self.features = torch.zeros((self.slots, channel_dim), device=device)
        self.size = 0
        self.cursor = 0
        self.next_slot = 0

    def add_features(self, features: torch.Tensor) -> torch.Tensor:
        """Store the channel features [P, D_ch] of P new episodes; returns their slots [P] (a host tensor)."""
        P = features.shape[0]
        slots = (torch.arange(P) + self.next_slot) % self.slots
        self.features[slots.to(self.features.device)] = features.to(self.features.dtype)
        self.next_slot = int((self.next_slot + P) % self.slots)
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

    def state_dict(self) -> dict[str, object]:
        n = self.size
        return {
            "previous": self.previous[:n].cpu(),
            "action": self.action[:n].cpu(),
            "reward": self.reward[:n].cpu(),
            "slot": self.slot[:n].cpu(),
            "features": self.features.cpu(),
            "size": n,
            "cursor": self.cursor,
            "next_slot": self.next_slot,
        }

    def load_state_dict(self, state: dict[str, object]) -> None:
        n = int(state["size"])  # type: ignore[call-overload]
        device = self.previous.device
        for name in ("previous", "action", "reward", "slot"):
            getattr(self, name)[:n] = state[name].to(device)  # type: ignore[attr-defined]
        saved = state["features"] if "features" in state else state["channels"]  # "channels": before the rename
        self.features.copy_(saved.to(device))  # type: ignore[attr-defined]
        self.size, self.cursor, self.next_slot = n, int(state["cursor"]), int(state["next_slot"])  # type: ignore[call-overload]
