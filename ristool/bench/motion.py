"""`python -m ristool.bench motion`: how short a decision's latency must be for a moving user.

On the Fig. 3 setting (two hops, 10 m, 5 W), the trained policy of `make motion` and ZF decide back to back with
a set latency (`latency_ms`, the same on every machine) on 8 draws, at 0.3, 1 and 3 m/s, on frames of 0.05 ms
(finer than the default 0.1 ms, so that the shortest latencies are resolved); four decisions scored per draw.
Each row: the share of the method's own static rate it keeps (`kept`), and the policy's rate over manifold's
static rate on the same draws (`of_optimum`), each with its 95 % interval on the draws. `--assemble DOCUMENT` fills its block `motion/latency`.

`--channels`: the same question across channel models (`CHANNEL_MODELS`: Rayleigh, Rician K = 3, 7 and 15 dB,
pure LOS, the paper's eq. 1, plane and spherical wavefronts): manifold's static optimum landing after a set
latency of 0.05 ms to 0.1 s, at 0.3, 1 and 3 m/s, 8 draws of seed 21, one decision scored; the share of its static
rate kept (results/bench/motion/channels.csv, with its interval), the latency at which it keeps 0.9 per model and
speed (channels_latency.md, beside the fading's coherence time), and the figure (channels.png, kept share against
latency, a line per channel model).

`--tracking`: warm-started updates as trackers on Rayleigh, los K = 7 and 15 dB, pure LOS, multiray and the
street canyon, 32 draws: the manifold tracker (one restart from the previous decision, its iterations capped at
1, 3 or 10 or run to its tolerance), the plain 2-layer policy cold and warm (`motion.warm_start`), and the trained
policy of `--policy` where it is there, each update after its latency measured here, at 0.3, 1 and 3 m/s (the
street canyon, each frame a trace, at 1 m/s); each beside manifold's static optimum and an instant oracle's rate
on the same frames (tracking.md; in numbers tracking_shares.csv, which claim 8's rows per channel model read).

Writes results/bench/motion/latency.csv and .md.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from ristool import api, benchmarks, intervals
from ristool.bench.timing import PLAIN_POLICY, write_png
from ristool.config.compose import load_config
from ristool.errors import RistoolError
from ristool.evaluation.timeline import lag_steps
from ristool.figures.motion import channels_figure, crossing_m_s
from ristool.physics.link_budget import coherence_time_s
from ristool.tables import Rows, fill_blocks, write_table

SETTING = ["system=fig3", "hop=2", "distance=10", "profile.realizations=8"]
FRAME_MS = 0.05
MOTION = [f"motion.interval_ms={FRAME_MS:g}", "motion.decisions=4"]
SPEEDS_M_S = (0.3, 1.0, 3.0)
LATENCIES_MS = (0.05, 0.1, 0.2, 0.3, 0.5, 0.85)
POLICY = Path("results/models/motion/fig3/checkpoint.pt")
FAMILY, PART = "motion", "latency"
CPU = torch.device("cpu")


def share(metrics: pd.DataFrame, reference: pd.Series | None = None) -> tuple[float, intervals.Interval]:
    """A moving evaluation's mean rate over its static one (the summary's `kept`), or over `reference` (the
    static optimum's rates on the same draws, in the same order), and its interval on the same draws
    (`intervals.ratio_interval`)."""
    rate = metrics["sum_rate_bps_hz"].to_numpy(float)
    static = (metrics["static_bps_hz"] if reference is None else reference).to_numpy(float)
    return rate.mean() / static.mean(), intervals.ratio_interval(rate, static, np.random.default_rng(0))


def kept(metrics: pd.DataFrame, reference: pd.Series | None = None) -> str:
    """`share` as a table writes it: '0.980 [0.940, 1.020]'."""
    value, span = share(metrics, reference)
    return f"{value:.3f} {span.text()}"


def run(out: Path, policy: Path = POLICY) -> pd.DataFrame:
    """The table (module docstring), written row by row to `out`/latency.csv and .md."""
    if not policy.is_file():
        raise RistoolError(f"{policy}: no trained policy; run make motion first (it trains it)")
    runs = out / "runs"
    optimum = api.evaluate("overwrite=true", *SETTING, "method=manifold", output_dir=str(runs / "manifold")).metrics[
        "sum_rate_bps_hz"
    ]
    keys = [*SETTING, *MOTION]
    trained = [*PLAIN_POLICY, "method.layers=4", f"method.checkpoint={policy}", "method.reference=null"]
    rows = Rows(out, PART)
    for speed in SPEEDS_M_S:
        for latency in LATENCIES_MS:
            moving = [f"speed_m_s={speed:g}", f"latency_ms={latency:g}"]
            name = f"{speed:g}_{latency:g}"
            held = api.evaluate(
                "overwrite=true", *keys, *trained, *moving, output_dir=str(runs / f"policy_{name}")
            ).metrics
            zf = api.evaluate(
                "overwrite=true", *keys, "method=zf", *moving, output_dir=str(runs / f"zf_{name}")
            ).metrics
            k = lag_steps(latency * 1e-3, FRAME_MS * 1e-3)
            rows.append(
                {
                    "speed (m/s)": f"{speed:g}",
                    "latency (ms)": f"{latency:g}",
                    "channel age (ms)": f"{k * FRAME_MS:.2f}-{(2 * k - 1) * FRAME_MS:.2f}",
                    "policy: kept": kept(held),
                    "policy: of optimum": kept(held, optimum),
                    "ZF: kept": kept(zf),
                }
            )
    return pd.DataFrame(list(rows))


TRACED_MODEL = "street canyon (ray-traced)"
TRACED_FRAMES = 4  # a traced model's frames per latency: each frame traces the users' links again
CHANNEL_MODELS: dict[str, list[str]] = {
    "rayleigh": ["channel=rayleigh"],
    "los, K = 3 dB": ["channel=los", "channel.k_factor_db=3"],
    "los, K = 7 dB": ["channel=los", "channel.k_factor_db=7"],
    "los, K = 7 dB, spherical": ["channel=los", "channel.k_factor_db=7", "channel.wavefront=spherical"],
    "los, K = 15 dB": ["channel=los", "channel.k_factor_db=15"],
    "los, pure LOS": ["channel=los", "channel.k_factor_db=null"],
    "multiray (eq. 1)": ["channel=multiray"],
    TRACED_MODEL: ["channel=raytraced"],
}
"""The channel models of the study across models (`run_channels`): Rayleigh, the Rician links at measured
indoor K factors (3GPP TR 38.901's 7 +- 4 dB, mmMAGIC's about 15 dB at 100-120 GHz), pure LOS, and the paper's
eq. 1, with plane wavefronts and, at K = 7 dB, spherical; and Sionna RT's street canyon (`channel=raytraced`, its
defaults), the users' links traced again at every frame, on `TRACED_FRAMES` frames a latency."""
CHANNELS_SYSTEM = ["system=fig3", "hop=2", "distance=10", "seed=21", "profile.realizations=8"]
CHANNELS_SETTING = [*CHANNELS_SYSTEM, "method=manifold"]
CHANNELS_LATENCIES_MS = (0.05, 0.1, 0.3, 1.0, 3.0, 10.0, 100.0)
KEPT_SHARE = 0.9  # the share of its static rate whose latency the study's second table gives
CHANNELS_PART, CHANNELS_SUMMARY, CHANNELS_KEPT = "channels", "channels_latency", "channels_kept"


