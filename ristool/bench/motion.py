"""`python -m ristool.bench motion`: how short a decision's latency must be for a moving user.

On the Fig. 3 setting (two hops, 10 m, 5 W), the trained policy of `make motion` and ZF decide back to back with
a set latency (`latency_ms`, the same on every machine) on 8 draws, at 0.3, 1 and 3 m/s, on frames of 0.05 ms
(finer than the default 0.1 ms, so that the shortest latencies are resolved); four decisions scored per draw.
Each row: the share of the method's own static rate it keeps (`kept`), and the policy's rate over manifold's
static rate on the same draws (`of_optimum`), each with its 95 % interval on the draws. `--assemble DOCUMENT` fills its block `motion/latency`.

Writes results/bench/motion/latency.csv and .md.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ristool import api, intervals
from ristool.errors import RistoolError
from ristool.evaluation.timeline import lag_steps
from ristool.tables import Rows, fill_blocks

SETTING = ["system=fig3", "hop=2", "distance=10", "profile.realizations=8"]
FRAME_MS = 0.05
MOTION = [f"motion.interval_ms={FRAME_MS:g}", "motion.decisions=4"]
SPEEDS_M_S = (0.3, 1.0, 3.0)
LATENCIES_MS = (0.05, 0.1, 0.2, 0.3, 0.5, 0.85)
POLICY = Path("results/models/motion/fig3/checkpoint.pt")
FAMILY, PART = "motion", "latency"


def kept(metrics: pd.DataFrame, reference: pd.Series | None = None) -> str:
    """A moving evaluation's mean rate over its static one (the summary's `kept`), or over `reference` (the
    static optimum's rates on the same draws, in the same order), with its interval on the same draws
    (`intervals.ratio_interval`)."""
    rate = metrics["sum_rate_bps_hz"].to_numpy(float)
    static = (metrics["static_bps_hz"] if reference is None else reference).to_numpy(float)
    span = intervals.ratio_interval(rate, static, np.random.default_rng(0))
    return f"{rate.mean() / static.mean():.3f} {span.text()}"


def run(out: Path, policy: Path = POLICY) -> pd.DataFrame:
    """The table (module docstring), written row by row to `out`/latency.csv and .md."""
    if not policy.is_file():
        raise RistoolError(f"{policy}: no trained policy; run make motion first (it trains it)")
    runs = out / "runs"
    optimum = api.evaluate(*SETTING, "method=manifold", output_dir=str(runs / "manifold")).metrics["sum_rate_bps_hz"]
    keys = [*SETTING, *MOTION]
    trained = ["method=unfolded", "method.layers=4", f"method.checkpoint={policy}", "method.reference=null"]
    rows = Rows(out, PART)
    for speed in SPEEDS_M_S:
        for latency in LATENCIES_MS:
            moving = [f"speed_m_s={speed:g}", f"latency_ms={latency:g}"]
            name = f"{speed:g}_{latency:g}"
            held = api.evaluate(*keys, *trained, *moving, output_dir=str(runs / f"policy_{name}")).metrics
            zf = api.evaluate(*keys, "method=zf", *moving, output_dir=str(runs / f"zf_{name}")).metrics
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


def assemble(out: Path, documents: list[Path]) -> list[str]:
    """Fill the block motion/latency of `documents` from `out`/latency.md."""
    return fill_blocks(documents, FAMILY, out, (PART,))
