r"""`ristool evaluate speed_m_s=V`: each decision scored on the moving channel after its latency.

The channel is a sequence at steps (frames) of `motion.interval_ms` (`channels.sequence`); decisions are made back
to back and each is in force from its landing until the next one lands (`timeline`). The latency is
`latency_ms` (the same on every machine) or, where that is null, the method's median decision time measured on
this machine (`measured_latency_s`, through the decision timer: one channel, one thread, warm, from the channel
it knows to F and every phase; once per process for the same decisions, `process_latency_s`). The rate of step n
is the sum rate of decision j(n) on the true channel of step n; a realization's `sum_rate_bps_hz` is the mean
over the scored steps: every step while the first `motion.decisions` decisions are in force (from k to
(decisions + 1) k - 1, or to the end of the sequence), or `motion.samples` of them evenly spaced where there are
more (only the decisions in force at a scored step are made, unless `motion.warm_start` chains them all). The span
scored is the same number of decisions for a fast method as for a slow one, so that a fast one is not scored over
a walk of seconds. `static_bps_hz` is decision 0 on step 0: what `ristool evaluate` without speed_m_s gives for
the same config, to the bit (every decision is made with the generators a static evaluation uses: the method's
seeded by `seed`, the estimation error's by seed + CSI_SEED_OFFSET + j). With `motion.warm_start`, decision j
starts from decision j - 1 (`Method.warm_start`).

The arrays of solution.npz: decision 0's F and phases, the rate of every scored step `rates_bps_hz` [R, S],
`scored_steps` [S], `decision_steps` [J] and `interval_s`.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
import torch

from ristool.channels.channel_set import Channels
from ristool.channels.sequence import ChannelSequence, draw_sequence
from ristool.config.compose import to_yaml
from ristool.config.schema import RootConfig
from ristool.evaluation.scoring import (
    achieved_sinr,
    modulus_errors,
    rate_columns,
    rates_bps_hz,
    solution_arrays,
)
from ristool.evaluation.solving import decide, known_channels, on_device
from ristool.evaluation.timeline import Timeline, lag_steps, time_average, timeline
from ristool.evaluation.timer import time_decisions
from ristool.methods import Solution
from ristool.system_model import transmit_power

TIMED_DECISIONS = 3
"""Realizations whose single-channel decisions `measured_latency_s` times (after one untimed, warm-up decision)."""

_MEASURED_S: dict[str, float] = {}  # measured latencies of this process, by `latency_key`


def measured_latency_s(cfg: RootConfig, sequence: ChannelSequence, device: torch.device) -> float:
    """The method's median decision time (s) on single channels (`timer.time_decisions`): realizations
    0..TIMED_DECISIONS-1 of step 0, each decided alone on one thread after one untimed decision; with
    `motion.warm_start`, each timed decision is a warm one on the channel one cold latency later, from the cold
    decision."""
    static = on_device(cfg, sequence.static, device)
    count = min(TIMED_DECISIONS, static.shape[0])
    known = [known_channels(cfg, static.realization(r), 0) for r in range(count)]
    cold, cold_s = time_decisions(lambda r: decide(cfg, known[r]), count, device)
    if not cfg.motion.warm_start:
        return statistics.median(cold_s)
    step = min(lag_steps(statistics.median(cold_s), sequence.interval_s), sequence.steps - 1)
    later = on_device(cfg, sequence.at(step), device)
    known_later = [known_channels(cfg, later.realization(r), 0) for r in range(count)]
    _, warm_s = time_decisions(lambda r: decide(cfg, known_later[r], cold[r]), count, device)
    return statistics.median(warm_s)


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


@dataclass
class MovingScore:
    """A moving evaluation's result: metrics.csv's rows, solution.npz's arrays, decision 0 and its (static)
    channels, the latency and whether it was measured, and the timeline."""

    metrics: pd.DataFrame
    arrays: dict[str, np.ndarray]
    static_solution: Solution
    static_channels: Channels
    latency_s: float
    measured: bool
    plan: Timeline
    modulus_error: float


def decisions_in_time(
    cfg: RootConfig, sequence: ChannelSequence, plan: Timeline, static_channels: Channels, device: torch.device
) -> dict[int, Solution]:
    """Every decision `plan` needs, decision j on (the estimate of) step j k, from decision j - 1 where warm."""
    solutions: dict[int, Solution] = {}
    previous: Solution | None = None
    for j in plan.decisions:
        if sequence.speed_m_s == 0 and not cfg.motion.warm_start and j > 0 and cfg.csi_error == 0:
            solutions[int(j)] = solutions[0]  # the same channel, estimate and generator: the same decision
            continue
        step = int(j) * plan.lag
        channels = static_channels if step == 0 else on_device(cfg, sequence.at(step), device)
        start = previous if cfg.motion.warm_start else None
        previous = solutions[int(j)] = decide(cfg, known_channels(cfg, channels, int(j)), start)
    return solutions


def evaluate_moving(cfg: RootConfig, device: torch.device) -> MovingScore:
    """The configured method on the moving sequence of every realization (module docstring)."""
    sequence = draw_sequence(cfg)
    measured = cfg.latency_ms is None
    latency_s = process_latency_s(cfg, sequence, device) if cfg.latency_ms is None else cfg.latency_ms * 1e-3
    motion = cfg.motion
    plan = timeline(latency_s, sequence.interval_s, sequence.steps, motion.decisions, motion.samples, motion.warm_start)
    static_channels = on_device(cfg, sequence.static, device)
    solutions = decisions_in_time(cfg, sequence, plan, static_channels, device)
    static_solution = solutions[0]  # scored step k is decision 0's: there is always one
    share = torch.ones(static_channels.shape[1])
    static_rate = rates_bps_hz(achieved_sinr(static_channels, static_solution), share)

    rates, sinrs = [], []
    for step in plan.scored:
        rho = achieved_sinr(on_device(cfg, sequence.at(int(step)), device), solutions[plan.in_force(int(step))])
        rates.append(rates_bps_hz(rho, share))
        sinrs.append(rho.double().mean(-1).cpu().numpy())
    rate_t = np.stack(rates, -1)  # [R, S]
    rate = time_average(rate_t)
    made = [solutions[int(j)] for j in plan.decisions]
    power_w = torch.stack([transmit_power(s.F) for s in made]).amax(0).double().cpu().numpy()
    metrics = rate_columns(cfg, sequence.static, static_solution.hop, rate, power_w, np.mean(sinrs, 0))
    moving_columns = {
        "speed_m_s": cfg.speed_m_s,
        "latency_ms": latency_s * 1e3,
        "latency_measured": measured,
        "lag_steps": plan.lag,
        "decisions": len(plan.decisions),
        "warm_start": cfg.motion.warm_start,
        "static_bps_hz": static_rate,
    }
    for column, values in moving_columns.items():
        metrics[column] = values
    arrays = solution_arrays(static_solution, cfg.method.name, static_rate)
    arrays.update(
        {
            "rates_bps_hz": rate_t,
            "scored_steps": plan.scored,
            "decision_steps": plan.decisions * plan.lag,
            "interval_s": np.asarray(sequence.interval_s),
        }
    )
    modulus = max(float(modulus_errors(s.thetas).max(initial=0.0)) for s in made)
    return MovingScore(metrics, arrays, static_solution, static_channels, latency_s, measured, plan, modulus)


def instant_rates(cfg: RootConfig, steps: np.ndarray, device: torch.device) -> np.ndarray:
    """The instant oracle's rates [R, S]: at each of `steps` of the moving sequence (`draw_sequence`, the one
    `evaluate_moving` scores), the configured method's decision on that step's own channel, landing at once and
    scored on it, so that beside a tracker's rates on the same steps it separates what latency costs from what
    the walk and the optimiser's choice of basin cost."""
    sequence = draw_sequence(cfg)
    rates = []
    for step in steps:
        channels = on_device(cfg, sequence.at(int(step)), device)
        solution = decide(cfg, known_channels(cfg, channels, 0))
        rates.append(rates_bps_hz(achieved_sinr(channels, solution), torch.ones(channels.shape[1])))
    return np.stack(rates, -1)