def frame_ms(name: str, latency_ms: float) -> float:
    """The frame of channel model `name` at `latency_ms`: `FRAME_MS` (the latency, where shorter); a traced
    model's `TRACED_FRAMES` to the latency, each frame a trace of the users' links."""
    if name == TRACED_MODEL:
        return latency_ms / TRACED_FRAMES
    return min(FRAME_MS, latency_ms)


def channel_kept(name: str, speed: float, latency_ms: float, runs: Path) -> dict[str, object]:
    """Manifold's decision on channel model `name`, landing `latency_ms` after its channel, the users walking at
    `speed`: the share of its static rate it keeps over one decision's time in force (8 draws), with its interval."""
    moving = [
        f"speed_m_s={speed:g}",
        f"latency_ms={latency_ms:g}",
        "motion.decisions=1",
        f"motion.interval_ms={frame_ms(name, latency_ms):g}",
        f"motion.duration_ms={2.5 * latency_ms + 1:g}",
    ]
    folder = runs / f"{re.sub('[^a-z0-9]+', '_', name)}_{speed:g}_{latency_ms:g}"
    summary = api.evaluate(
        "overwrite=true", *CHANNELS_SETTING, *CHANNEL_MODELS[name], *moving, output_dir=str(folder)
    ).summary
    kept = {key: float(str(summary[key])) for key in ("kept", "kept_ci_low", "kept_ci_high")}
    return {"channel": name, "speed_m_s": speed, "latency_ms": latency_ms, **kept}


