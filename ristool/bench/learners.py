r"""The learners at equal reward evaluations (docs/ablation.md, BENCHMARKS.md): each learner's best sum rate as a
fraction of `method.reference`'s (manifold's) on the same channel, at budgets counted in reward evaluations.

Parts (`--part`), each writing `<part>.csv` and `<part>.md` under `--out`:

    ceiling   the sum rate each choice of F gives at manifold's own phases, per channel model (the cap it puts on
              any phase learner), and its cost per reward evaluation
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
    equal     DDPG at equal evaluations: ddpg_hybrid playing P = 32 copies of the channel (P exploratory actions a
              step in its buffer) beside method=es and the one-copy hybrid, at 5,000, 20,000 and 200,000
              evaluations, with the cosine between each learner's ascent direction (ES: its gradient estimate;
              DDPG: the critic's dQ/dphi at the policy's action) and the true dr/dphi at the end

A channel's learner runs through the shared loop (`rl.loop`, as `ristool train` steps it) or, for fig2,
`rl.es_search` batched over the draws (as `ristool evaluate` runs it). One process on one thread (`timing.one_thread`).

    python -m ristool.bench learners --part ablation --out results/learners
    python -m ristool.bench learners --out results/learners --assemble docs/ablation.md --assemble BENCHMARKS.md
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import pandas as pd
import torch

from ristool.channels.channel_set import Channels
from ristool.channels.draw import episode_channels, prepare_channels
from ristool.config.compose import load_config
from ristool.methods.base import get_method, reference_rate, reference_sum_rates
from ristool.rl.diagnostics import ascent_cosine
from ristool.rl.es_search import PopulationSearch, action_precoder
from ristool.rl.learners import DdpgLearner, Learner, make_learner
from ristool.rl.loop import run_episode
from ristool.system_model import DTYPES, effective_channel
from ristool.tables import Rows, fill_blocks, write_table
from ristool.timing import on_one_thread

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
    "fig3 multiray seed 1": ["system=fig3", "pt=20", "seed=1", "channel=multiray"],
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
    "es, no RZF refresh": ["method.refresh=0"],
}
CPU = torch.device("cpu")


def trace_learner(
    overrides: list[str],
    budget: int,
    marks: tuple[int, ...],
    targets: tuple[float, ...] = (),
    parallel: int = 1,
    cosine: bool = False,
) -> dict[str, object]:
    """One learner on the channel `ristool train` plays as episode 0 of `overrides`: its best rate over the
    reference's at its start and at each mark of reward evaluations, and the evaluations and wall seconds at
    which it first reaches each target fraction (NaN: not within `budget`). `parallel` > 1: a DDPG learner on
    that many copies of the channel; `cosine`: its ascent direction against the true gradient at the end."""
    cfg = load_config(overrides)
    channels = episode_channels(cfg, 0, CPU)
    reference = reference_rate(cfg, channels, 0)
    generator = torch.Generator().manual_seed(cfg.seed)
    start = time.perf_counter()
    learner: Learner
    if parallel > 1:
        learner = DdpgLearner(cfg.method, channels, budget // parallel, generator, copies=parallel)
    else:
        learner = make_learner(cfg.method, channels, budget, generator)
    row: dict[str, object] = {}
    pending_marks, pending_targets = list(marks), list(targets)
    steps = (budget - learner.start_evaluations) // learner.evaluations_per_step
    for step in run_episode(learner, channels, steps):
        row.setdefault("off", float(learner.initial_rate().max()) / reference)
        fraction = learner.best_rate() / reference
        following = step.evaluations + learner.evaluations_per_step  # the budget spent after one more step
        while pending_marks and following > pending_marks[0]:
            row[f"@{pending_marks.pop(0)}"] = fraction
        while pending_targets and fraction >= pending_targets[0]:
            target = pending_targets.pop(0)
            row[f"evaluations to {target:.2f}"] = step.evaluations
            row[f"seconds to {target:.2f}"] = time.perf_counter() - start
        if not (pending_marks or pending_targets):
            break
    for mark in pending_marks:
        row[f"@{mark}"] = learner.best_rate() / reference
    for target in pending_targets:
        row[f"evaluations to {target:.2f}"] = math.nan
        row[f"seconds to {target:.2f}"] = math.nan
    row["wall_s"] = time.perf_counter() - start
    if cosine:
        row["cosine"], row["direction norm"] = ascent_cosine(learner, channels)
    return {"off": row.pop("off", math.nan), **row}


def part_ablation(rows: Rows) -> pd.DataFrame:
    for variant, extra in VARIANTS.items():
        for setting, overrides in SETTINGS.items():
            row = trace_learner([*overrides, "method=es", *extra], 20_000, (5_000, 20_000))
            rows.append({"variant": variant, "setting": setting, **row})
    return pd.DataFrame(rows)


def part_ceiling(rows: Rows, draws: int = 16) -> pd.DataFrame:
    """The ceiling each choice of F puts on a phase learner: on Fig. 3 draws at 20 W (seed 6) and manifold's own
    phases, the sum rate of each F over manifold's, per channel model, and its cost per reward evaluation
    (milliseconds of one thread per action, batched over the draws). `tracking` is F after 200 steps of the
    tracking chain at those fixed phases (what the kept F becomes once the phases settle)."""
    for model in ("rayleigh", "los", "multiray"):
        cfg = load_config(["system=fig3", "pt=20", "seed=6", f"channel={model}", f"profile.realizations={draws}"])
        channels = Channels.from_set(prepare_channels(cfg), CPU, DTYPES[cfg.precision.value])
        manifold = get_method("manifold")(load_config(["method=manifold"]).method, channels, torch.Generator())
        h = effective_channel(channels.W, channels.H, channels.G, manifold.thetas)  # what each F is chosen for
        reference = channels.sum_rates(manifold.F, manifold.thetas).double()
        es = load_config(["method=es"]).method
        choices = [
            ("zf (ZF + water-filling)", "zf", 0, None),
            ("wmmse, 1 step (ddpg_hybrid's)", "wmmse", 1, None),
            ("wmmse, 3 steps", "wmmse", 3, None),
            ("wmmse, 10 steps", "wmmse", 10, None),
            ("tracking, 1 step an action (es)", "tracking", es.wmmse_steps, 200),
        ]
        for name, precoder, steps, chain in choices:
            started = time.perf_counter()
            F = action_precoder(h, None, channels.pt_w, channels.noise_w, precoder, steps)
            per_action_ms = (time.perf_counter() - started) * 1e3 / draws
            if chain:
                started = time.perf_counter()
                for _ in range(chain):
                    F = action_precoder(h, F, channels.pt_w, channels.noise_w, precoder, steps, es.refresh)
                per_action_ms = (time.perf_counter() - started) * 1e3 / (draws * chain)
            fraction = channels.sum_rates(F, manifold.thetas).double() / reference
            rows.append(
                {
                    "channel": model,
                    "F": name,
                    "mean over manifold": float(fraction.mean()),
                    "worst": float(fraction.min()),
                    "ms per action": per_action_ms,
                }
            )
    return pd.DataFrame(rows)


def part_fig3(rows: Rows) -> pd.DataFrame:
    cases = [(f"rayleigh {pt} W", ["system=fig3", f"pt={pt}"]) for pt in (5, 20, 30)]
    cases += [(f"{model} 20 W", ["system=fig3", "pt=20", f"channel={model}"]) for model in ("multiray", "los")]
    for name, overrides in cases:
        for seed in (0, 1, 2):
            row = trace_learner([*overrides, f"seed={seed}", "method=es"], 20_000, (5_000, 20_000), (0.90, 0.95))
            rows.append({"setting": name, "seed": seed, **row})
    return pd.DataFrame(rows)


def part_fig2(rows: Rows, draws: int) -> pd.DataFrame:
    """method=es online on `draws` Fig. 2 draws per point, batched over the draws as evaluate runs it: every point
    to 20,000 evaluations, and on to 200,000 where the mean is still below 0.95 of manifold or a draw is below ZF
    (elsewhere the target is met at 20,000 already: the best action only improves with more evaluations)."""
    for hop in (1, 2):
        for distance in range(2, 21, 2):
            cfg = load_config([f"hop={hop}", f"distance={distance}", f"profile.realizations={draws}", "method=es"])
            channels = Channels.from_set(prepare_channels(cfg), CPU, DTYPES[cfg.precision.value])
            generator = torch.Generator().manual_seed(cfg.seed)
            reference = reference_sum_rates("manifold", channels, torch.Generator().manual_seed(cfg.seed)).double()
            zf = get_method("zf")(load_config(["method=zf"]).method, channels, generator)
            zf_rate = channels.sum_rates(zf.F, zf.thetas).double()  # no RIS: thetas = [], h = W
            start = time.perf_counter()
            search = PopulationSearch.begin(cfg.method, channels)
            row: dict[str, object] = {"hop": hop, "distance_m": distance, "draws": draws}
            row["off"] = float((search.initial_rate.double() / reference).mean())
            for mark in (20_000, 200_000):
                fraction = search.best_rate.double() / reference
                below_zf = int((search.best_rate.double() < zf_rate).sum())
                if mark == 200_000 and float(fraction.mean()) >= 0.95 and below_zf == 0:
                    row[f"mean @{mark}"] = row[f"worst @{mark}"] = row[f"below zf @{mark}"] = "met at 20,000"
                    continue
                while search.evaluations + cfg.method.population + 1 <= mark:
                    search.step(generator)
                fraction = search.best_rate.double() / reference
                row[f"mean @{mark}"] = float(fraction.mean())
                row[f"worst @{mark}"] = float(fraction.min())
                row[f"below zf @{mark}"] = int((search.best_rate.double() < zf_rate).sum())
            row["wall_s"] = time.perf_counter() - start
            rows.append(row)
    return pd.DataFrame(rows)


def part_quality(rows: Rows) -> pd.DataFrame:
    for setting in ("fig3 20 W seed 5", "fig2 2 hops 10 m"):
        for method, budget in (("es", 200_000), ("ddpg_hybrid", 5_000)):
            row = trace_learner([*SETTINGS[setting], f"method={method}"], budget, (), (0.90, 0.95))
            rows.append({"learner": method, "setting": setting, "budget": budget, **row})
    return pd.DataFrame(rows)


def part_equal(rows: Rows) -> pd.DataFrame:
    """DDPG given P = 32 exploratory actions a step against method=es and the one-copy hybrid at equal budgets:
    to 200,000 evaluations on the Fig. 3 channel, 20,000 on the Fig. 2 two-hop one."""
    marks = (5_000, 20_000, 200_000)
    for setting, budget in (("fig3 20 W seed 5", 200_000), ("fig2 2 hops 10 m", 20_000)):
        learners = (
            ("es", ["method=es"], 1, budget),
            ("ddpg_hybrid x 32 copies", ["method=ddpg_hybrid"], 32, budget),
            ("ddpg_hybrid", ["method=ddpg_hybrid"], 1, 5_000),
        )
        for name, extra, parallel, steps_budget in learners:
            row = trace_learner([*SETTINGS[setting], *extra], steps_budget, marks, parallel=parallel, cosine=True)
            for mark in marks:
                if mark > steps_budget:
                    row[f"@{mark}"] = math.nan
            rows.append({"learner": name, "setting": setting, **row})
    return pd.DataFrame(rows)


PARTS = ("ablation", "ceiling", "fig3", "fig2", "quality", "equal")
BLOCKS = (*PARTS, "ablation_summary")  # the generated blocks: each part's table, and the ablation's summary


def ablation_summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per variant: the mean and the worst over the settings of off, @5000 and @20000."""
    columns = ["off", "@5000", "@20000"]
    grouped = table.groupby("variant", sort=False)[columns]
    mean, worst = grouped.mean(), grouped.min()
    out = pd.DataFrame(index=mean.index)
    for column in columns:
        out[f"{column} mean"] = mean[column]
        out[f"{column} worst"] = worst[column]
    out.insert(0, "settings", grouped.size())
    return out.reset_index()


def assemble(out: Path, documents: list[Path]) -> list[str]:
    """Fill the `learners/PART` blocks of `documents` from `out/PART.md` (`tables.fill_blocks`)."""
    return fill_blocks(documents, "learners", out, BLOCKS)


@on_one_thread
def run(part: str, out: Path, draws: int = 8) -> pd.DataFrame:
    """One part's table, written to `out/<part>.csv` and `.md` as its rows come (one thread)."""
    rows = Rows(out, part, show=True)
    trace_learner([*SETTINGS["fig3 20 W seed 5"], "method=es"], 500, ())  # warm-up: the first calls' set-up untimed
    table = {
        "ablation": part_ablation,
        "ceiling": part_ceiling,
        "fig3": part_fig3,
        "fig2": lambda rows: part_fig2(rows, draws),
        "quality": part_quality,
        "equal": part_equal,
    }[part](rows)
    write_table(table, out, part)
    if part == "ablation":
        write_table(ablation_summary(table), out, "ablation_summary")
    return table
