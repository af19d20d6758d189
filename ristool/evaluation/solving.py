"""The configured method solved on channels as `ristool evaluate` solves it: the channels it knows (their estimate,
`csi_error`), its solver from the method table, the phase quantisation, each user slot, and one chunk of
realizations decided and scored into metrics.csv's rows."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import torch

from ristool.channels.channel_set import Channels, ChannelSet
from ristool.channels.csi import estimated_channels
from ristool.config.schema import RootConfig
from ristool.evaluation.scoring import achieved_sinr, rate_columns, rates_bps_hz, reference_column
from ristool.methods import Solution, get_method
from ristool.methods.base import padded_histories
from ristool.methods.phase_quantization import apply_phase_bits
from ristool.system_model import DTYPES, transmit_power
from ristool.user_slots import user_slots, users_of

CSI_SEED_OFFSET = 7_919  # the estimation error's generator: seed + this, apart from the method's


def on_device(cfg: RootConfig, channel_set: ChannelSet, device: torch.device) -> Channels:
    """`channel_set` as the config's precision on `device`."""
    return Channels.from_set(channel_set, device, DTYPES[cfg.precision.value])


def solve(cfg: RootConfig, known: Channels, generator: torch.Generator, start: Solution | None = None) -> Solution:
    """The configured method on the channels it knows, from `start` where given (`Method.warm_start`)."""
    solver = get_method(cfg.method.name)
    return solver(cfg.method, known, generator) if start is None else solver(cfg.method, known, generator, start=start)


def quantised(cfg: RootConfig, known: Channels, solution: Solution) -> Solution:
    """`solution` with its phases on `ris.phase_bits` bits (and the local search), or as it is without."""
    ris = cfg.ris
    if ris.phase_bits is None:
        return solution
    return apply_phase_bits(solution, known, ris.phase_bits, ris.local_search, ris.local_search_sweeps)


def known_channels(cfg: RootConfig, channels: Channels, decision: int) -> Channels:
    """What decision `decision` of a moving evaluation is made on: the estimate of `channels` (the true ones of its
    step), its error from a generator seeded seed + CSI_SEED_OFFSET + `decision` (decision 0's is a static
    evaluation's)."""
    return estimated_channels(
        channels, cfg.csi_error, torch.Generator().manual_seed(cfg.seed + CSI_SEED_OFFSET + decision)
    )


def decide(cfg: RootConfig, known: Channels, start: Solution | None = None) -> Solution:
    """One decision on `known`: the method (from `start` where warm) and the phase quantisation, with the
    method's generator seeded as a static evaluation's."""
    return quantised(cfg, known, solve(cfg, known, torch.Generator().manual_seed(cfg.seed), start))


@dataclass
class SlotResult:
    solution: Solution
    rho: torch.Tensor  # [R, K_s] on the true channels
    continuous: torch.Tensor | None  # [R] sum rate before phase quantisation


def solve_slot(cfg: RootConfig, true: Channels, known: Channels, generator: torch.Generator) -> SlotResult:
    """The configured method (and phase quantisation) on one slot's users."""
    solution = solve(cfg, known, generator)
    continuous = None
    if cfg.ris.phase_bits is not None:
        continuous = torch.log2(1.0 + achieved_sinr(true, solution)).sum(-1)
    solution = quantised(cfg, known, solution)
    return SlotResult(solution, achieved_sinr(true, solution), continuous)


def combine_slots(results: list[SlotResult], slots: list[torch.Tensor], users: int) -> SlotResult:
    """One solution for all K users: F [R, M, K] holds each user's beam in its slot; with S > 1 slots each
    theta_i is [R, S, N_i] (the phases of each slot), the extras are slot means and the histories [R, S, T]."""
    if len(results) == 1:
        return results[0]
    first = results[0].solution
    R, M = first.F.shape[0], first.F.shape[1]
    F = first.F.new_zeros(R, M, users)
    rho = results[0].rho.new_zeros(R, users)
    for result, index in zip(results, slots, strict=True):
        F[:, :, index.to(F.device)] = result.solution.F
        rho[:, index.to(rho.device)] = result.rho
    thetas = [torch.stack([r.solution.thetas[i] for r in results], 1) for i in range(first.hop)]
    extras = {key: np.mean([np.asarray(r.solution.extras[key]) for r in results], 0) for key in first.extras}
    continuous = None
    if results[0].continuous is not None:
        continuous = torch.stack([r.continuous for r in results if r.continuous is not None]).mean(0)
    histories = [r.solution.history for r in results if r.solution.history is not None]
    history = torch.stack(padded_histories(histories), 1) if len(histories) == len(results) else None
    return SlotResult(Solution(F=F, thetas=thetas, history=history, extras=extras), rho, continuous)


@dataclass
class Part:
    """One chunk of realizations decided: its rows (realization counted within the chunk), its combined
    solution, its user slots and the true channels."""

    metrics: pd.DataFrame
    solution: Solution
    slots: list[torch.Tensor]
    channels: Channels


def evaluate_part(
    cfg: RootConfig, channel_set: ChannelSet, device: torch.device, generator: torch.Generator, csi: torch.Generator
) -> Part:
    """The configured method on the realizations of `channel_set` on `device`: estimated channels (`csi`), each
    user slot solved (`generator`), the rows of metrics.csv (rates from the per-user SINRs, each user served its
    slot's time share; the transmit power the largest of any slot; the method's own columns) with the learners'
    reference column."""
    channels = on_device(cfg, channel_set, device)
    known = estimated_channels(channels, cfg.csi_error, csi)
    _, K, M = channels.shape
    slots = user_slots(K, M, cfg.system.scheduling.value)
    results = [solve_slot(cfg, users_of(channels, s), users_of(known, s), generator) for s in slots]
    combined = combine_slots(results, slots, K)
    share = torch.full((K,), 1.0 / len(slots))
    power_w = torch.stack([transmit_power(r.solution.F) for r in results]).amax(0)
    rate = rates_bps_hz(combined.rho, share)
    mean_sinr = combined.rho.double().mean(-1).cpu().numpy()
    solution = combined.solution
    metrics = rate_columns(cfg, channel_set, solution.hop, rate, power_w.double().cpu().numpy(), mean_sinr)
    if combined.continuous is not None:
        metrics["sum_rate_continuous_bps_hz"] = combined.continuous.double().cpu().numpy()
    for key, values in solution.extras.items():
        metrics[key] = np.asarray(values)
    reference_column(cfg, metrics, channels, len(slots))
    return Part(metrics, solution, slots, channels)
