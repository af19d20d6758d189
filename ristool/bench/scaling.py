"""`python -m ristool.bench scaling`: every method's time and peak memory per realization against the surface
size N, one thread, with the fitted exponent of time in N, and the channel draw's own (BENCHMARKS.md, "Scaling
with the surface").

Fig. 3's M = 8 and K = 4, two hops, 20 W, N = 64 ... 4,096 elements per RIS. Each (method, N) runs in a process
of its own on one thread (torch and BLAS), so that its peak resident memory is its own: the channel is drawn
(`draws` realizations), then decided one realization at a time, after one warm-up decision on a small surface.
The exponent is the least-squares slope of log(time) against log(N) over N >= 256, where per-call overheads no
longer dominate; the arithmetic of one outer iteration of manifold is about the cascade's
(sum_i N_i N_(i-1) M + K N_(i+1) N_i), so 2 where the RIS-RIS link is dense (Rayleigh), about 1 without it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from ristool.channels.channel_set import Channels
from ristool.tables import Rows, fill_blocks, write_table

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
    Case("unfolded (untrained, 4 layers)", ("method=unfolded", "method.layers=4", "method.reference=null")),
)
ELEMENTS = (64, 128, 256, 512, 1024, 2048, 4096)
Decided = tuple[list[float], list[float], list[float]]  # `decide_each`'s seconds, sum rates and iterations


def measure(overrides: list[str], elements: int, draws: int) -> dict[str, float]:
    """In this process (the child): draw `draws` realizations, decide each alone; the draw's time per realization,
    the median and worst decision time, the mean rate, the most outer iterations (NaN where the method counts
    none) and the process's peak memory."""
    import resource
    import time

    from ristool import api
    from ristool.methods import get_method
    from ristool.system_model import DTYPES

    torch.set_num_threads(1)
    cfg = api.config(*SYSTEM, *overrides, f"elements={elements}", f"profile.realizations={draws}")
    warm = api.config(*SYSTEM, *overrides, "elements=16", "profile.realizations=1")
    device, dtype = torch.device("cpu"), DTYPES[cfg.precision.value]
    small = Channels.from_set(api.draw(*SYSTEM, *overrides, "elements=16", profile__realizations=1), device, dtype)
    get_method(cfg.method.name)(warm.method, small, torch.Generator().manual_seed(0))
    start = time.perf_counter()
    channel_set = api.draw(*SYSTEM, *overrides, f"elements={elements}", profile__realizations=draws)
    draw_s = (time.perf_counter() - start) / draws
    channels = Channels.from_set(channel_set, device, dtype)
    times, rates, iterations = decide_each([*SYSTEM, *overrides, f"elements={elements}"], channels, warm=False)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {
        "draw_s": draw_s,
        "time_s": float(np.median(times)),
        "worst_s": max(times),
        "rate": float(np.mean(rates)),
        "iterations": float(np.max(iterations)),
        "peak_mb": peak_mb,
    }


def _child(case: Case, elements: int, draws: int) -> dict[str, float] | str:
    """`measure` in a fresh one-thread process; its result, or the last line of its error."""
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    code = (
        "import json, sys; from ristool.bench.scaling import measure; "
        "print(json.dumps(measure(json.loads(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]))))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, json.dumps(list(case.overrides)), str(elements), str(draws)],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    if done.returncode != 0:
        return (done.stderr.strip().splitlines() or ["failed"])[-1]
    return json.loads(done.stdout.strip().splitlines()[-1])


def exponent(elements: pd.Series, seconds: pd.Series) -> float:
    """The least-squares slope of log(seconds) against log(elements) over N >= 256 (NaN with fewer than 2)."""
    keep = (elements >= 256) & np.isfinite(seconds) & (seconds > 0)
    if keep.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(elements[keep]), np.log(seconds[keep]), 1)[0])


def run(part: str, out: Path, draws: int = 2) -> pd.DataFrame:
    """The scaling table, its rows written to `out/scaling_rows.csv` as they come, then `out/scaling.md`."""
    rows = Rows(out, "scaling_rows")
    for case in CASES:
        for elements in (n for n in ELEMENTS if n <= case.max_elements):
            result = _child(case, elements, draws if elements < 4096 else 1)
            row: dict[str, object] = {"method": case.label, "elements": elements}
            if isinstance(result, str):
                row["error"] = result
            else:
                row.update(result)
            rows.append(row)
            print(row, flush=True)
    table = summary(pd.DataFrame(list(rows)))
    write_table(table, out, part)
    return table


def summary(rows: pd.DataFrame) -> pd.DataFrame:
    """One row per method: time per realization (s), the process's peak memory (MB, its draw of the realizations
    included) and the sum rate's share of manifold (large-N)'s on the same draws at each N, and the fitted
    exponent; the draw rows time the channel draw, the others the decision (its draw excluded)."""
    if "error" not in rows.columns:
        rows = rows.assign(error=np.nan)
    large = rows[rows["method"] == "manifold (large-N)"].set_index("elements")["rate"]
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
            share = f", {r.rate / large[r.elements]:.3f}" if compare and r.elements in large.index else ""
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
    """The configured method on each realization alone, realization r from the generator seeded r, timed by
    `timing.time_each` (the solver's wall time; `warm`: after one untimed decision on realization 0): the
    seconds, the sum rate (as evaluate scores it) and the outer iterations (NaN where the method counts none) of
    each."""
    from ristool import api
    from ristool.evaluation.scoring import solution_metrics
    from ristool.methods import get_method
    from ristool.timing import time_each

    cfg = api.config(*overrides)
    solve = get_method(cfg.method.name)
    solutions, seconds = time_each(
        lambda r: solve(cfg.method, channels.realization(r), torch.Generator().manual_seed(r)),
        channels.shape[0],
        warm=warm,
    )
    rates = [
        float(solution_metrics(channels.realization(r), s)["sum_rate_bps_hz"].iloc[0]) for r, s in enumerate(solutions)
    ]
    iterations = [float(np.asarray(s.extras.get("iterations", np.nan)).reshape(-1)[0]) for s in solutions]
    return seconds.tolist(), rates, iterations


def drawn(overrides: list[str], draws: int) -> Channels:
    """`draws` realizations of `overrides` (`api.draw`), on the CPU in the config's precision."""
    from ristool import api
    from ristool.system_model import DTYPES

    channel_set = api.draw(*overrides, profile__realizations=draws)
    return Channels.from_set(channel_set, torch.device("cpu"), DTYPES[api.config(*overrides).precision.value])


def run_large_n(out: Path, draws: int = 4, es_draws: int = 2) -> pd.DataFrame:
    """Manifold's settings against its defaults on the same `draws` draws (time, iterations, rate / defaults'),
    and es at its default 20,000 evaluations at N = 1,024 from each start against manifold (large-N): the rows
    docs/model.md's "Large surfaces" and BENCHMARKS.md quote. One thread, in this process."""
    from ristool.timing import one_thread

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
                "rate / defaults, min": round(float(share.min()), 4),
            }
        )

    with one_thread():
        for setting, system, sizes in LARGE_N_CASES:
            for elements in sizes:
                base = [*system, f"elements={elements}"]
                channels = drawn(base, draws)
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
        channels = drawn(base, es_draws)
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
