"""`python -m ristool.bench scaling`: every method's time and peak memory per realization against the surface
size N, one thread, with the fitted exponent of time in N, and the channel draw's own (BENCHMARKS.md, "Scaling
with the surface").

Fig. 3's M = 8 and K = 4, two hops, 20 W, N = 64 ... 4,096 elements per RIS. Each (method, N) runs in a process
of its own on one thread (torch and BLAS), so that its peak resident memory is its own: the channel is drawn
(`draws` realizations), then decided one realization at a time, after one warm-up decision on a small surface,
each timed by the decision timer (`evaluation.timer`: method=unfolded's own `decision_s`). The exponent is the least-squares slope of log(time) against log(N) over N >= 256, where per-call overheads no
longer dominate; the arithmetic of one outer iteration of manifold is about the cascade's
(sum_i N_i N_(i-1) M + K N_(i+1) N_i), so 2 where the RIS-RIS link is dense (Rayleigh), about 1 without it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from ristool import api, intervals
from ristool.bench.timing import PLAIN, channels_for, in_fresh_process
from ristool.channels.channel_set import Channels
from ristool.config.compose import load_config
from ristool.evaluation.scoring import solution_metrics
from ristool.evaluation.timer import time_method
from ristool.methods import get_method
from ristool.system_model import DTYPES
from ristool.tables import Rows, fill_blocks, write_table
from ristool.timing import one_thread, timed

PARTS = ("scaling", "large_n")
SYSTEM = ("system=fig3", "pt=20", "hop=2")
LARGE_N = ("method.restarts=1", "method.phase_steps=1", "method.phase_step=aligned", "method.tolerance=1e-4")


@dataclass(frozen=True)
class Case:
    """One row family: a method's overrides, and the largest N it is run at."""

    label: str
    overrides: tuple[str, ...]
    max_elements: int = 4096
    comparable: bool = True  # the same channels as manifold (large-N): its rate's share is shown


CASES = (
    Case("draw (rayleigh)", ("method=zf",), comparable=False),
    Case("draw (los, spherical)", ("method=zf", "channel=los", "channel.wavefront=spherical"), comparable=False),
    Case("zf", ("method=zf",)),
    Case("random", ("method=random",)),
    Case("ao (one hop)", ("method=ao", "hop=1"), 128, comparable=False),
    Case("manifold (defaults)", ("method=manifold",), 1024),
    Case("manifold (large-N)", ("method=manifold", *LARGE_N)),
    Case("es (2,000 evaluations)", ("method=es", "method.evaluations=2000", "method.reference=null")),
    Case("unfolded (untrained, 4 layers)", ("method=unfolded", "method.layers=4", "method.reference=null", PLAIN)),
)
ELEMENTS = (64, 128, 256, 512, 1024, 2048, 4096)
Decided = tuple[list[float], list[float], list[float]]  # `decide_each`'s seconds, sum rates and iterations
MEASURE = "ristool.bench.scaling:measure"  # run in a process of its own (`bench.timing.in_fresh_process`)
CPU = torch.device("cpu")


def measure(overrides: list[str], elements: int, draws: int) -> dict[str, float | str]:
    """In this process (the child): draw `draws` realizations, decide each alone; the draw's time per realization,
    the median and worst decision time, the mean rate (and each draw's), the most outer iterations (NaN where the method counts
    none) and the process's peak memory."""
    import resource

    torch.set_num_threads(1)
    given = [*SYSTEM, *overrides]
    warm = load_config([*given, "elements=16", "profile.realizations=1"])
    small = channels_for([*given, "elements=16", "profile.realizations=1"], CPU)
    get_method(warm.method.name)(warm.method, small, torch.Generator().manual_seed(0))
    channel_set, seconds = timed(lambda: api.draw(*given, f"elements={elements}", profile__realizations=draws))
    channels = Channels.from_set(channel_set, CPU, DTYPES[warm.precision.value])
    times, rates, iterations = decide_each([*given, f"elements={elements}"], channels, warm=False)
    return {
        "draw_s": seconds / draws,
        "time_s": float(np.median(times)),
        "worst_s": max(times),
        "rate": float(np.mean(rates)),
        "rates": " ".join(f"{r:.9g}" for r in rates),  # each draw's, for the share's interval on the same draws
        "iterations": float(np.max(iterations)),
        "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def exponent(elements: pd.Series, seconds: pd.Series) -> float:
    """The least-squares slope of log(seconds) against log(elements) over N >= 256 (NaN with fewer than 2)."""
    keep = (elements >= 256) & np.isfinite(seconds) & (seconds > 0)
    if keep.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(elements[keep]), np.log(seconds[keep]), 1)[0])


def run(part: str, out: Path, draws: int = 2) -> pd.DataFrame:
    """The scaling table, its rows written to `out/scaling_rows.csv` as they come, then `out/scaling.md`."""
    rows = Rows(out, "scaling_rows", show=True)
    for case in CASES:
        for elements in (n for n in ELEMENTS if n <= case.max_elements):
            result = in_fresh_process(MEASURE, list(case.overrides), elements, draws if elements < 4096 else 1)
            row: dict[str, object] = {"method": case.label, "elements": elements}
            row.update(result if isinstance(result, dict) else {"error": result})
            rows.append(row)
    table = summary(pd.DataFrame(list(rows)))
    write_table(table, out, part)
    return table


