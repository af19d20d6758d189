r"""Serving more users than BS antennas (the paper's K = 32 with M = 8, docs/model.md decision 1) by time sharing.

With `system.scheduling=round_robin` and K > M, the users are dealt into S = ceil(K / M) slots of at most M
users, user k in slot k mod S. Each slot is a separate K_s <= M problem that any method solves with the full
power P_t; the slots share the time equally, so

    R_sum = (1 / S) sum_s sum_(k in slot s) log2(1 + rho_k),

each user served in its own slot. With K <= M (or `scheduling=none`) there is one slot holding every user.
"""

from __future__ import annotations

import math
from dataclasses import replace

import torch

from ristool.channels.channel_set import Channels


def user_slots(users: int, antennas: int, mode: str) -> list[torch.Tensor]:
    """The users of each slot, as index tensors [K_s]."""
    if mode == "none" or users <= antennas:
        return [torch.arange(users)]
    slots = math.ceil(users / antennas)
    return [torch.arange(s, users, slots) for s in range(slots)]


def users_of(channels: Channels, users: torch.Tensor) -> Channels:
    """The channels of the users `users` only: W [R, K_s, M], G_i [R, K_s, N_i]."""
    index = users.to(channels.W.device)
    return replace(channels, W=channels.W[:, index], G=[None if g is None else g[:, index] for g in channels.G])
