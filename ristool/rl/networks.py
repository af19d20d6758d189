r"""Actor and critic of Algorithm 1: fully connected, two hidden layers with batch normalisation between them.

Both take the state as its two parts, the previous action s_a [B, D_a] and the channel features s_c [B, D_ch],
and their first layer is split accordingly, W_1 s = W_a s_a + W_c s_c: the same function as one layer on the
concatenated state, but the channel term can be computed once for each distinct channel in a batch (the channel
part is constant within an episode, so a minibatch holds few distinct ones).

    actor:  x = W_1 s + b_1 -> BN -> ReLU -> Linear -> ReLU -> Linear(D_a) = o -> constraint layer (`spaces.project`)
            a = project(o) (Table I), or with residual_scale c > 0: a = project(s_a + c tanh(o)), a move around
            the previous action s_a; `zero_init` zeroes the last layer, so that then the first action is s_a
    critic: x = W_1 [s, a] + b_1 -> BN -> act -> Linear -> act -> Linear(1),  act = ReLU or tanh (configurable)

Every Linear layer starts as PyTorch's default (W ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in)) through kaiming_uniform
with a = sqrt(5), the same bound for b), drawn from the generator the network is given, in the order the layers
are built; torch's global generator is neither read nor reseeded.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from ristool.rl.spaces import Layout, project


def _linear(in_dim: int, out_dim: int, generator: torch.Generator, bias: bool = True) -> nn.Linear:
    """nn.Linear(in_dim, out_dim) with PyTorch's default initialisation drawn from `generator`."""
    layer: nn.Linear = nn.utils.skip_init(nn.Linear, in_dim, out_dim, bias=bias)
    nn.init.kaiming_uniform_(layer.weight, a=math.sqrt(5), generator=generator)
    if layer.bias is not None:
        bound = 1 / math.sqrt(in_dim) if in_dim > 0 else 0.0
        nn.init.uniform_(layer.bias, -bound, bound, generator=generator)
    return layer


class SplitInput(nn.Module):
    """y = W_d x_d + W_c c[index] + b, with the channel term computed once per distinct channel row (none when
    the state holds no channel, D_ch = 0)."""

    def __init__(self, dynamic_dim: int, channel_dim: int, width: int, generator: torch.Generator) -> None:
        super().__init__()
        self.dynamic = _linear(dynamic_dim, width, generator)
        self.channel = _linear(channel_dim, width, generator, bias=False) if channel_dim else None

    def forward(self, dynamic: torch.Tensor, features: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
        """dynamic [B, D_d]; features [E, D_ch] the distinct channel features; index [B] into them."""
        if self.channel is None:
            return self.dynamic(dynamic)
        return self.dynamic(dynamic) + self.channel(features)[index]


def _activation(name: str) -> nn.Module:
    return nn.Tanh() if name == "tanh" else nn.ReLU()


class Actor(nn.Module):
    def __init__(
        self,
        layout: Layout,
        hidden: list[int],
        generator: torch.Generator,
        residual_scale: float,
        zero_init: bool,
    ) -> None:
        super().__init__()
        self.layout = layout
        self.residual_scale = residual_scale
        self.inp = SplitInput(layout.action_dim, layout.channel_dim, hidden[0], generator)
        self.body = nn.Sequential(
            nn.BatchNorm1d(hidden[0]),
            nn.ReLU(),
            _linear(hidden[0], hidden[1], generator),
            nn.ReLU(),
            _linear(hidden[1], layout.action_dim, generator),
        )
        if zero_init:
            nn.init.zeros_(self.last.weight)
            nn.init.zeros_(self.last.bias)

    @property
    def last(self) -> nn.Linear:
        """The output layer Linear(D_a)."""
        layer = self.body[-1]
        assert isinstance(layer, nn.Linear)
        return layer

    def forward(self, previous: torch.Tensor, features: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
        out = self.body(self.inp(previous, features, index))
        if self.residual_scale > 0:
            return project(previous + self.residual_scale * torch.tanh(out), self.layout)
        return project(out, self.layout)


class Critic(nn.Module):
    def __init__(self, layout: Layout, hidden: list[int], generator: torch.Generator, activation: str) -> None:
        super().__init__()
        self.inp = SplitInput(2 * layout.action_dim, layout.channel_dim, hidden[0], generator)
        self.body = nn.Sequential(
            nn.BatchNorm1d(hidden[0]),
            _activation(activation),
            _linear(hidden[0], hidden[1], generator),
            _activation(activation),
            _linear(hidden[1], 1, generator),
        )

    def forward(
        self, previous: torch.Tensor, features: torch.Tensor, index: torch.Tensor, action: torch.Tensor
    ) -> torch.Tensor:
        return self.body(self.inp(torch.cat([previous, action], -1), features, index)).squeeze(-1)