def latency_for(rows: pd.DataFrame, share: float = KEPT_SHARE) -> float:
    """The latency (ms) at which one channel model's kept share at one speed falls below `share`, interpolated in
    log latency between the swept latencies (`figures.motion.crossing_m_s` on latency); NaN: never on the grid,
    0: already at the shortest."""
    rows = rows.sort_values("latency_ms")
    return crossing_m_s(rows["latency_ms"].to_numpy(), (rows["kept"] - share).to_numpy())


def channels_summary(table: pd.DataFrame, frequency_hz: float) -> pd.DataFrame:
    """Per channel model and speed: the latency at which a decision keeps `KEPT_SHARE` of its static rate (from
    its mean, and from its interval's ends: the range the latency lies in), beside the fading's coherence time."""
    rows = []
    for (name, speed), group in table.groupby(["channel", "speed_m_s"], sort=False):
        ends = [latency_for(group.assign(kept=group[c])) for c in ("kept_ci_low", "kept_ci_high")]
        rows.append(
            {
                "channel": name,
                "speed (m/s)": f"{speed:g}",
                f"latency keeping {KEPT_SHARE:g} (ms)": f"{latency_for(group):.3g}",
                "its range from the interval (ms)": f"{ends[0]:.3g}-{ends[1]:.3g}",
                "fading coherence time (ms)": f"{coherence_time_s(frequency_hz, float(speed)) * 1e3:.3g}",
            }
        )
    return pd.DataFrame(rows)


def channels_kept(table: pd.DataFrame) -> pd.DataFrame:
    """The study's rows as one line per channel model and speed, a column per latency: the kept share and its
    interval ('0.980 [0.940, 1.020]')."""
    rows = []
    for (name, speed), group in table.groupby(["channel", "speed_m_s"], sort=False):
        row = {"channel": name, "speed (m/s)": f"{speed:g}"}
        for r in group.sort_values("latency_ms").itertuples():
            span = intervals.Interval(r.kept_ci_low, r.kept_ci_high, intervals.LEVEL, 0, "ratio")
            row[f"{r.latency_ms:g} ms"] = f"{r.kept:.3f} {span.text(2)}"
        rows.append(row)
    return pd.DataFrame(rows)


def run_channels(out: Path, figure: Path | None = None) -> pd.DataFrame:
    """The motion study across channel models: every `CHANNEL_MODELS` entry, `SPEEDS_M_S` and
    `CHANNELS_LATENCIES_MS`, manifold deciding (its static optimum, landing after a set latency); writes
    `out`/channels.csv and .md as rows come, then `out`/channels_kept.md (a line per model and speed),
    channels_latency.md, and the figure (`figure`, and `out`/channels.png)."""
    rows = Rows(out, CHANNELS_PART)
    for name in CHANNEL_MODELS:
        for speed in SPEEDS_M_S:
            for latency in CHANNELS_LATENCIES_MS:
                rows.append(channel_kept(name, speed, latency, out / "runs"))
    table = pd.DataFrame(list(rows))
    frequency_hz = load_config([]).system.frequency_hz
    write_table(channels_summary(table, frequency_hz), out, CHANNELS_SUMMARY)
    write_table(channels_kept(table), out, CHANNELS_KEPT)
    write_png(channels_figure(table, KEPT_SHARE), out / "channels.png", figure)
    return table


