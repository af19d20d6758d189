"""`ristool evaluate`: run one beamformer back end on channel realizations and record its sum rates.

Writes `config.yaml`, `metrics.csv` (one row per realization) and `solution.npz` (F [R, M, K], theta_i [R, N_i])
to the run folder, and returns the per-realization table and its summary. An iterative method's objective trace
(sum rate in bit/s/Hz after each outer iteration, padded with its last value) is `history` [R, T] in
`solution.npz` ([R, S, T] with S slots), and its iteration count the `iterations` column of `metrics.csv`. With more
users than antennas and `system.scheduling=round_robin`, the users are served in slots (`ristool.user_slots`);
theta_i is then [R, S, N_i] and `slot` [K] says which slot serves each user. With `speed_m_s`, every decision is
scored on the moving channel after its latency (`evaluation.moving`, whose docstring says what is written).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from ristool.channels.channel_set import Channels
from ristool.channels.draw import channel_chunks
from ristool.config.schema import RootConfig
from ristool.evaluation.moving import evaluate_moving
from ristool.evaluation.scoring import (
    decision_ms,
    learner_references,
    modulus_errors,
    paired_ratio,
    rate_summary,
    solution_arrays,
)
from ristool.evaluation.solving import CSI_SEED_OFFSET, evaluate_part
from ristool.io_atomic import npz_writer, text_writer
from ristool.jobs.run_folder import config_document, run_dir_of, write_run_folder
from ristool.methods import Solution
from ristool.system_model import resolve_device


@dataclass
class Evaluation:
    run_dir: Path
    metrics: pd.DataFrame
    summary: dict[str, object]
    channels: Channels  # the true channels the rates were measured on (the last chunk's, drawn in chunks)
    solution: Solution  # F [R, M, K], thetas[i] [R, N_i] ([R, S, N_i] with S user slots)


def write(
    cfg: RootConfig, overrides: list[str], device: torch.device, metrics: pd.DataFrame, arrays: dict, run_dir: Path
) -> Path:
    """config.yaml, metrics.csv and solution.npz into `run_dir` (`run_folder.run_dir_of`); its path."""
    files = {"metrics.csv": text_writer(metrics.to_csv(index=False)), "solution.npz": npz_writer(arrays)}
    write_run_folder(run_dir, files, config_document(cfg, overrides, str(device)))
    return run_dir


def evaluate(cfg: RootConfig, overrides: list[str]) -> Evaluation:
    """The configured method on every realization: in one batch, or chunk by chunk where the realizations'
    channels exceed `profile.chunk_mb` (`channels.draw.channel_chunks`), so that memory stays bounded. With
    `speed_m_s`, on the moving channel, each decision after its latency (`evaluation.moving`)."""
    device = resolve_device(cfg.device.value)
    run_dir = run_dir_of(cfg, "evaluate")  # refused here, before any work, where it holds another run
    if cfg.speed_m_s is not None:
        return moving(cfg, overrides, device, run_dir)
    generator = torch.Generator().manual_seed(cfg.seed)
    csi = torch.Generator().manual_seed(cfg.seed + CSI_SEED_OFFSET)
    tables, solutions = [], []
    for chunk in channel_chunks(cfg):  # one chunk's channels held at a time
        part = evaluate_part(cfg, chunk, device, generator, csi)
        tables.append(part.metrics)
        solutions.append(part.solution)
        del chunk
    metrics = pd.concat(tables, ignore_index=True)
    solution = Solution.concatenate(solutions)
    slots, channels = part.slots, part.channels
    arrays = solution_arrays(solution, cfg.method.name, metrics["sum_rate_bps_hz"].to_numpy())
    if len(slots) > 1:
        arrays["slot"] = np.zeros(channels.shape[1], dtype=np.int64)
        for i, users in enumerate(slots):
            arrays["slot"][users.numpy()] = i
    modulus_error = float(modulus_errors(solution.thetas).max(initial=0.0))
    summary = {
        "method": cfg.method.name,
        "hop": solution.hop,
        "slots": len(slots),
        "realizations": len(metrics),
        **rate_summary(cfg, metrics, channels.pt_w, modulus_error),
        **decision_ms(metrics),
        **learner_references(cfg, metrics, len(slots)),
    }
    write(cfg, overrides, device, metrics, arrays, run_dir)
    summary["run_dir"] = str(run_dir)
    return Evaluation(run_dir=run_dir, metrics=metrics, summary=summary, channels=channels, solution=solution)


def moving(cfg: RootConfig, overrides: list[str], device: torch.device, run_dir: Path) -> Evaluation:
    """The moving evaluation (`evaluation.moving`) written and summed up: the share of its static rate it keeps."""
    score = evaluate_moving(cfg, device)
    metrics = score.metrics
    static_rate = float(metrics["static_bps_hz"].mean())
    summary = {
        "method": cfg.method.name,
        "hop": score.static_solution.hop,
        "realizations": len(metrics),
        "speed_m_s": cfg.speed_m_s,
        "latency_ms": score.latency_s * 1e3,
        "latency": "measured" if score.measured else "set",
        "decisions": len(score.plan.decisions),
        **rate_summary(
            cfg,
            metrics,
            score.static_channels.pt_w,
            score.modulus_error,
            {
                "static_bps_hz": static_rate,
                **paired_ratio(cfg, "kept", metrics["sum_rate_bps_hz"].to_numpy(), metrics["static_bps_hz"].to_numpy()),
            },
        ),
    }
    write(cfg, overrides, device, metrics, score.arrays, run_dir)
    summary["run_dir"] = str(run_dir)
    return Evaluation(run_dir, metrics, summary, score.static_channels, score.static_solution)
