r"""The unfolded policy (`method=unfolded`): the per-layer coefficients of `beamforming.unfolded_layers.decide`, learned
over freshly drawn channels by the sum rate's gradient (unsupervised, as Jiang, Cheng and Yu, JSAC 2021, train
their network), and the channels it trains and is validated on.

    loss = - mean_b log C_b(decide(channel_b; c))          over a minibatch of B channels of the episode's pool

The log makes every channel count by its relative gain, whatever its distance or power (a draw at 20 m has a
hundredth of the rate of one at 2 m), as the fraction of manifold it is judged by does. Adam on c [L + 1, 4, 2].

Channels (docs/model.md, "The unfolded policy", for the streams):
- episode e's pool: `draws_per_episode` fresh draws, spread evenly over the (distance, P_t, channel model) grid
  of `train_distances_m` x `train_pt_w` x `train_channels` (a los model once per `train_k_factors_db`; the
  config's own where null), chunk j of it from the seed sequence (seed, e, j, 1);
- the held-out validation draws: `validation_draws` over the same grid, chunk j from (seed, 0, j, 2);
- `ristool evaluate` draws from (seed) alone. numpy's SeedSequence drops trailing zero words (so (s, 0) is s),
  which the nonzero last word keeps from making any two of these streams one.
Every draw is `Channels.normalised` (noise power 1, P_t 1), so draws of every distance and power share a batch.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from itertools import product
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ristool.beamforming.unfolded_layers import PARAMETERS, Decision, decide, neutral
from ristool.channels.channel_set import Channels
from ristool.channels.draw import draw_channels
from ristool.config.schema import GROUP_OPTION_SCHEMAS, LosConfig, RootConfig, UnfoldedConfig
from ristool.errors import RistoolError
from ristool.rl.checkpoint import load_checkpoint
from ristool.system_model import DTYPES

TRAINING_STREAM = 1  # the last word of a training pool's seed sequence
VALIDATION_STREAM = 2  # the last word of the validation draws'


class UnfoldedPolicy(torch.nn.Module):
    """The learned coefficients [L + 1, 4, 2] (`beamforming.unfolded_layers.PARAMETERS`), neutral at the start: the
    untrained policy is the plain algorithm."""

    def __init__(self, layers: int, start_sweeps: int) -> None:
        super().__init__()
        self.start_sweeps = start_sweeps
        self.coefficients = torch.nn.Parameter(torch.as_tensor(neutral(layers)))

    @property
    def layers(self) -> int:
        return self.coefficients.shape[0] - 1

    def decide(self, channels: Channels) -> Decision:
        """F [R, M, K] and thetas [R, N_i] for every realization, differentiable in the coefficients."""
        c = self.coefficients.to(channels.W.real.dtype)
        return decide(channels.W, channels.H, channels.G, channels.pt_w, channels.noise_w, c, self.start_sweeps)

    def sum_rates(self, channels: Channels) -> torch.Tensor:
        """C [R] (bit/s/Hz) of the policy's decision on each realization."""
        decision = self.decide(channels)
        return channels.sum_rates(decision.F, decision.thetas)


@dataclass(frozen=True)
class Parameters:
    """What a decision runs with: the coefficients [L + 1, 4, 2] and the start's sweeps."""

    coefficients: np.ndarray
    start_sweeps: int

    @property
    def layers(self) -> int:
        return self.coefficients.shape[0] - 1


def read_parameters(path: str | Path) -> Parameters:
    """The learned parameters in a training run's checkpoint, read from the file once per process and version of
    the file (its path, size and modification time): a second call takes them from memory (read-only, shared)."""
    resolved = Path(path).resolve()
    if not resolved.is_file():
        raise RistoolError(f"checkpoint {path}: not a file")
    stat = resolved.stat()
    return _read_parameters(str(resolved), stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=16)
