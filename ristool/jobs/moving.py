r"""`ristool evaluate speed_m_s=V`: each decision scored on the moving channel after its latency.

The channel is a sequence at steps (frames) t_n = n dt (`channels.sequence`). A method decides back to back, as a
receiver with one processor would: decision j is made on the channel (or its estimate, `csi_error`) at step
j k and lands k steps later, where it stays in force until the next one lands,

    k = max(1, ceil(latency / dt))   frames from a decision's channel to its landing,
    decision in force at step n >= k:  j(n) = floor(n / k) - 1, made on step j(n) k, so n - j(n) k in [k, 2k).

The latency is `latency_ms` (the same on every machine) or, where that is null, the method's median decision time
measured on this machine (`measured_latency_s`: one channel, one thread, warm, from the channel to F and every
phase; once per process for the same decisions, `process_latency_s`). The rate of step n is the sum rate of decision j(n) on the true channel of step n; a realization's
`sum_rate_bps_hz` is the mean over the scored steps: every step while the first `motion.decisions` decisions are
in force (from k to (decisions + 1) k - 1, or to the end of the sequence), or `motion.samples` of them evenly
spaced where there are more (only the decisions in force at a scored step are made, unless `motion.warm_start`
chains them all). The span scored is the same number of decisions for a fast method as for a slow one, so that a
fast one is not scored over a walk of seconds. `static_bps_hz` is decision 0 on step 0: what `ristool
evaluate` without speed_m_s gives for the same config, to the bit (every decision is made with the generators a
static evaluation uses: the method's seeded by `seed`, the estimation error's by seed + CSI_SEED_OFFSET + j).
With `motion.warm_start`, decision j starts from decision j - 1 (`Method.warm_start`).

Writes config.yaml, metrics.csv (one row per realization) and solution.npz: decision 0's F and phases, the rate
of every scored step `rates_bps_hz` [R, S], `scored_steps` [S], `decision_steps` [J] and `interval_s`.
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from ristool.channels.channel_set import Channels, ChannelSet
from ristool.channels.csi import estimated_channels
from ristool.channels.sequence import ChannelSequence, draw_sequence
from ristool.config.compose import to_yaml
from ristool.config.schema import RootConfig
from ristool.errors import RistoolError
from ristool.io_atomic import npz_writer, text_writer
from ristool.jobs.run_folder import config_document, default_run_dir, write_run_folder
from ristool.jobs.scoring import (
    CSI_SEED_OFFSET,
    Evaluation,
    achieved_sinr,
    modulus_errors,
    quantised,
    rates_bps_hz,
    setting_columns,
    solution_arrays,
    solve,
)
from ristool.methods import Solution
from ristool.methods.base import fraction_of
from ristool.system_model import DTYPES, resolve_device, transmit_power
from ristool.threads import one_thread

TIMED_DECISIONS = 3
"""Realizations whose single-channel decisions `measured_latency_s` times (after one untimed, warm-up decision)."""

_MEASURED_S: dict[str, float] = {}  # measured latencies of this process, by `latency_key`


@dataclass(frozen=True)
class Schedule:
    """When decisions are made and which steps are scored: a decision lands `lag` = k steps after its channel."""

    lag: int
    scored: np.ndarray  # steps [S], ascending, each >= lag
    decisions: np.ndarray  # decision indices j [J] made (step j k each), ascending

    def in_force(self, step: int) -> int:
        """j(n) = floor(n / k) - 1: the decision in force at step `step` (>= k)."""
        return step // self.lag - 1


def lag_steps(latency_s: float, interval_s: float) -> int:
    """k = max(1, ceil(latency / dt)): a decision lands on the first frame after its latency."""
    return max(1, math.ceil(latency_s / interval_s - 1e-9))


def schedule(
    latency_s: float, interval_s: float, steps: int, decisions: int, samples: int, warm_start: bool
) -> Schedule:
    """The scored steps (every one while `decisions` decisions are in force, from the first landing k to
    (decisions + 1) k - 1 or the sequence's end, `samples` evenly spaced where there are more) and the decisions
    they need (all of 0..max with a warm start, which chains them)."""
    k = lag_steps(latency_s, interval_s)
    if k >= steps:
        raise RistoolError(
            f"latency {latency_s * 1e3:.4g} ms: longer than the sequence ({(steps - 1) * interval_s * 1e3:.4g} ms,"
            " motion.duration_ms), so no decision lands; expected a shorter latency_ms or a longer motion.duration_ms"
        )
    scored = np.arange(k, min(steps, (decisions + 1) * k))
    if len(scored) > samples:
        scored = np.unique(np.round(np.linspace(scored[0], scored[-1], samples)).astype(int))
    needed = np.unique(scored // k - 1)
    return Schedule(k, scored, np.arange(needed.max() + 1) if warm_start else needed)


def time_average(rate_t: np.ndarray) -> np.ndarray:
    """The mean over the last axis as x_0 + mean(x - x_0): the same number, and exactly x_0 where every step's
    rate is x_0 (a user standing still), which a plain mean of equal numbers is not always."""
    first = rate_t[..., :1]
    return (first + (rate_t - first).mean(-1, keepdims=True))[..., 0]


def _device_channels(cfg: RootConfig, channel_set: ChannelSet, device: torch.device) -> Channels:
    return Channels.from_set(channel_set, device, DTYPES[cfg.precision.value])


def known_channels(cfg: RootConfig, channels: Channels, decision: int) -> Channels:
    """What decision `decision` is made on: the estimate of `channels` (the true ones of its step), its error
    from a generator seeded seed + CSI_SEED_OFFSET + `decision` (decision 0's is a static evaluation's)."""
    return estimated_channels(
        channels, cfg.csi_error, torch.Generator().manual_seed(cfg.seed + CSI_SEED_OFFSET + decision)
    )


def decide(cfg: RootConfig, known: Channels, start: Solution | None = None) -> Solution:
    """One decision on `known`: the method (from `start` where warm) and the phase quantisation, with the
    method's generator seeded as a static evaluation's."""
    return quantised(cfg, known, solve(cfg, known, torch.Generator().manual_seed(cfg.seed), start))


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def measured_latency_s(cfg: RootConfig, sequence: ChannelSequence, device: torch.device) -> float:
    """The method's median decision time (s) on single channels, from the channel it knows to F and every phase:
    realizations 0..TIMED_DECISIONS-1 of step 0, each decided alone on one thread after one untimed decision;
    with `motion.warm_start`, each timed decision is a warm one on the channel one cold latency later, from the
    cold decision. A method that times its own decision (`decision_s`, method=unfolded, whose solver also
    repeats its first decision and computes the untrained policy's rate for metrics.csv) gives that time."""
    static = _device_channels(cfg, sequence.static, device)
    count = min(TIMED_DECISIONS, static.shape[0])

    def timed(channels: Channels, start: Solution | None = None) -> tuple[float, Solution]:
        known = known_channels(cfg, channels, 0)
        _sync(device)
        begin = time.perf_counter()
        solution = decide(cfg, known, start)
        _sync(device)
        seconds = time.perf_counter() - begin
        own = solution.extras.get("decision_s")
        return (float(np.median(own)) if own is not None else seconds), solution

    with one_thread():
        timed(static.realization(0))
        cold = [timed(static.realization(r)) for r in range(count)]
        cold_s = statistics.median(seconds for seconds, _ in cold)
        if not cfg.motion.warm_start:
            return cold_s
        step = min(lag_steps(cold_s, sequence.interval_s), sequence.steps - 1)
        later = _device_channels(cfg, sequence.at(step), device)
        warm = [timed(later.realization(r), solution)[0] for r, (_, solution) in enumerate(cold)]
    return statistics.median(warm)


def latency_key(cfg: RootConfig) -> str:
    """What a measured latency depends on: the whole config but the run folder and, for cold decisions, the speed
    (they are timed on the static draw, the same at every speed)."""
    speed = cfg.speed_m_s if cfg.motion.warm_start else 0.0
    return to_yaml(replace(cfg, output_dir=None, speed_m_s=speed))


def process_latency_s(cfg: RootConfig, sequence: ChannelSequence, device: torch.device) -> float:
    """`measured_latency_s`, measured once per process and `latency_key`: a sweep's jobs at several speeds, run
    one after another in one worker, share one measurement of the same decisions."""
    key = latency_key(cfg)
    if key not in _MEASURED_S:
        _MEASURED_S[key] = measured_latency_s(cfg, sequence, device)
    return _MEASURED_S[key]


def evaluate_moving(cfg: RootConfig, overrides: list[str]) -> Evaluation:
    """The configured method on the moving sequence of every realization (module docstring)."""
    device = resolve_device(cfg.device.value)
    sequence = draw_sequence(cfg)
    measured = cfg.latency_ms is None
    latency_s = process_latency_s(cfg, sequence, device) if cfg.latency_ms is None else cfg.latency_ms * 1e-3
    motion = cfg.motion
    plan = schedule(latency_s, sequence.interval_s, sequence.steps, motion.decisions, motion.samples, motion.warm_start)

    static_channels = _device_channels(cfg, sequence.static, device)
    solutions: dict[int, Solution] = {}
    previous: Solution | None = None
    for j in plan.decisions:
        if sequence.speed_m_s == 0 and not motion.warm_start and j > 0 and cfg.csi_error == 0:
            solutions[int(j)] = solutions[0]  # the same channel, estimate and generator: the same decision
            continue
        step = int(j) * plan.lag
        channels = static_channels if step == 0 else _device_channels(cfg, sequence.at(step), device)
        start = previous if motion.warm_start else None
        previous = solutions[int(j)] = decide(cfg, known_channels(cfg, channels, int(j)), start)
    static_solution = solutions[0]  # scored step k is decision 0's: there is always one
    K = static_channels.shape[1]
    share = torch.ones(K)
    static_rate = rates_bps_hz(achieved_sinr(static_channels, static_solution), share)

    rates, sinrs = [], []
    for step in plan.scored:
        channels = _device_channels(cfg, sequence.at(int(step)), device)
        rho = achieved_sinr(channels, solutions[plan.in_force(int(step))])
        rates.append(rates_bps_hz(rho, share))
        sinrs.append(rho.double().mean(-1).cpu().numpy())
    rate_t = np.stack(rates, -1)  # [R, S]
    rate = time_average(rate_t)
    made = [solutions[int(j)] for j in plan.decisions]
    power_w = torch.stack([transmit_power(s.F) for s in made]).amax(0).double().cpu().numpy()
    modulus = max(float(modulus_errors(s.thetas).max(initial=0.0)) for s in made)
    static_set = sequence.static
    metrics = pd.DataFrame(
        {
            **setting_columns(cfg, static_set, static_solution.hop),
            "sum_rate_bps_hz": rate,
            "throughput_bps": rate * static_set.bandwidth_hz,
            "power_w": power_w,
            "mean_sinr_db": 10.0 * np.log10(np.maximum(np.mean(sinrs, 0), 1e-300)),
            "speed_m_s": cfg.speed_m_s,
            "latency_ms": latency_s * 1e3,
            "latency_measured": measured,
            "lag_steps": plan.lag,
            "decisions": len(plan.decisions),
            "warm_start": cfg.motion.warm_start,
            "static_bps_hz": static_rate,
        }
    )
    arrays = solution_arrays(static_solution, cfg.method.name, static_rate)
    arrays.update(
        {
            "rates_bps_hz": rate_t,
            "scored_steps": plan.scored,
            "decision_steps": plan.decisions * plan.lag,
            "interval_s": np.asarray(sequence.interval_s),
        }
    )
    run_dir = Path(cfg.output_dir) if cfg.output_dir else default_run_dir("evaluate")
    files = {"metrics.csv": text_writer(metrics.to_csv(index=False)), "solution.npz": npz_writer(arrays)}
    write_run_folder(run_dir, files, config_document(cfg, overrides, str(device)))
    summary = {
        "method": cfg.method.name,
        "hop": static_solution.hop,
        "realizations": len(metrics),
        "speed_m_s": cfg.speed_m_s,
        "latency_ms": latency_s * 1e3,
        "latency": "measured" if measured else "set",
        "decisions": len(plan.decisions),
        "sum_rate_bps_hz": float(rate.mean()),
        "sum_rate_std": float(rate.std(ddof=0)),
        "static_bps_hz": float(static_rate.mean()),
        "kept": fraction_of(float(rate.mean()), float(static_rate.mean())),
        "throughput_gbps": float(metrics["throughput_bps"].mean() / 1e9),
        "max_power_over_pt": float(power_w.max() / static_set.pt_w),
        "max_modulus_error": modulus,
        "run_dir": str(run_dir),
    }
    return Evaluation(run_dir, metrics, summary, static_channels, static_solution)
