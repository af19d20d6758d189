r"""AO's quality against an independent reference, and its time per realization (`python -m ristool.bench
ao-quality`).

Cases (single hop, one realization each):
  random_nN_kK   unit-variance CN channels H_1 [N, M], G_1 [K, N], direct link W [K, M] = 0.3 CN(0, 1)
                 (0.3 of one cascaded element's scale), M = 8, P_t = 1 W, sigma^2 = 1 W;
  fig3_kK_dD     `system=fig3 hop=1` (THz path gains, N = 64, P_t = 5 W) with `users=K`, users at D m.

The reference (independent of `method=ao`; the tables' "yardstick" columns): the better, per realization, of
  - `method=manifold` with `restarts` restarts (spectral, random, further random), and
  - best-of-S-random-starts element-wise coordinate ascent (`beamforming.coordinate_ascent`, S = `starts`, 30
    sweeps, a grid of 32 phases).

Writes results/ao_quality/ao_quality.csv (one row per case and realization) and ao_quality.md (the means).

    python -m ristool.bench ao-quality [--cases random_n32_k4:6,...] [--out results/ao_quality]
    python -m ristool.bench ao-quality --fig2 1,4,8,12,16,20      (the Fig. 2 AO stage's cost instead)
"""

from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from ristool.beamforming.coordinate_ascent import coordinate_ascent
from ristool.bench.timing import channels_for
from ristool.channels.channel_set import Channels
from ristool.config.compose import load_config
from ristool.methods import get_method
from ristool.methods.base import Solution
from ristool.tables import write_table
from ristool.timing import on_one_thread, timed

DIRECT_SCALE = 0.3
CASES = [
    "random_n32_k4:6",
    "random_n32_k8:4",
    "random_n64_k4:4",
    "random_n64_k8:4",
    "fig3_k4_d10:4",
    "fig3_k8_d10:4",
    "fig3_k8_d2:4",
    "random_n128_k8:2",
]


def cn(rng: np.random.Generator, *shape: int) -> torch.Tensor:
    return torch.as_tensor((rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) / np.sqrt(2))


def random_case(seed: int, R: int, K: int, M: int, N: int) -> Channels:
    """Unit-variance CN H_1, G_1 and a 0.3-scaled direct link; P_t = sigma^2 = 1 W (complex128)."""
    rng = np.random.default_rng(seed)
    W = DIRECT_SCALE * cn(rng, R, K, M)
    H, G = cn(rng, R, N, M), cn(rng, R, K, N)
    return Channels(W, [H], [G], pt_w=1.0, noise_w=1.0, bandwidth_hz=1e9)


def fig3_case(seed: int, R: int, K: int, distance_m: float) -> Channels:
    overrides = [
        "system=fig3",
        "hop=1",
        f"users={K}",
        f"distance={distance_m}",
        f"seed={seed}",
        f"profile.realizations={R}",
        "precision=complex128",
    ]
    return channels_for(overrides, torch.device("cpu"))


def case_channels(name: str, draws: int) -> Channels:
    """random_nN_kK, or fig3_kK_dD (D the BS-user distance in m)."""
    parts = {p[0]: p[1:] for p in name.split("_")[1:]}
    K = int(parts["k"])
    if name.startswith("random"):
        return random_case(1000 + K, draws, K, 8, int(parts["n"]))
    return fig3_case(3, draws, K, float(parts["d"]))


def rates_of(channels: Channels, solution: Solution) -> np.ndarray:
    """The sum rates [R] of `solution` on `channels` (`Channels.sum_rates`), as numpy."""
    return channels.sum_rates(solution.F, solution.thetas).numpy()


def solve(method: str, channels: Channels, overrides: list[str], seed: int = 0) -> Solution:
    cfg = load_config([f"method={method}", *overrides]).method
    return get_method(method)(cfg, channels, torch.Generator().manual_seed(seed))


