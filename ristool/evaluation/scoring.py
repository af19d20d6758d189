"""A solution scored on the true channels: SINRs and rates, feasibility, the columns of metrics.csv that say what
was run and what the method measured, the learners' references, and the arrays of solution.npz. The static and
the moving evaluation (`solving`, `moving`) and `api.score` score with these."""

from __future__ import annotations

import numpy as np
import pandas as pd
import torch

from ristool import intervals
from ristool.channels.channel_set import Channels, ChannelSet
from ristool.config.schema import LEARNERS, RootConfig
from ristool.methods import Solution
from ristool.methods.base import fraction_of, reference_sum_rates
from ristool.system_model import transmit_power

FEASIBILITY_TOLERANCE = 1e-4  # relative power above P_t, and | |theta| - 1 |, that a feasible solution stays within


def achieved_sinr(channels: Channels, solution: Solution) -> torch.Tensor:
    """rho [R, K] of `solution` on `channels` (the true ones)."""
    return channels.sinrs(solution.F, solution.thetas)


def rates_bps_hz(rho: torch.Tensor, share: torch.Tensor) -> np.ndarray:
    """Sum rates [R] in bit/s/Hz: sum_k share_k log2(1 + rho_k), rho [R, K] the SINRs, share [K] each user's time
    share (1 without user slots)."""
    return (torch.log2(1.0 + rho.double()) * share.double().to(rho.device)).sum(-1).cpu().numpy()


def mean_sinr_db(mean_sinr: np.ndarray) -> np.ndarray:
    """10 log10 of the users' mean SINR [R] (floored so that a dead draw stays finite)."""
    return 10.0 * np.log10(np.maximum(mean_sinr, 1e-300))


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
            "mean_sinr_db": mean_sinr_db(rho.double().mean(-1).cpu().numpy()),
            "feasible": (power <= channels.pt_w * (1 + FEASIBILITY_TOLERANCE)) & (modulus <= FEASIBILITY_TOLERANCE),
        }
    )


def setting_columns(cfg: RootConfig, channel_set: ChannelSet, hop: int) -> dict[str, object]:
    """The columns of metrics.csv that say what was run on what: realization (its number in the evaluation, from
    `profile.first_realization`), method, hop, distance_m, pt_w, seed, users, csi_error, phase_bits."""
    distance = channel_set.extras.get("distance_m")
    return {
        "realization": channel_set.first + np.arange(channel_set.realizations),
        "method": cfg.method.name,
        "hop": hop,
        "distance_m": float(np.asarray(distance).reshape(-1)[0]) if distance is not None else np.nan,
        "pt_w": channel_set.pt_w,
        "seed": cfg.seed,
        "users": channel_set.users,
        "csi_error": cfg.csi_error,
        "phase_bits": cfg.ris.phase_bits if cfg.ris.phase_bits is not None else np.nan,
    }


def rate_columns(
    cfg: RootConfig, channel_set: ChannelSet, hop: int, rate: np.ndarray, power_w: np.ndarray, mean_sinr: np.ndarray
) -> pd.DataFrame:
    """metrics.csv's rows: `setting_columns`, then the sum rate [R] (bit/s/Hz), the throughput, the transmit power
    [R] and the users' mean SINR [R] in dB; the static and the moving evaluation add their own columns after."""
    return pd.DataFrame(
        {
            **setting_columns(cfg, channel_set, hop),
            "sum_rate_bps_hz": rate,
            "throughput_bps": rate * channel_set.bandwidth_hz,
            "power_w": power_w,
            "mean_sinr_db": mean_sinr_db(mean_sinr),
        }
    )


def reference_column(cfg: RootConfig, metrics: pd.DataFrame, channels: Channels, slots: int) -> None:
    """For a learner (`LEARNERS`) without user slots, `metrics` gains `reference_bps_hz`: `method.reference`'s
    sum rate on each draw of `channels` (with its default settings, from a generator of its own seeded by
    `seed`)."""
    mcfg = cfg.method
    if mcfg.name in LEARNERS and slots == 1 and mcfg.reference:
        reference = reference_sum_rates(mcfg.reference, channels, torch.Generator().manual_seed(cfg.seed))
        metrics["reference_bps_hz"] = reference.double().cpu().numpy()


