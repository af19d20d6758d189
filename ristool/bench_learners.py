r"""The learners at equal reward evaluations (docs/ablation.md, BENCHMARKS.md): each learner's best sum rate as a
fraction of `method.reference`'s (manifold's) on the same channel, at budgets counted in reward evaluations.

Parts (`--part`), each writing `<part>.csv` and `<part>.md` under `--out`:

    ablation  method=es and its variants (one change each) on nine single channels (Fig. 3 at 5, 20, 30 W,
              Fig. 2 at one and two hops, the multiray and LOS channel models): the start ("off"), the fraction at
              5,000 and 20,000 evaluations, wall seconds
    fig3      method=es on Fig. 3 at 5 / 20 / 30 W x seeds 0 / 1 / 2 and on multiray and LOS at 20 W x 3 seeds
              (the channel `ristool train` plays as episode 0): off, @5,000, @20,000
    fig2      method=es online on Fig. 2 draws (evaluate's channels, `--draws` per point) at every distance from
              2 to 20 m, one and two hops: mean and worst fraction at 20,000 and 200,000 evaluations, and the
              draws below ZF without RIS
    quality   evaluations and wall seconds to reach 0.90 and 0.95 of manifold, method=es and ddpg_hybrid, on a
              Fig. 3 channel and a Fig. 2 two-hop channel

A channel's learner runs through `rl.learners` (as `ristool train` steps it) or, for fig2, `rl.population`
batched over the draws (as `ristool evaluate` runs it). One process on one thread (torch.set_num_threads(1)).

    python -m ristool.bench_learners --part ablation --out results/learners
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import pandas as pd
import torch

from ristool.channels.channel_set import Channels
from ristool.config.compose import load_config
from ristool.io_atomic import atomic_write_text
from ristool.jobs.evaluate import prepare_channels
from ristool.jobs.train import episode_channels, reference_rate
from ristool.methods.base import get_method, reference_sum_rates
from ristool.rl.checkpoint import TrainingState
from ristool.rl.learners import make_learner
from ristool.rl.population import PopulationSearch
from ristool.system_model import DTYPES, effective_channel, sum_rate

SETTINGS: dict[str, list[str]] = {
    "fig3 20 W seed 5": ["system=fig3", "pt=20", "seed=5"],
    "fig3 30 W seed 0": ["system=fig3", "pt=30", "seed=0"],
    "fig3 30 W seed 1": ["system=fig3", "pt=30", "seed=1"],
    "fig3 5 W seed 1": ["system=fig3", "pt=5", "seed=1"],
    "fig2 1 hop 15 m": ["hop=1", "distance=15"],
    "fig2 2 hops 10 m": ["hop=2", "distance=10"],
    "fig2 2 hops 20 m": ["hop=2", "distance=20"],
    "fig3 multiray seed 0": ["system=fig3", "pt=20", "seed=0", "channel=multiray"],
    "fig3 los seed 0": ["system=fig3", "pt=20", "seed=0", "channel=los"],
}
VARIANTS: dict[str, list[str]] = {
    "es": [],
    "es, F wmmse (ddpg_hybrid's)": ["method.precoder=wmmse"],
    "es, F zf": ["method.precoder=zf"],
    "es, start ones": ["method.start=ones"],
    "es, start spectral": ["method.start=spectral"],
    "es, P 64 lr 0.02 (the probe)": ["method.population=64", "method.lr_rad=0.02"],
    "es, P 64": ["method.population=64"],
    "es, P 16": ["method.population=16"],
    "es, lr 0.1": ["method.lr_rad=0.1"],
    "es, sigma 0.05": ["method.sigma_rad=0.05"],
    "es, 2 WMMSE steps": ["method.wmmse_steps=2"],
}
CPU = torch.device("cpu")


def trace_learner(
    overrides: list[str], budget: int, marks: tuple[int, ...], targets: tuple[float, ...] = ()
) -> dict[str, object]:
    """One learner on the channel `ristool train` plays as episode 0 of `overrides`: its best rate over the
    reference's at its start and at each mark of reward evaluations, and the evaluations and wall seconds at
    which it first reaches each target fraction (NaN: not within `budget`)."""
    cfg = load_config(overrides)
    channels = episode_channels(cfg, 0, CPU)
    reference = reference_rate(cfg, channels, 0)
    generator = torch.Generator().manual_seed(cfg.seed)
    start = time.perf_counter()
    learner = make_learner(cfg.method, channels, budget, generator)
    run = TrainingState()
    learner.begin_episode(channels, run)
    evaluations = learner.start_evaluations
    row: dict[str, object] = {"off": learner.best_rate() / reference}
    pending_marks, pending_targets = list(marks), list(targets)
    while evaluations + learner.evaluations_per_step <= budget and (pending_marks or pending_targets):
        learner.step(run)
        run.episode_step += 1
        evaluations += learner.evaluations_per_step
        fraction = learner.best_rate() / reference
        while pending_marks and evaluations + learner.evaluations_per_step > pending_marks[0]:
            row[f"@{pending_marks.pop(0)}"] = fraction
        while pending_targets and fraction >= pending_targets[0]:
            target = pending_targets.pop(0)
            row[f"evaluations to {target:.2f}"] = evaluations
            row[f"seconds to {target:.2f}"] = time.perf_counter() - start
    for mark in pending_marks:
        row[f"@{mark}"] = learner.best_rate() / reference
    for target in pending_targets:
        row[f"evaluations to {target:.2f}"] = math.nan
        row[f"seconds to {target:.2f}"] = math.nan
    row["wall_s"] = time.perf_counter() - start
    return row


def part_ablation() -> pd.DataFrame:
    rows = []
    for variant, extra in VARIANTS.items():
        for setting, overrides in SETTINGS.items():
            row = trace_learner([*overrides, "method=es", *extra], 20_000, (5_000, 20_000))
            rows.append({"variant": variant, "setting": setting, **row})
            print(variant, setting, {k: round(v, 3) for k, v in row.items() if isinstance(v, float)}, flush=True)
    return pd.DataFrame(rows)


def part_fig3() -> pd.DataFrame:
    rows = []
    cases = [(f"rayleigh {pt} W", ["system=fig3", f"pt={pt}"]) for pt in (5, 20, 30)]
    cases += [(f"{model} 20 W", ["system=fig3", "pt=20", f"channel={model}"]) for model in ("multiray", "los")]
    for name, overrides in cases:
        for seed in (0, 1, 2):
            row = trace_learner([*overrides, f"seed={seed}", "method=es"], 20_000, (5_000, 20_000), (0.90, 0.95))
            rows.append({"setting": name, "seed": seed, **row})
            print(name, seed, {k: round(v, 3) for k, v in row.items() if isinstance(v, float)}, flush=True)
    return pd.DataFrame(rows)


def part_fig2(draws: int) -> pd.DataFrame:
    """method=es online on `draws` Fig. 2 draws per point, batched over the draws as evaluate runs it."""
    rows = []
    for hop in (1, 2):
        for distance in range(2, 21, 2):
            cfg = load_config([f"hop={hop}", f"distance={distance}", f"profile.realizations={draws}", "method=es"])
            channels = Channels.from_set(prepare_channels(cfg), CPU, DTYPES[cfg.precision.value])
            generator = torch.Generator().manual_seed(cfg.seed)
            reference = reference_sum_rates("manifold", channels, torch.Generator().manual_seed(cfg.seed)).double()
            zf = get_method("zf")(load_config(["method=zf"]).method, channels, generator)
            zf_rate = sum_rate(effective_channel(channels.W, [], [], []), zf.F, channels.noise_w).double()
            start = time.perf_counter()
            search = PopulationSearch.begin(cfg.method, channels)
            row: dict[str, object] = {"hop": hop, "distance_m": distance, "draws": draws}
            row["off"] = float((search.initial_rate.double() / reference).mean())
            for mark in (20_000, 200_000):
                while search.evaluations + cfg.method.population + 1 <= mark:
                    search.step(generator)
                fraction = search.best_rate.double() / reference
                row[f"mean @{mark}"] = float(fraction.mean())
                row[f"worst @{mark}"] = float(fraction.min())
                row[f"below zf @{mark}"] = int((search.best_rate.double() < zf_rate).sum())
            row["wall_s"] = time.perf_counter() - start
            rows.append(row)
            print(row, flush=True)
    return pd.DataFrame(rows)


def part_quality() -> pd.DataFrame:
    rows = []
    for setting in ("fig3 20 W seed 5", "fig2 2 hops 10 m"):
        for method, budget in (("es", 200_000), ("ddpg_hybrid", 20_000)):
            row = trace_learner([*SETTINGS[setting], f"method={method}"], budget, (), (0.90, 0.95))
            rows.append({"learner": method, "setting": setting, "budget": budget, **row})
            print(method, setting, row, flush=True)
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame) -> str:
    """The table as markdown, fractions to 3 decimals."""
    columns = list(table.columns)
    lines = ["| " + " | ".join(columns) + " |", "|" + " --- |" * len(columns)]
    for _, row in table.iterrows():
        cells = []
        for value in row:
            if isinstance(value, float):
                cells.append("n/a" if math.isnan(value) else f"{value:.3f}" if abs(value) < 10 else f"{value:.0f}")
            else:
                cells.append(str(value))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=["ablation", "fig3", "fig2", "quality"], required=True)
    parser.add_argument("--out", type=Path, default=Path("results/learners"))
    parser.add_argument("--draws", type=int, default=8, help="fig2: draws per point")
    args = parser.parse_args()
    torch.set_num_threads(1)
    table = {
        "ablation": part_ablation,
        "fig3": part_fig3,
        "fig2": lambda: part_fig2(args.draws),
        "quality": part_quality,
    }[args.part]()
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out / f"{args.part}.csv", table.to_csv(index=False))
    atomic_write_text(args.out / f"{args.part}.md", markdown(table))
    print(markdown(table))


if __name__ == "__main__":
    main()