def reference(channels: Channels, restarts: int, starts: int) -> tuple[np.ndarray, np.ndarray]:
    """The reference's two parts: (manifold with restarts, coordinate ascent) sum rates [R] each."""
    manifold = rates_of(
        channels, solve("manifold", channels, [f"method.restarts={restarts}", "method.max_iterations=400"], seed=12345)
    )
    ascent = coordinate_ascent(channels, starts, sweeps=30, grid=32, seed=54321)
    return manifold, ascent


def run_case(name: str, draws: int, ao_overrides: list[str], restarts: int, starts: int) -> pd.DataFrame:
    channels = case_channels(name, draws)
    manifold, ascent = reference(channels, restarts, starts)
    best = np.maximum(manifold, ascent)
    rows = []
    for r in range(channels.shape[0]):
        one = channels.realization(r)
        solution, seconds = timed(partial(solve, "ao", one, ao_overrides, seed=r))
        ao = float(rates_of(one, solution)[0])
        assert solution.history is not None, "AO records its alternations"
        rows.append(
            {
                "case": name,
                "realization": r,
                "ao_bps_hz": ao,
                "manifold_bps_hz": manifold[r],
                "ascent_bps_hz": ascent[r],
                "yardstick_bps_hz": best[r],
                "ao_fraction": ao / best[r],
                "manifold_fraction": manifold[r] / best[r],
                "ao_s": seconds,
                "ao_alternations": solution.history.shape[1] - 1,
                "ao_overrides": " ".join(ao_overrides),
            }
        )
    return pd.DataFrame(rows)


def fig2_cost(distances_m: list[float], draws: int) -> pd.DataFrame:
    """`make reproduce`'s Fig. 2 AO stage, per distance: s per realization of `method=ao` (`system=fig2 hop=1`,
    N = 128, K = 8, the quick profile's channels) and its sum rate against `method=manifold`'s on the same draws."""
    rows = []
    for distance_m in distances_m:
        channels = channels_for(
            ["hop=1", f"distance={distance_m}", f"profile.realizations={draws}"], torch.device("cpu")
        )
        solution, seconds = timed(partial(solve, "ao", channels, []))
        manifold = rates_of(channels, solve("manifold", channels, []))
        ao = rates_of(channels, solution)
        rows.append(
            {
                "distance_m": distance_m,
                "draws": draws,
                "ao_s_per_realization": seconds / draws,
                "alternations": float(solution.extras["iterations"].mean()),
                "ao_bps_hz": ao.mean(),
                "manifold_bps_hz": manifold.mean(),
                "ao_over_manifold": float((ao / manifold).mean()),
            }
        )
        print(rows[-1], flush=True)
    return pd.DataFrame(rows)


@on_one_thread
def run(cases: list[str], ao_overrides: list[str], restarts: int, starts: int, out: Path) -> pd.DataFrame:
    """Every case (NAME:DRAWS) against the reference: `out/ao_quality.csv` (one row per case and draw) and
    `out/ao_summary.csv` / `.md` (the means), on one thread."""
    tables = []
    for item in cases:
        name, draws = item.split(":")
        table = run_case(name, int(draws), ao_overrides, restarts, starts)
        print(table.to_string(index=False), flush=True)
        tables.append(table)
    table = pd.concat(tables)
    write_table(table, out, "ao_quality")
    summary = table.groupby("case", sort=False).agg(
        draws=("realization", "size"),
        ao_fraction=("ao_fraction", "mean"),
        worst=("ao_fraction", "min"),
        manifold_fraction=("manifold_fraction", "mean"),
        ao_s=("ao_s", "mean"),
    )
    summary = summary.reset_index().rename(
        columns={
            "ao_fraction": "AO / yardstick (mean)",
            "manifold_fraction": "manifold / yardstick",
            "ao_s": "AO s per realization",
        }  # fmt: skip
    )
    write_table(summary, out, "ao_summary")
    return summary


@on_one_thread
def run_fig2_cost(distances_m: list[float], draws: int, out: Path) -> pd.DataFrame:
    """`fig2_cost` written to `out/ao_fig2_cost.csv` and `.md`, on one thread."""
    cost = fig2_cost(distances_m, draws)
    write_table(cost, out, "ao_fig2_cost")
    return cost