TRACKING_CHANNELS = (
    "rayleigh",
    "los, K = 7 dB",
    "los, K = 15 dB",
    "los, pure LOS",
    "multiray (eq. 1)",
    TRACED_MODEL,
)
TRACKING_DRAWS = 32
TRACKER_ITERATIONS = (1, 3, 10, None)  # the manifold tracker's cap on an update's iterations; None: its tolerance
TRACKERS: dict[str, list[str]] = {
    **{
        f"manifold tracker, {'to tolerance' if n is None else f'{n} iteration' + 's' * (n > 1)} an update": [
            "method=manifold",
            "method.warm_restarts=1",
            f"method.warm_iterations={'null' if n is None else n}",
        ]
        for n in TRACKER_ITERATIONS
    },
    "unfolded L2, untrained": [*PLAIN_POLICY, "method.layers=2"],
    "zf (no RIS)": ["method=zf"],
}
"""The trackers of `run_tracking`: the manifold tracker (its defaults for the first decision, then each update
one restart from the previous decision, cut at `TRACKER_ITERATIONS`: warm only), the plain 2-layer policy cold
(from its own start) and warm (from the previous decision: a tracker's update), and ZF, which has no phases to
track; with `policy`, the trained policy of `make motion` (`TRAINED`) beside them, cold and warm."""
WARM_ONLY = "manifold tracker"  # trackers only warm: cold, the first is manifold's static decision itself
TRAINED = "unfolded L4, trained (make motion)"
TRACKING_PART = "tracking"
TRACKING_SHARES = benchmarks.MOTION_TRACKING_CSV.stem  # the same rows in numbers, which `ristool report` reads
TRACED_SPEEDS_M_S = (1.0,)  # the traced model's speeds: its frames are traces, each about 0.1 s a draw
ORACLE_FRAMES = 4  # scored frames of a tracker on which the instant oracle decides afresh


def trackers(policy: Path | None) -> dict[str, list[str]]:
    """`TRACKERS`, and the trained policy at `policy` where it is there."""
    if policy is None or not policy.is_file():
        return TRACKERS
    trained = [*PLAIN_POLICY, "method.layers=4", f"method.checkpoint={policy}", "method.reference=null"]
    return {**TRACKERS, TRAINED: trained}


def tracking_runs(name: str, policy: Path | None) -> list[tuple[str, list[str], bool]]:
    """(label, overrides, warm start) of every tracker run on channel model `name`: the manifold trackers warm
    only, ZF cold only, the others both; on the traced model (each frame a trace) only the warm ones."""
    runs = []
    for label, tracker in trackers(policy).items():
        starts = (True,) if label.startswith(WARM_ONLY) else (False,) if label.startswith("zf") else (False, True)
        runs += [(label, tracker, warm) for warm in starts if warm or name != TRACED_MODEL]
    return runs


def tracking_table(shares: pd.DataFrame) -> pd.DataFrame:
    """`run_tracking`'s rows in numbers (`benchmarks.MOTION_TRACKING_COLUMNS`) as the document's table: each
    share beside its interval."""

    def text(r: pd.Series, name: str) -> str:
        span = intervals.Interval(r[f"{name}_ci_low"], r[f"{name}_ci_high"], intervals.LEVEL, int(r["draws"]), "")
        return f"{r[name]:.3f} {span.text()}"

    return pd.DataFrame(
        {
            "channel": shares["channel"],
            "speed (m/s)": shares["speed_m_s"].map("{:g}".format),
            "tracker": shares["tracker"],
            "start": shares["warm_start"].map({False: "cold", True: "warm: the previous decision"}),
            "update ms (measured)": shares["update_ms"].map("{:.3g}".format),
            "kept": [text(r, "kept") for _, r in shares.iterrows()],
            "of optimum": [text(r, "of_optimum") for _, r in shares.iterrows()],
            "of instant oracle": [text(r, "of_instant") for _, r in shares.iterrows()],
        }
    )


