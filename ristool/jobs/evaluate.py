"""`ristool evaluate`: run one beamformer back end on channel realizations and record its sum rates.

Writes `config.yaml`, `metrics.csv` (one row per realization) and `solution.npz` (F [R, M, K], theta_i [R, N_i])
to the run folder, and returns the per-realization table and its summary.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from ristool.channels.channel_set import ChannelSet
from ristool.channels.csi import estimated_channels
from ristool.channels.files import load_channels
from ristool.channels.generate import generate_channels
from ristool.config.schema import RootConfig
from ristool.io_atomic import save_npz
from ristool.jobs.run_folder import config_document, default_run_dir, write_run_folder
from ristool.methods import Solution, get_method
from ristool.methods.phase_quantization import apply_phase_bits
from ristool.system_model import DTYPES, Channels, effective_channel, resolve_device, sinr, transmit_power

CSI_SEED_OFFSET = 7_919  # the estimation error's generator: seed + this, apart from the method's


@dataclass
class Evaluation:
    run_dir: Path
    metrics: pd.DataFrame
    summary: dict[str, object]


def prepare_channels(cfg: RootConfig) -> ChannelSet:
    """The channel file named by `channels=PATH`, or fresh draws of the configured system."""
    return load_channels(cfg.channels) if cfg.channels else generate_channels(cfg)


def achieved_sinr(channels: Channels, solution: Solution) -> torch.Tensor:
    """rho [R, K] of `solution` on `channels` (the true ones)."""
    h = effective_channel(channels.W, channels.H, channels.G, solution.thetas)
    return sinr(h, solution.F, channels.noise_w)


def metrics_table(
    cfg: RootConfig, channels: ChannelSet, rho: torch.Tensor, solution: Solution, continuous: torch.Tensor | None
) -> pd.DataFrame:
    """One row per realization: rates from the per-user SINRs rho [R, K], the power, the method's own columns."""
    rate = torch.log2(1.0 + rho).sum(-1).double().cpu().numpy()
    mean_sinr = rho.double().mean(-1).cpu().numpy()
    distance = channels.extras.get("distance_m")
    table = pd.DataFrame(
        {
            "realization": np.arange(channels.realizations),
            "method": cfg.method.name,
            "hop": solution.hop,
            "distance_m": float(np.asarray(distance).reshape(-1)[0]) if distance is not None else np.nan,
            "pt_w": channels.pt_w,
            "seed": cfg.seed,
            "csi_error": cfg.csi_error,
            "phase_bits": cfg.ris.phase_bits if cfg.ris.phase_bits is not None else np.nan,
            "sum_rate_bps_hz": rate,
            "throughput_bps": rate * channels.bandwidth_hz,
            "power_w": transmit_power(solution.F).double().cpu().numpy(),
            "mean_sinr_db": 10.0 * np.log10(np.maximum(mean_sinr, 1e-300)),
        }
    )
    if continuous is not None:
        table["sum_rate_continuous_bps_hz"] = continuous.double().cpu().numpy()
    for key, values in solution.extras.items():
        table[key] = np.asarray(values)
    return table


def solution_arrays(solution: Solution, method: str, rate: np.ndarray) -> dict[str, np.ndarray]:
    arrays = {"F": solution.F.cpu().numpy(), "hop": np.asarray(solution.hop), "method": np.asarray(method)}
    for i, theta in enumerate(solution.thetas, start=1):
        arrays[f"theta{i}"] = theta.cpu().numpy()
    arrays["sum_rate_bps_hz"] = rate
    return arrays


def evaluate(cfg: RootConfig, overrides: list[str]) -> Evaluation:
    device = resolve_device(cfg.device.value)
    channel_set = prepare_channels(cfg)
    channels = Channels.from_set(channel_set, device, DTYPES[cfg.precision.value])
    solver = get_method(cfg.method.name)
    generator = torch.Generator().manual_seed(cfg.seed)
    known = estimated_channels(channels, cfg.csi_error, torch.Generator().manual_seed(cfg.seed + CSI_SEED_OFFSET))
    solution = solver(cfg.method, known, generator)
    continuous = None
    if cfg.ris.phase_bits is not None:
        continuous = torch.log2(1.0 + achieved_sinr(channels, solution)).sum(-1)
        ris = cfg.ris
        solution = apply_phase_bits(solution, known, cfg.ris.phase_bits, ris.local_search, ris.local_search_sweeps)
    rho = achieved_sinr(channels, solution)
    metrics = metrics_table(cfg, channel_set, rho, solution, continuous)
    arrays = solution_arrays(solution, cfg.method.name, metrics["sum_rate_bps_hz"].to_numpy())
    modulus_error = max((float((t.abs() - 1).abs().max()) for t in solution.thetas), default=0.0)

    run_dir = Path(cfg.output_dir) if cfg.output_dir else default_run_dir("evaluate")
    files = {
        "metrics.csv": lambda p: metrics.to_csv(p, index=False),
        "solution.npz": lambda p: save_npz(p, arrays),
    }
    write_run_folder(run_dir, files, config_document(cfg, overrides, str(device)))
    rate = metrics["sum_rate_bps_hz"]
    summary = {
        "method": cfg.method.name,
        "hop": solution.hop,
        "realizations": len(metrics),
        "sum_rate_bps_hz": float(rate.mean()),
        "sum_rate_std": float(rate.std(ddof=0)),
        "throughput_gbps": float(metrics["throughput_bps"].mean() / 1e9),
        "max_power_over_pt": float(metrics["power_w"].max() / channel_set.pt_w),
        "max_modulus_error": modulus_error,
        "run_dir": str(run_dir),
    }
    return Evaluation(run_dir=run_dir, metrics=metrics, summary=summary)
