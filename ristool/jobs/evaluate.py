"""`ristool evaluate`: run one beamformer back end on channel realizations and record its sum rates.

Writes `config.yaml`, `metrics.csv` (one row per realization) and `solution.npz` (F [R, M, K], theta_i [R, N_i])
to the run folder, and returns the per-realization table and its summary. An iterative method's objective trace
(sum rate in bit/s/Hz after each outer iteration, padded with its last value) is `history` [R, T] in
`solution.npz` ([R, S, T] with S slots), and its iteration count the `iterations` column of `metrics.csv`. With more users than antennas and
`system.scheduling=round_robin`, the users are served in slots (`ristool.scheduling`); theta_i is then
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
from ristool.jobs.run_folder import config_document, default_run_dir, write_run_folder
from ristool.methods import Solution, get_method
from ristool.methods.base import fraction_of, reference_sum_rates
from ristool.methods.phase_quantization import apply_phase_bits
from ristool.scheduling import user_slots, users_of
from ristool.system_model import DTYPES, effective_channel, resolve_device, sinr, transmit_power

CSI_SEED_OFFSET = 7_919  # the estimation error's generator: seed + this, apart from the method's


FEASIBILITY_TOLERANCE = 1e-4  # relative power above P_t, and | |theta| - 1 |, that a feasible solution stays within


@dataclass
class Evaluation:
    run_dir: Path
    metrics: pd.DataFrame
    summary: dict[str, object]
    channels: Channels  # the true channels the rates were measured on (the last chunk's, drawn in chunks)
    solution: Solution  # F [R, M, K], thetas[i] [R, N_i] ([R, S, N_i] with S user slots)


def achieved_sinr(channels: Channels, solution: Solution) -> torch.Tensor:
    """rho [R, K] of `solution` on `channels` (the true ones)."""
    h = effective_channel(channels.W, channels.H, channels.G, solution.thetas)
    return sinr(h, solution.F, channels.noise_w)


def rates_bps_hz(rho: torch.Tensor, share: torch.Tensor) -> np.ndarray:
    """Sum rates [R] in bit/s/Hz: sum_k share_k log2(1 + rho_k), rho [R, K] the SINRs, share [K] each user's time
    share (1 without user slots)."""
    return (torch.log2(1.0 + rho.double()) * share.double().to(rho.device)).sum(-1).cpu().numpy()


def modulus_errors(thetas: list[torch.Tensor]) -> np.ndarray:
    """max over elements and RISs of | |theta| - 1 |, per realization [R] (zeros without RISs)."""
    errors = [(t.abs() - 1).abs().reshape(t.shape[0], -1).amax(-1).double().cpu().numpy() for t in thetas]
    return np.max(errors, axis=0) if errors else np.zeros(0)


def solution_metrics(channels: Channels, solution: Solution) -> pd.DataFrame:
    """A solution scored as evaluate scores a method's, one row per realization: sum_rate_bps_hz,
    throughput_bps, power_w (tr F F^H), power_over_pt, modulus_error, mean_sinr_db, feasible (power at most
    P_t and every |theta| = 1, to FEASIBILITY_TOLERANCE)."""
    R, K, _ = channels.shape
    rho = achieved_sinr(channels, solution)
    rate = rates_bps_hz(rho, torch.ones(K))
    power = transmit_power(solution.F).double().cpu().numpy()
    modulus = modulus_errors(solution.thetas) if solution.thetas else np.zeros(R)
    return pd.DataFrame(
        {
            "realization": np.arange(R),
            "sum_rate_bps_hz": rate,
            "throughput_bps": rate * channels.bandwidth_hz,
            "power_w": power,
            "power_over_pt": power / channels.pt_w,
            "modulus_error": modulus,
            "mean_sinr_db": 10.0 * np.log10(np.maximum(rho.double().mean(-1).cpu().numpy(), 1e-300)),
            "feasible": (power <= channels.pt_w * (1 + FEASIBILITY_TOLERANCE)) & (modulus <= FEASIBILITY_TOLERANCE),
        }
    )


def setting_columns(cfg: RootConfig, channel_set: ChannelSet, hop: int) -> dict[str, object]:
    """The columns of metrics.csv that say what was run on what: realization, method, hop, distance_m, pt_w, seed,
    users, csi_error, phase_bits."""
    distance = channel_set.extras.get("distance_m")
    return {
        "realization": np.arange(channel_set.realizations),
        "method": cfg.method.name,
        "hop": hop,
        "distance_m": float(np.asarray(distance).reshape(-1)[0]) if distance is not None else np.nan,
        "pt_w": channel_set.pt_w,
        "seed": cfg.seed,
        "users": channel_set.users,
        "csi_error": cfg.csi_error,
        "phase_bits": cfg.ris.phase_bits if cfg.ris.phase_bits is not None else np.nan,
    }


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


@dataclass
class SlotResult:
    solution: Solution
    rho: torch.Tensor  # [R, K_s] on the true channels
    continuous: torch.Tensor | None  # [R] sum rate before phase quantisation


def solve_slot(
    cfg: RootConfig,
    true: Channels,
    known: Channels,
    generator: torch.Generator,
    start: Solution | None = None,
) -> SlotResult:
    """The configured method (and phase quantisation) on one slot's users; `start`: the previous decision a
    warm-starting method (`Method.warm_start`) starts from."""
    solver = get_method(cfg.method.name)
    solution = (
        solver(cfg.method, known, generator) if start is None else solver(cfg.method, known, generator, start=start)
    )
    continuous = None
    ris = cfg.ris
    if ris.phase_bits is not None:
        continuous = torch.log2(1.0 + achieved_sinr(true, solution)).sum(-1)
        solution = apply_phase_bits(solution, known, ris.phase_bits, ris.local_search, ris.local_search_sweeps)
    return SlotResult(solution, achieved_sinr(true, solution), continuous)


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


def solution_arrays(solution: Solution, method: str, rate: np.ndarray) -> dict[str, np.ndarray]:
    arrays = {"F": solution.F.cpu().numpy(), "hop": np.asarray(solution.hop), "method": np.asarray(method)}
    for i, theta in enumerate(solution.thetas, start=1):
        arrays[f"theta{i}"] = theta.cpu().numpy()
    arrays["sum_rate_bps_hz"] = rate
    if solution.history is not None:
        arrays["history"] = solution.history.double().cpu().numpy()
    return arrays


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
        from ristool.jobs.moving import evaluate_moving  # it builds on this module's steps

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
    """A method that times each decision (`decision_s`, method=unfolded): the median and the longest, in ms."""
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