def oracle_share(
    given: list[str], run_dir: Path, cache: dict[tuple[int, ...], np.ndarray]
) -> tuple[float, intervals.Interval]:
    """A tracker's rate over the instant oracle's (`evaluation.moving.instant_rates`: manifold's decision on each
    frame's own channel, landing at once) on `ORACLE_FRAMES` of its scored frames evenly spaced, with its
    interval on the same draws; `cache`: the oracle's rates by frames, shared by the trackers of one channel
    model and speed."""
    from ristool.evaluation.moving import instant_rates

    arrays = np.load(run_dir / "solution.npz")
    rates, steps = arrays["rates_bps_hz"], arrays["scored_steps"]
    pick = np.unique(np.round(np.linspace(0, len(steps) - 1, ORACLE_FRAMES)).astype(int))
    frames = tuple(int(n) for n in steps[pick])
    if frames not in cache:
        cache[frames] = instant_rates(load_config([*given, "method=manifold"]), np.array(frames), CPU).mean(1)
    held = rates[:, pick].mean(1)
    return held.mean() / cache[frames].mean(), intervals.ratio_interval(held, cache[frames], np.random.default_rng(0))


def run_tracking(out: Path, policy: Path | None = None) -> pd.DataFrame:
    """Warm-started updates as trackers: each of `trackers(policy)` on each of `TRACKING_CHANNELS` at
    `SPEEDS_M_S`, cold and warm (`motion.warm_start`), each decision after its own latency measured here (an
    update's time, one thread), four decisions scored per draw on frames of 0.05 ms (`TRACKING_DRAWS` draws); the
    share of its static rate it keeps, its rate over manifold's static optimum on the same draws and over the
    instant oracle's on its frames (`oracle_share`), each with its interval. Writes `out`/tracking_shares.csv
    (numbers, which claim 8's rows per channel model read) and `out`/tracking.csv/.md (the document's table)
    after every row."""
    numbers: list[dict[str, object]] = []
    runs = out / "runs" / "tracking"
    setting = [
        *CHANNELS_SYSTEM,
        f"profile.realizations={TRACKING_DRAWS}",
        f"motion.interval_ms={FRAME_MS:g}",
        "motion.decisions=4",
        "motion.duration_ms=2000",
    ]
    for name in TRACKING_CHANNELS:
        model = CHANNEL_MODELS[name]
        slug = re.sub("[^a-z0-9]+", "_", name)
        optimum = api.evaluate(
            "overwrite=true", *setting, *model, "method=manifold", output_dir=str(runs / f"{slug}_optimum")
        )
        for speed in SPEEDS_M_S if name != TRACED_MODEL else TRACED_SPEEDS_M_S:
            oracle: dict[tuple[int, ...], np.ndarray] = {}
            for label, tracker, warm in tracking_runs(name, policy):
                moving = [f"speed_m_s={speed:g}", f"motion.warm_start={str(warm).lower()}"]
                folder = runs / f"{slug}_{speed:g}_{re.sub('[^a-z0-9]+', '_', label)}_{warm}"
                evaluation = api.evaluate("overwrite=true", *setting, *model, *tracker, *moving, output_dir=str(folder))
                metrics = evaluation.metrics
                row: dict[str, object] = {
                    "channel": name,
                    "speed_m_s": speed,
                    "tracker": label,
                    "warm_start": warm,
                    "update_ms": float(metrics["latency_ms"].median()),
                    "draws": len(metrics),
                }
                for column, reference in (("kept", None), ("of_optimum", optimum.metrics["sum_rate_bps_hz"])):
                    value, span = share(metrics, reference)
                    row.update({column: value, f"{column}_ci_low": span.low, f"{column}_ci_high": span.high})
                value, span = oracle_share([*setting, *model, *moving], evaluation.run_dir, oracle)
                row.update({"of_instant": value, "of_instant_ci_low": span.low, "of_instant_ci_high": span.high})
                numbers.append(row)
                shares = pd.DataFrame(numbers, columns=list(benchmarks.MOTION_TRACKING_COLUMNS))
                write_table(shares, out, TRACKING_SHARES)
                write_table(tracking_table(shares), out, TRACKING_PART)
    return tracking_table(pd.DataFrame(numbers, columns=list(benchmarks.MOTION_TRACKING_COLUMNS)))


def assemble(out: Path, documents: list[Path]) -> list[str]:
    """Fill the blocks motion/latency, motion/channels, motion/channels_latency and motion/tracking of
    `documents` from `out`, each where its table was measured."""
    parts = (PART, CHANNELS_KEPT, CHANNELS_SUMMARY, TRACKING_PART)  # a block without its table is left as it is
    return fill_blocks(documents, FAMILY, out, parts)
