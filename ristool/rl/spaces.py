r"""The state and action of the paper's DRL formulation, as real vectors (real and imaginary parts apart).

Action a (dimension D_a = 2MK + 2 sum_i N_i): [Re F', Im F', Re theta_1, Im theta_1, ..., Re theta_I, Im theta_I]
with F' = F / sqrt(P_t / (M K)) (unit mean power per entry) and |theta_in| = 1.

State s = [previous action (D_a) | channel part (D_ch)]. The channel part holds W, H_1..H_I and the G_i present,
each whitened: divided by its own RMS over the realization, so that every block has unit mean power whatever
the path loss. Its dimension is D_ch = 2MK + 2 M N_1 + 2 sum_i N_i N_(i+1) + 2 K N_I (with one G); the paper's
D_s = D_a + D_ch - 2MK, since ristool also gives the agent the direct channel W (docs/model.md).

Without `channel_state` (method.channel_state=false) the state is the previous action alone, D_ch = 0: with a
fresh agent per channel the channel part is a constant, which the first layer's bias already is.
With `phases_only` (method.precoder other than actor) the action is only the phases, D_a = 2 sum_i N_i, and F
comes in closed form from them (`rl.env.BatchedEnv`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from ristool.channels.channel_set import Channels


@dataclass(frozen=True)
class Layout:
    antennas: int
    users: int
    elements: tuple[int, ...]
    links: tuple[str, ...]  # the channel blocks in the state, e.g. ("W", "H1", "H2", "G2")
    channel_dim: int
    phases_only: bool = False  # the action holds no F (F in closed form from the phases)
    channel_state: bool = True  # the state holds the whitened channels (False: only the previous action)

    @classmethod
    def of(cls, channels: Channels, phases_only: bool = False, channel_state: bool = True) -> Layout:
        R, K, M = channels.shape
        links = ["W", *(f"H{i}" for i in range(1, channels.hop + 1))]
        links += [f"G{i}" for i, g in enumerate(channels.G, start=1) if g is not None]
        size = 2 * (K * M + sum(h.shape[1] * h.shape[2] for h in channels.H))
        size += 2 * sum(g.shape[1] * g.shape[2] for g in channels.G if g is not None)
        size = size if channel_state else 0
        return cls(M, K, tuple(h.shape[1] for h in channels.H), tuple(links), size, phases_only, channel_state)

    @property
    def precoder_dim(self) -> int:
        """Reals of F in the action: 2MK, or 0 with `phases_only`."""
        return 0 if self.phases_only else 2 * self.antennas * self.users

    @property
    def action_dim(self) -> int:
        return self.precoder_dim + 2 * sum(self.elements)

    @property
    def state_dim(self) -> int:
        return self.action_dim + self.channel_dim

    def describe(self) -> dict[str, object]:
        """What a checkpoint must match."""
        described: dict[str, object] = {
            "antennas": self.antennas,
            "users": self.users,
            "elements": list(self.elements),
            "links": list(self.links),
        }
        if self.phases_only:  # only then: Table I checkpoints keep their description
            described["phases_only"] = True
        if not self.channel_state:
            described["channel_state"] = False
        return described


def _whiten(x: torch.Tensor) -> torch.Tensor:
    rms = x.abs().square().mean(dim=tuple(range(1, x.ndim)), keepdim=True).sqrt().clamp_min(1e-30)
    z = (x / rms).reshape(x.shape[0], -1)
    return torch.cat([z.real, z.imag], -1)


def channel_features(channels: Channels) -> torch.Tensor:
    """The whitened channel part of the state, [R, D_ch] real."""
    blocks = [channels.W, *channels.H, *(g for g in channels.G if g is not None)]
    return torch.cat([_whiten(b) for b in blocks], -1).to(channels.W.real.dtype)


def project(raw: torch.Tensor, layout: Layout) -> torch.Tensor:
    """The output layer's exact constraints on a raw action [B, D_a]: ||F'||_F^2 = M K (tr(F F^H) = P_t) and each
    RIS element's (Re, Im) pair scaled to unit modulus."""
    MK = layout.antennas * layout.users
    parts = []
    if not layout.phases_only:
        f = raw[:, : 2 * MK]
        norm = f.norm(dim=-1, keepdim=True)
        f = torch.where(norm > 1e-12, f, torch.ones_like(f))  # an all-zero output maps to a fixed feasible F
        f = f * (math.sqrt(MK) / f.norm(dim=-1, keepdim=True))
        parts.append(f)
    offset = layout.precoder_dim
    for n in layout.elements:
        block = raw[:, offset : offset + 2 * n].reshape(-1, 2, n)
        modulus = block.norm(dim=1, keepdim=True)
        unit = torch.zeros_like(block)
        unit[:, 0] = 1.0  # theta = 1 where the pair is (0, 0)
        block = torch.where(modulus > 1e-12, block / modulus.clamp_min(1e-12), unit)
        parts.append(block.reshape(-1, 2 * n))
        offset += 2 * n
    return torch.cat(parts, -1)


def action_to_solution(
    action: torch.Tensor, layout: Layout, pt_w: float, dtype: torch.dtype
) -> tuple[torch.Tensor | None, list[torch.Tensor]]:
    """(F [B, M, K], [theta_i [B, N_i]]) of actions [B, D_a]; F is None with `phases_only`."""
    M, K = layout.antennas, layout.users
    MK = M * K
    scale = math.sqrt(pt_w / MK)
    F = None
    if not layout.phases_only:
        F = torch.complex(action[:, :MK], action[:, MK : 2 * MK]).reshape(-1, M, K).to(dtype) * scale
    thetas = []
    offset = layout.precoder_dim
    for n in layout.elements:
        thetas.append(torch.complex(action[:, offset : offset + n], action[:, offset + n : offset + 2 * n]).to(dtype))
        offset += 2 * n
    return F, thetas


def solution_to_action(F: torch.Tensor | None, thetas: list[torch.Tensor], pt_w: float) -> torch.Tensor:
    """The inverse of `action_to_solution`: [B, D_a] real (F None: the phases only)."""
    parts = []
    if F is not None:
        B, M, K = F.shape
        f = (F / math.sqrt(pt_w / (M * K))).reshape(B, -1)
        parts += [f.real, f.imag]
    for theta in thetas:
        parts += [theta.real, theta.imag]
    return torch.cat(parts, -1).to(thetas[0].real.dtype if F is None else F.real.dtype)