def _read_parameters(path: str, modified_ns: int, size: int) -> Parameters:
    state = load_checkpoint(Path(path))
    if state.get("learner") != "unfolded" or "coefficients" not in state.get("agent", {}):
        raise RistoolError(f"checkpoint {path}: made by {state.get('learner', 'ddpg')}, not by the unfolded policy")
    coefficients = state["agent"]["coefficients"].double().numpy()
    if coefficients.ndim != 3 or coefficients.shape[1:] != (len(PARAMETERS), 2):
        raise RistoolError(
            f"checkpoint {path}: coefficients of shape {list(coefficients.shape)}, expected [layers + 1, "
            f"{len(PARAMETERS)}, 2] ({', '.join(PARAMETERS)}); train it again with this version"
        )
    coefficients.flags.writeable = False  # one array for every caller of the process: none may change it
    return Parameters(coefficients, int(state["start_sweeps"]))


def policy_loss(rates: torch.Tensor) -> torch.Tensor:
    """- mean log C over the minibatch (rates [B] in bit/s/Hz, floored at 1e-30 so a dead draw stays finite)."""
    return -rates.clamp_min(1e-30).log().mean()


def training_channels(cfg: RootConfig) -> list[Any]:
    """The channel models a pool spreads over: each of `method.train_channels` as the config has it (where it is
    the config's model) or with its schema's defaults, a los model once per `method.train_k_factors_db`; the
    config's own model where train_channels is null."""
    method: UnfoldedConfig = cfg.method
    models = []
    for name in method.train_channels or [cfg.channel.name]:
        model = cfg.channel if cfg.channel.name == name else GROUP_OPTION_SCHEMAS["channel"][name]()
        if isinstance(model, LosConfig) and method.train_k_factors_db:
            models += [replace(model, k_factor_db=k) for k in method.train_k_factors_db]
        else:
            models.append(model)
    return models


def training_grid(cfg: RootConfig) -> list[tuple[float, float, Any]]:
    """The (distance_m, pt_w, channel model) points a pool spreads over: `method.train_distances_m` x
    `method.train_pt_w` x `training_channels`, the config's own distance, P_t and channel where null."""
    method: UnfoldedConfig = cfg.method
    distances = method.train_distances_m or [cfg.scenario.distance_m]
    powers = method.train_pt_w or [cfg.system.pt_w]
    return list(product(distances, powers, training_channels(cfg)))


def spread_draws(cfg: RootConfig, realizations: int, stream: tuple[int, ...], device: torch.device) -> Channels:
    """`realizations` draws spread evenly over `training_grid` (at least one per point), point j from the seed
    sequence (seed, *stream[:-1], j, stream[-1]), each normalised, in one batch."""
    grid = training_grid(cfg)
    counts = np.diff(np.linspace(0, max(realizations, len(grid)), len(grid) + 1).round().astype(int))
    parts = []
    for j, ((distance_m, pt_w, channel), count) in enumerate(zip(grid, counts, strict=True)):
        point = replace(
            cfg,
            scenario=replace(cfg.scenario, distance_m=distance_m),
            system=replace(cfg.system, pt_w=pt_w),
            channel=channel,
        )
        drawn = draw_channels(point, int(count), stream=(*stream[:-1], j, stream[-1]))
        parts.append(Channels.from_set(drawn, device, DTYPES[cfg.precision.value]).normalised())
    return Channels.concatenate(parts)


def training_pool(cfg: RootConfig, episode: int, device: torch.device) -> Channels:
    """Episode `episode`'s pool of `method.draws_per_episode` fresh draws."""
    return spread_draws(cfg, cfg.method.draws_per_episode, (episode, TRAINING_STREAM), device)


def validation_draws(cfg: RootConfig, device: torch.device) -> Channels:
    """The `method.validation_draws` held-out draws, never in a training pool."""
    return spread_draws(cfg, cfg.method.validation_draws, (0, VALIDATION_STREAM), device)
