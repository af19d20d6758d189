"""What scoring a decision takes, shared by the static evaluation (`jobs.evaluate`) and the moving one
(`jobs.moving`): the rates and feasibility of a solution on the true channels, the columns that say what was run,
one user slot's solve, and the arrays of solution.npz."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from ristool.channels.channel_set import Channels, ChannelSet
from ristool.config.schema import RootConfig
from ristool.methods import Solution, get_method
from ristool.methods.phase_quantization import apply_phase_bits
from ristool.system_model import effective_channel, sinr, transmit_power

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
    solution = solve(cfg, known, generator, start)
    continuous = None
    if cfg.ris.phase_bits is not None:
        continuous = torch.log2(1.0 + achieved_sinr(true, solution)).sum(-1)
    solution = quantised(cfg, known, solution)
    return SlotResult(solution, achieved_sinr(true, solution), continuous)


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


def solution_arrays(solution: Solution, method: str, rate: np.ndarray) -> dict[str, np.ndarray]:
    arrays = {"F": solution.F.cpu().numpy(), "hop": np.asarray(solution.hop), "method": np.asarray(method)}
    for i, theta in enumerate(solution.thetas, start=1):
        arrays[f"theta{i}"] = theta.cpu().numpy()
    arrays["sum_rate_bps_hz"] = rate
    if solution.history is not None:
        arrays["history"] = solution.history.double().cpu().numpy()
    return arrays