def learner_references(cfg: RootConfig, metrics: pd.DataFrame, slots: int) -> dict[str, object]:
    """For a learner (`LEARNERS`), what it is judged by, part of every evaluation (the CLI's, a sweep's results
    table, a Python caller's): its mean sum rate as a fraction of its own start's (learning off, the
    `initial_bps_hz` column) and of the reference's on the same draws (`reference_column`; the names as in a train
    summary), each with its paired interval (`paired_ratio`), and the reward evaluations it spent per realization.
    Nothing for other methods or with user slots."""
    mcfg = cfg.method
    if mcfg.name not in LEARNERS or slots != 1:
        return {}
    rate = metrics["sum_rate_bps_hz"].to_numpy()
    out: dict[str, object] = {}
    if {"evaluations", "initial_bps_hz"} <= set(metrics.columns):
        out["evaluations"] = int(metrics["evaluations"].max())
        out |= paired_ratio(cfg, "sum_rate_over_initial", rate, metrics["initial_bps_hz"].to_numpy())
    if mcfg.reference and "reference_bps_hz" in metrics.columns:
        out["reference"] = mcfg.reference
        out |= paired_ratio(cfg, "sum_rate_over_reference", rate, metrics["reference_bps_hz"].to_numpy())
    return out


def decision_ms(metrics: pd.DataFrame) -> dict[str, float]:
    """A method that times each decision (`decision_s`: method=unfolded, a frozen DDPG policy): the median and the
    longest, in ms."""
    if "decision_s" not in metrics.columns:
        return {}
    seconds = metrics["decision_s"]
    return {"decision_ms": float(seconds.median() * 1e3), "decision_ms_max": float(seconds.max() * 1e3)}


def rate_summary(
    cfg: RootConfig,
    metrics: pd.DataFrame,
    pt_w: float,
    modulus_error: float,
    between: dict[str, object] | None = None,
) -> dict[str, object]:
    """The part of every evaluation's summary that scores it: the mean sum rate, its spread and its interval over
    the realizations (`intervals.nonnegative_interval` at `ci.level`: none from fewer than `intervals.MIN_DRAWS`
    draws, and then `intervals` says why; then `between`), the mean throughput in Gbit/s, the largest power over
    P_t and the largest modulus error."""
    rate = metrics["sum_rate_bps_hz"]
    note = intervals.few_draws(len(rate))
    return {
        "sum_rate_bps_hz": float(rate.mean()),
        "sum_rate_std": float(rate.std(ddof=0)),
        **intervals.columns("sum_rate", intervals.nonnegative_interval(rate.to_numpy(), cfg.ci.level)),
        **({"intervals": note} if note else {}),
        **(between or {}),
        "throughput_gbps": float(metrics["throughput_bps"].mean() / 1e9),
        "max_power_over_pt": float(metrics["power_w"].max() / pt_w),
        "max_modulus_error": modulus_error,
    }


def paired_ratio(cfg: RootConfig, name: str, value: np.ndarray, reference: np.ndarray) -> dict[str, object]:
    """{name: mean(value) / mean(reference), name_ci_low, name_ci_high}: the ratio of two rates [R] on the same
    draws and its paired interval (`intervals.ratio_interval` at `ci.level`, `ci.resamples`, the resampling seeded
    by `seed`), intersected with [0, inf) as a ratio of rates is; none from fewer than `intervals.MIN_DRAWS`."""
    ci = cfg.ci
    rng = intervals.resampling_rng(cfg.seed)
    interval = intervals.nonnegative(intervals.ratio_interval(value, reference, rng, ci.level, ci.resamples))
    return {name: fraction_of(float(np.mean(value)), float(np.mean(reference))), **intervals.columns(name, interval)}


def solution_arrays(solution: Solution, method: str, rate: np.ndarray) -> dict[str, np.ndarray]:
    """solution.npz's arrays: F, hop, method, theta1..thetaI, sum_rate_bps_hz and, for an iterative method, history."""
    arrays = {"F": solution.F.cpu().numpy(), "hop": np.asarray(solution.hop), "method": np.asarray(method)}
    for i, theta in enumerate(solution.thetas, start=1):
        arrays[f"theta{i}"] = theta.cpu().numpy()
    arrays["sum_rate_bps_hz"] = rate
    if solution.history is not None:
        arrays["history"] = solution.history.double().cpu().numpy()
    return arrays
