"""`ristool evaluate`: run one beamformer back end on channel realizations and record its sum rates.

Writes `config.yaml`, `metrics.csv` (one row per realization) and `solution.npz` (F [R, M, K], theta_i [R, N_i])
to the run folder, and returns the per-realization table and its summary. An iterative method's objective trace
(sum rate in bit/s/Hz after each outer iteration, padded with its last value) is `history` [R, T] in
`solution.npz` ([R, S, T] with S slots), and its iteration count the `iterations` column of `metrics.csv`. With more users than antennas and
`system.scheduling=round_robin`, the users are served in slots (`ristool.user_slots`); theta_i is then
[R, S, N_i] and `slot` [K] says which slot serves each user.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from ristool.channels.channel_set import Channels, ChannelSet
from ristool.channels.csi import estimated_channels
from ristool.channels.draw import channel_chunks
from ristool.config.schema import LEARNERS, RootConfig
from ristool.io_atomic import npz_writer, text_writer
from ristool.jobs.moving import evaluate_moving
from ristool.jobs.run_folder import config_document, default_run_dir, write_run_folder
from ristool.jobs.scoring import (
    CSI_SEED_OFFSET,
    Evaluation,
    SlotResult,
    modulus_errors,
    rates_bps_hz,
    setting_columns,
    solution_arrays,
    solve_slot,
)
from ristool.methods import Solution
from ristool.methods.base import fraction_of, reference_sum_rates
from ristool.user_slots import user_slots, users_of
from ristool.system_model import DTYPES, resolve_device, transmit_power


def metrics_table(
    cfg: RootConfig,
    channel_set: ChannelSet,
    rho: torch.Tensor,
    share: torch.Tensor,
    power_w: torch.Tensor,
    solution: Solution,
    continuous: torch.Tensor | None,
) -> pd.DataFrame:
    """One row per realization: rates from the per-user SINRs rho [R, K] served a time share [K] each, the
    transmit power [R] (the largest of any slot), the method's own columns."""
    rate = rates_bps_hz(rho, share)
    mean_sinr = rho.double().mean(-1).cpu().numpy()
    table = pd.DataFrame(
        {
            **setting_columns(cfg, channel_set, solution.hop),
            "sum_rate_bps_hz": rate,
            "throughput_bps": rate * channel_set.bandwidth_hz,
            "power_w": power_w.double().cpu().numpy(),
            "mean_sinr_db": 10.0 * np.log10(np.maximum(mean_sinr, 1e-300)),
        }
    )
    if continuous is not None:
        table["sum_rate_continuous_bps_hz"] = continuous.double().cpu().numpy()
    for key, values in solution.extras.items():
        table[key] = np.asarray(values)
    return table


def combine_slots(results: list[SlotResult], slots: list[torch.Tensor], users: int) -> SlotResult:
    """One solution for all K users: F [R, M, K] holds each user's beam in its slot; with S > 1 slots each
    theta_i is [R, S, N_i] (the phases of each slot) and the extras are slot means."""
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
    history = slot_histories(histories) if len(histories) == len(results) else None
    return SlotResult(Solution(F=F, thetas=thetas, history=history, extras=extras), rho, continuous)


def padded_histories(histories: list[torch.Tensor]) -> list[torch.Tensor]:
    """Objective traces [..., T_j], each padded with its last value to the longest T."""
    length = max(h.shape[-1] for h in histories)
    return [torch.cat([h, h[..., -1:].expand(*h.shape[:-1], length - h.shape[-1])], -1) for h in histories]


def slot_histories(histories: list[torch.Tensor]) -> torch.Tensor:
    """Each slot's objective trace [R, T_s] padded with its last value to the longest: [R, S, T]."""
    return torch.stack(padded_histories(histories), 1)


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
    user slot solved (`generator`), the rows of metrics.csv with the learners' reference column."""
    channels = Channels.from_set(channel_set, device, DTYPES[cfg.precision.value])
    known = estimated_channels(channels, cfg.csi_error, csi)
    _, K, M = channels.shape
    slots = user_slots(K, M, cfg.system.scheduling.value)
    results = [solve_slot(cfg, users_of(channels, s), users_of(known, s), generator) for s in slots]
    combined = combine_slots(results, slots, K)
    share = torch.full((K,), 1.0 / len(slots))
    power_w = torch.stack([transmit_power(r.solution.F) for r in results]).amax(0)
    metrics = metrics_table(cfg, channel_set, combined.rho, share, power_w, combined.solution, combined.continuous)
    reference_column(cfg, metrics, channels, len(slots))
    return Part(metrics, combined.solution, slots, channels)


def concatenate_solutions(solutions: list[Solution]) -> Solution:
    """The realizations of `solutions` one after another; histories padded with their last value to the longest."""
    if len(solutions) == 1:
        return solutions[0]
    histories = [s.history for s in solutions if s.history is not None]
    history = torch.cat(padded_histories(histories)) if len(histories) == len(solutions) else None
    return Solution(
        F=torch.cat([s.F for s in solutions]),
        thetas=[torch.cat([s.thetas[i] for s in solutions]) for i in range(solutions[0].hop)],
        history=history,
        extras={key: np.concatenate([np.asarray(s.extras[key]) for s in solutions]) for key in solutions[0].extras},
    )