def summary(rows: pd.DataFrame) -> pd.DataFrame:
    """One row per method: time per realization (s), the process's peak memory (MB, its draw of the realizations
    included) and the sum rate's share of manifold (large-N)'s on the same draws at each N with its 95 % interval
    (`intervals.ratio_interval` on the draws, where the rows carry them), and the fitted exponent; the draw rows
    time the channel draw, the others the decision (its draw excluded)."""
    if "error" not in rows.columns:
        rows = rows.assign(error=np.nan)
    large = rows[rows["method"] == "manifold (large-N)"].set_index("elements")
    if "rates" not in rows.columns:
        rows = rows.assign(rates=np.nan)
    comparable = {case.label: case.comparable for case in CASES}
    out = []
    for method, group in rows.groupby("method", sort=False):
        group = group.sort_values("elements")
        column = "draw_s" if method.startswith("draw") else "time_s"
        compare = comparable.get(method, False)
        row: dict[str, object] = {"method": method}
        for r in group.itertuples():
            if isinstance(r.error, str):
                row[f"N = {r.elements:,}"] = f"failed: {r.error[:60]}"
                continue
            seconds = getattr(r, column)
            share = ""
            if compare and r.elements in large.index:
                share = f", {r.rate / large.loc[r.elements, 'rate']:.3f}"
                if isinstance(r.rates, str) and isinstance(large.loc[r.elements, "rates"], str):
                    mine, theirs = (np.array(text.split(), float) for text in (r.rates, large.loc[r.elements, "rates"]))
                    share += " " + intervals.ratio_interval(mine, theirs, np.random.default_rng(0)).text()
            row[f"N = {r.elements:,}"] = f"{seconds:.3g} s, {r.peak_mb:,.0f} MB{share}"
        row["exponent"] = round(exponent(group["elements"], group[column]), 2)
        out.append(row)
    return pd.DataFrame(out).astype(object).fillna("-")


LARGE_N_CASES = (
    ("Fig. 3, 20 W", ("system=fig3", "pt=20"), (64, 256, 1024)),
    ("Fig. 2, two hops, 10 m", ("system=fig2", "hop=2", "distance=10"), (1024,)),
)
MANIFOLD_SETTINGS = {
    "defaults": (),
    "large-N": LARGE_N,
    "aligned, 2 restarts": ("method.phase_steps=1", "method.phase_step=aligned"),
}
ES_STARTS = ("best", "unfolded")


def decide_each(overrides: list[str], channels: Channels, warm: bool = True) -> Decided:
    """The configured method on each realization alone, realization r from the generator seeded r, timed by the
    decision timer (`evaluation.timer.time_method`; `warm`: after one untimed decision on realization 0): the
    seconds, the sum rate (as evaluate scores it) and the outer iterations (NaN where the method counts none) of
    each."""
    solutions, seconds = time_method(load_config(overrides).method, channels, lambda r: r, warm)
    rates = [
        float(solution_metrics(channels.realization(r), s)["sum_rate_bps_hz"].iloc[0]) for r, s in enumerate(solutions)
    ]
    iterations = [float(np.asarray(s.extras.get("iterations", np.nan)).reshape(-1)[0]) for s in solutions]
    return seconds.tolist(), rates, iterations


def run_large_n(out: Path, draws: int = 4, es_draws: int = 2) -> pd.DataFrame:
    """Manifold's settings against its defaults on the same `draws` draws (time, iterations, rate / defaults'),
    and es at its default 20,000 evaluations at N = 1,024 from each start against manifold (large-N): the rows
    docs/model.md's "Large surfaces" and BENCHMARKS.md quote. One thread, in this process."""
    rows = Rows(out, "large_n")

    def row(setting: str, elements: int, method: str, decided: Decided, reference: np.ndarray, iterations: str) -> None:
        """One row: `decided`'s times, and its rates against the reference's on the same draws."""
        times, rates, _ = decided
        share = np.array(rates) / reference
        rows.append(
            {
                "setting": setting,
                "N": elements,
                "method": method,
                "median s": round(float(np.median(times)), 2),
                "worst s": round(max(times), 2),
                "iterations": iterations,
                "rate / defaults, mean": round(float(share.mean()), 4),
                "its 95 % interval": intervals.mean_interval(share).text(4),
                "rate / defaults, min": round(float(share.min()), 4),
            }
        )

    with one_thread():
        for setting, system, sizes in LARGE_N_CASES:
            for elements in sizes:
                base = [*system, f"elements={elements}"]
                channels = channels_for([*base, f"profile.realizations={draws}"], CPU)
                results = {
                    name: decide_each(["method=manifold", *base, *extra], channels)
                    for name, extra in MANIFOLD_SETTINGS.items()
                }
                defaults = np.array(results["defaults"][1])
                for name, result in results.items():
                    counted = f"{min(result[2]):.0f}-{max(result[2]):.0f}"
                    row(setting, elements, f"manifold ({name})", result, defaults, counted)
        setting, system, _ = LARGE_N_CASES[0]
        base = [*system, "elements=1024"]
        channels = channels_for([*base, f"profile.realizations={es_draws}"], CPU)
        reference = np.array(decide_each(["method=manifold", *base, *LARGE_N], channels)[1])
        for start in ES_STARTS:
            result = decide_each(["method=es", *base, f"method.start={start}", "method.reference=null"], channels)
            row(setting, 1024, f"es (20,000 evaluations, start={start}) / manifold (large-N)", result, reference, "-")
    table = pd.DataFrame(list(rows))
    write_table(table, out, "large_n")
    return table


def assemble(out: Path, documents: list[Path]) -> list[str]:
    """Fill the `scaling/PART` blocks of `documents` from `out/PART.md` (PARTS)."""
    return fill_blocks(documents, "scaling", out, PARTS)