def evaluate(cfg: RootConfig, overrides: list[str]) -> Evaluation:
    """The configured method on every realization: in one batch, or chunk by chunk where the realizations'
    channels exceed `profile.chunk_mb` (`channels.draw.channel_chunks`), so that memory stays bounded. With
    `speed_m_s`, on the moving channel, each decision after its latency (`jobs.moving`)."""
    if cfg.speed_m_s is not None:
        return evaluate_moving(cfg, overrides)
    device = resolve_device(cfg.device.value)
    generator = torch.Generator().manual_seed(cfg.seed)
    csi = torch.Generator().manual_seed(cfg.seed + CSI_SEED_OFFSET)
    tables, solutions = [], []
    for chunk in channel_chunks(cfg):  # one chunk's channels held at a time
        part = evaluate_part(cfg, chunk, device, generator, csi)
        tables.append(part.metrics)
        solutions.append(part.solution)
        del chunk
    metrics = pd.concat(tables, ignore_index=True)
    metrics["realization"] = np.arange(len(metrics))
    solution = concatenate_solutions(solutions)
    slots, channels = part.slots, part.channels
    K = channels.shape[1]
    yardsticks = learner_yardsticks(cfg, metrics, len(slots))
    arrays = solution_arrays(solution, cfg.method.name, metrics["sum_rate_bps_hz"].to_numpy())
    if len(slots) > 1:
        arrays["slot"] = np.zeros(K, dtype=np.int64)
        for i, users in enumerate(slots):
            arrays["slot"][users.numpy()] = i
    modulus_error = float(modulus_errors(solution.thetas).max(initial=0.0))

    run_dir = Path(cfg.output_dir) if cfg.output_dir else default_run_dir("evaluate")
    files = {
        "metrics.csv": text_writer(metrics.to_csv(index=False)),
        "solution.npz": npz_writer(arrays),
    }
    write_run_folder(run_dir, files, config_document(cfg, overrides, str(device)))
    rate = metrics["sum_rate_bps_hz"]
    summary = {
        "method": cfg.method.name,
        "hop": solution.hop,
        "slots": len(slots),
        "realizations": len(metrics),
        "sum_rate_bps_hz": float(rate.mean()),
        "sum_rate_std": float(rate.std(ddof=0)),
        "throughput_gbps": float(metrics["throughput_bps"].mean() / 1e9),
        "max_power_over_pt": float(metrics["power_w"].max() / channels.pt_w),
        "max_modulus_error": modulus_error,
        **decision_times(metrics),
        **yardsticks,
        "run_dir": str(run_dir),
    }
    return Evaluation(run_dir=run_dir, metrics=metrics, summary=summary, channels=channels, solution=solution)


def decision_times(metrics: pd.DataFrame) -> dict[str, float]:
    """A method that times each decision (`decision_s`: method=unfolded, a frozen DDPG policy): the median and the
    longest, in ms."""
    if "decision_s" not in metrics.columns:
        return {}
    seconds = metrics["decision_s"]
    return {"decision_ms": float(seconds.median() * 1e3), "decision_ms_max": float(seconds.max() * 1e3)}


def reference_column(cfg: RootConfig, metrics: pd.DataFrame, channels: Channels, slots: int) -> None:
    """For a learner (`LEARNERS`) without user slots, `metrics` gains `reference_bps_hz`: `method.reference`'s
    sum rate on each draw of `channels` (with its default settings, from a generator of its own seeded by
    `seed`)."""
    mcfg = cfg.method
    if mcfg.name in LEARNERS and slots == 1 and mcfg.reference:
        reference = reference_sum_rates(mcfg.reference, channels, torch.Generator().manual_seed(cfg.seed))
        metrics["reference_bps_hz"] = reference.double().cpu().numpy()


def learner_yardsticks(cfg: RootConfig, metrics: pd.DataFrame, slots: int) -> dict[str, object]:
    """For a learner (`LEARNERS`), the yardsticks it is judged by, part of every evaluation (the CLI's, a
    sweep's results table, a Python caller's): its mean sum rate as a fraction of its own start's (learning off,
    the `initial_bps_hz` column) and of the reference's on the same draws (`reference_column`; the names as in
    a train summary), and the reward evaluations it spent per realization. Nothing for other methods or with
    user slots."""
    mcfg = cfg.method
    if mcfg.name not in LEARNERS or slots != 1:
        return {}
    rate = float(metrics["sum_rate_bps_hz"].mean())
    out: dict[str, object] = {}
    if {"evaluations", "initial_bps_hz"} <= set(metrics.columns):
        out["evaluations"] = int(metrics["evaluations"].max())
        out["sum_rate_over_initial"] = fraction_of(rate, float(metrics["initial_bps_hz"].mean()))
    if mcfg.reference and "reference_bps_hz" in metrics.columns:
        out["reference"] = mcfg.reference
        out["sum_rate_over_reference"] = fraction_of(rate, float(metrics["reference_bps_hz"].mean()))
    return out
