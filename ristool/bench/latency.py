r"""A decision's time against its quality (`python -m ristool.bench latency`; BENCHMARKS.md, docs/ablation.md).

At 0.12 THz a walking user's channel stays for about a millisecond (`physics.link_budget.coherence_time_s`:
1.06 ms at 1 m/s, 0.35 ms at 3 m/s); a decision slower than that is made for a channel that is gone.

Parts (`--part`), each writing `<part>.csv` and `<part>.md` under `--out` as its rows come:

    latency   every method on the draws of each of `SETTINGS` (`ristool evaluate`'s channels of seed TEST_SEED,
              which no training run draws): one decision's wall time, F and every phase from the channel in
              memory, one thread, warm (median and worst over the draws); decisions per second batched on every
              core; the sum rate as a fraction of manifold's (its defaults) on the same draws (mean and worst).
              The classical front is manifold cut at 1-50 iterations; the learners are es at budgets, Table I's
              agent trained over many episodes and used frozen (one actor pass), and the unfolded policy
              untrained and trained (on the setting, `ristool train`) at each depth. Also latency.png: quality
              against latency with the coherence times marked (`figures.latency`; a copy at `--figure`), and
              at `--bench-csv` "the policy" of each setting (the fastest trained depth at 0.95 of manifold,
              worst draw 0.90) in bench.csv's columns, for BENCHMARKS.md's targets (`benchmarks`).
    policy    the unfolded policy trained once per model of `MODELS` (a setting, or one model across the Fig. 2
              distances, across P_t, on another channel model) and tested on unseen draws at each test point:
              mean and worst fraction, beside the same layers untrained
    warm      method=es from the trained policy's decision against es from its own start: the reward
              evaluations each needs to reach 0.99 of manifold on the same draws
    training  the training curves of `TRAINING_MODELS` (from their rewards.csv): the minibatch's rate against
              the held-out fraction of manifold, from the untrained layers' (step 0) on; and policy_training.png
              (`figures.policy_training`; a copy at `--training-figure`)
    channels  the policies of `CHANNEL_POLICIES` (trained on Rayleigh, los, multiray, and across them) decided on
              unseen Fig. 3 draws of every channel model of the motion study: the fraction of manifold (mean,
              interval, worst), the compiled decision's median time, and of the worst draw what the start
              already gives and how near parallel the users' channels are under the policy's phases and
              manifold's (why a cross-model draw fails)
    floor     the untrained policy's compiled and numpy decision times at 2-12 layers beside the arithmetic floor
              of one decision: its complex multiply-adds at this machine's one-thread rate on its largest product
    compiled  manifold compiled against its torch reference in the same run: a decision's median and worst, one
              iteration beside its arithmetic floor, the rate ratio, and 256 draws solved at once on every core
    fast      the fast method (method=unfolded's default: the trained policy, then short climbs of manifold from
              its decision, the spectral and a random start) beside the policy alone, on unseen draws of every
              channel model (Fig. 3 20 W) and of Fig. 2's two hops at 2-20 m: fraction of manifold and time
    restarts  manifold's restarts (1-16), WMMSE steps (1, 4) and tolerance (1e-5, 1e-6) on 64 unseen draws of
              every channel model of the motion study, per setting: the share of draws within 1 % of the best
              found (32 restarts, each converged to 1e-8), the worst and mean ratio, and one decision's time

Times are the decision timer's (`evaluation.timer`): the solver on one realization, one thread, warm (for
method=unfolded its own per-decision time, `decision_s`, which leaves out the untrained comparison the solver
also computes; for Table I's frozen agent its networks are loaded once and each decision is its start plus one
actor pass). Decisions under FAST_S are timed again REPEATS times, round-robin over every such method and draw
(`timing.interleaved_best`), and the best of each draw's kept: this shared machine has slow spells of seconds
that would otherwise fall on one method's draws and not another's. The trained models go to `<out>/models/NAME`
and are reused when they are there (a finished training run is resumed as finished, `bench.timing.trained`).

    python -m ristool.bench latency --part latency --out results/latency [--figure docs/latency.png]
    python -m ristool.bench latency --out results/latency --assemble BENCHMARKS.md --assemble docs/ablation.md
"""

from __future__ import annotations

import dataclasses
import math
import re
import statistics
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from ristool import intervals
from ristool.beamforming.unfolded_compiled import decision_macs
from ristool.beamforming.unfolded_layers import neutral
from ristool.bench.timing import PLAIN, PLAIN_POLICY, channels_for, trained, write_png
from ristool.benchmarks import policy_rows, write_rows
from ristool.channels.channel_set import Channels
from ristool.config.compose import load_config
from ristool.evaluation.timer import time_decisions, time_method
from ristool.figures import latency as latency_figure
from ristool.figures import policy_training
from ristool.methods.base import Solution, get_method, reference_sum_rates
from ristool.methods.ddpg import frozen_decisions
from ristool.methods.unfolded import climbed_decisions, decide_all, parameters, single_decisions
from ristool.rl.learners import PopulationLearner
from ristool.rl.loop import run_episode
from ristool.rl.unfolded_training import Parameters, read_parameters
from ristool.system_model import effective_channel
from ristool.tables import Rows, fill_blocks, read_table, write_table
from ristool.timing import best_time, interleaved_best, one_thread, time_each, timed


@dataclass(frozen=True)
class Copies:
    """Where the family writes beyond `--out`, each None: not written. `figure`: latency.png's copy (BENCHMARKS.md
    shows docs/latency.png); `training_figure`: policy_training.png's; `bench_csv`: the policy's rows in bench.csv's
    columns, which `ristool report` reads beside bench.csv (`benchmarks.COMPANIONS`)."""

    figure: Path | None = None
    training_figure: Path | None = None
    bench_csv: Path | None = None


TEST_SEED = 100  # the seed of every test draw: `ristool evaluate`'s stream, which no training pool shares
CPU = torch.device("cpu")
REPEATS, FAST_S = 7, 0.05  # decisions faster than FAST_S are timed again, REPEATS times round-robin, the best kept
BATCH_REPEAT_S = 2.0  # batched calls faster than this are timed REPEATS times more, the best kept

SETTINGS: dict[str, tuple[list[str], int]] = {
    "fig3 20 W": (["system=fig3", "pt=20"], 16),
    "fig2 2 hops 10 m": (["system=fig2", "hop=2", "distance=10"], 8),
}
"""Each setting's overrides and test draws."""


@dataclass(frozen=True)
class Model:
    """One trained unfolded policy: its training overrides (a setting, grids of distances or powers), depth, and
    where it is tested: {label: (overrides, draws)}."""

    overrides: list[str]
    layers: int
    tests: dict[str, tuple[list[str], int]] = field(default_factory=dict)
    steps: int = 300  # per episode
    episodes: int = 2


def _fig2(hop: int) -> dict[str, tuple[list[str], int]]:
    return {f"{d} m": ([f"hop={hop}", f"distance={d}"], 8) for d in range(2, 21, 2)}


FIG2_DISTANCES = "method.train_distances_m=[2,4,6,8,10,12,14,16,18,20]"
MODELS: dict[str, Model] = {
    **{
        f"fig3 {pt} W L{L}": Model(["system=fig3", f"pt={pt}"], L, {f"{pt} W": (["system=fig3", f"pt={pt}"], 16)})
        for pt in (5, 20, 30)
        for L in (2, 4, 6)
    },
    "fig3 5-30 W L4": Model(
        ["system=fig3", "pt=20", "method.train_pt_w=[5,10,20,30]"],
        4,
        {f"{pt} W": (["system=fig3", f"pt={pt}"], 16) for pt in (5, 20, 30)},
    ),
    **{
        f"fig2 2 hops 10 m L{L}": Model(["system=fig2", "hop=2", "distance=10"], L, {"10 m": (["hop=2"], 8)})
        for L in (4, 8, 12)
    },
    "fig2 1 hop 2-20 m L4": Model(["system=fig2", "hop=1", FIG2_DISTANCES], 4, _fig2(1)),
    "fig2 1 hop 2-20 m L6": Model(["system=fig2", "hop=1", FIG2_DISTANCES], 6, _fig2(1)),
    "fig2 2 hops 2-20 m L8": Model(["system=fig2", "hop=2", FIG2_DISTANCES], 8, _fig2(2)),
    "fig2 2 hops 2-20 m L12": Model(["system=fig2", "hop=2", FIG2_DISTANCES], 12, _fig2(2)),
    "fig3 default": Model(["system=fig3"], 4, steps=500, episodes=4),  # `ristool train method=unfolded system=fig3`
    "fig3 los L4": Model(
        ["system=fig3", "pt=20", "channel=los"], 4, {"los": (["system=fig3", "pt=20", "channel=los"], 16)}
    ),
    "fig3 multiray L4": Model(
        ["system=fig3", "pt=20", "channel=multiray"],
        4,
        {"multiray": (["system=fig3", "pt=20", "channel=multiray"], 16)},
    ),
    "fig3 20 W L4, every channel model": Model(
        ["system=fig3", "pt=20", "method.train_channels=[rayleigh,los,multiray]", "method.train_k_factors_db=[3,7,15]"],
        4,
        {"20 W": (["system=fig3", "pt=20"], 16)},
    ),
    "fig3 20 W L4 (rayleigh) on los, multiray": Model(
        ["system=fig3", "pt=20"],
        4,
        {m: (["system=fig3", "pt=20", f"channel={m}"], 16) for m in ("los", "multiray")},
    ),
}
"""The trained policies of the `policy` part (and, by name, of `latency`)."""


def model_folder(name: str, out: Path) -> Path:
    """Where the model `name` is trained: `out/models/NAME`, NAME made safe for a path."""
    return out / "models" / re.sub(r"[^A-Za-z0-9._-]+", "_", name)


def train_model(name: str, out: Path) -> Path:
    """`MODELS[name]` trained by `ristool train method=unfolded` into `model_folder` (`trained`); its checkpoint."""
    model = MODELS[name]
    given = ["method=unfolded", *model.overrides, f"method.layers={model.layers}"]
    return trained(model_folder(name, out), given, model.episodes, model.steps)


def test_draws(overrides: list[str], draws: int) -> Channels:
    """`ristool evaluate`'s draws of `overrides` with seed TEST_SEED."""
    return channels_for([*overrides, f"seed={TEST_SEED}", f"profile.realizations={draws}"], CPU)


def reference_rates(channels: Channels) -> torch.Tensor:
    """The reference's sum rates [R] on `channels`: manifold with its defaults (`methods.base.reference_sum_rates`)."""
    return reference_sum_rates("manifold", channels, torch.Generator().manual_seed(TEST_SEED)).double()


@dataclass(frozen=True)
class Entry:
    """One row of the latency table: the method and its overrides; `model`: a trained policy of MODELS whose
    checkpoint is added (`method.checkpoint`), or "table1" for Table I's agent trained on the setting."""

    label: str
    overrides: list[str]
    model: str | None = None
    batch: int = 64  # draws of the batched rate


MANIFOLD_CUT = ["method=manifold", "method.restarts=1", "method.tolerance=0"]
ENTRIES: list[Entry] = [
    Entry("zf (no RIS)", ["method=zf"], batch=256),
    Entry("random phases", ["method=random"], batch=256),
    *[Entry(f"manifold, {n} iterations", [*MANIFOLD_CUT, f"method.max_iterations={n}"]) for n in (1, 2, 5, 10, 20, 50)],
    Entry("manifold (its defaults: the yardstick)", ["method=manifold"], batch=16),  # the label the tables show
    *[Entry(f"es, {n} evaluations", ["method=es", f"method.evaluations={n}"], batch=16) for n in (500, 2000, 20000)],
    Entry(
        "ddpg (Table I) trained, frozen: one pass",
        ["method=ddpg", "method.online=false", "method.steps_per_episode=1"],
        "table1",
    ),
    *[Entry(f"unfolded L{L} untrained", [*PLAIN_POLICY, f"method.layers={L}"], batch=1024) for L in (2, 4, 6, 8, 12)],
    *[
        Entry(f"unfolded L{L} trained", [*PLAIN_POLICY, f"method.layers={L}"], f"L{L}", batch=1024)
        for L in (2, 4, 6, 8, 12)
    ],
    *[  # the numpy reference of the same decisions, beside the compiled ascent above (the default)
        Entry(
            f"unfolded L{L} trained, numpy",
            [*PLAIN_POLICY, f"method.layers={L}", "method.compiled=false"],
            f"L{L}",
            batch=1024,
        )
        for L in (2, 4, 8)
    ],
    *[  # method=unfolded's default: the policy, then the climbs from it, the spectral and a random start
        Entry(f"unfolded L{L} trained, climbs (the default)", ["method=unfolded", f"method.layers={L}"], f"L{L}")
        for L in (4, 8)
    ],
]


def table1_checkpoint(setting: str, out: Path) -> Path:
    """Table I's agent trained on `setting` over 10 episodes of 300 steps (fresh channels each), its checkpoint."""
    overrides, _ = SETTINGS[setting]
    folder = model_folder(f"table1 {setting}", out)
    return trained(folder, ["method=ddpg", *overrides], 10, 300, "method.reference=null")


def policy_model(setting: str, layers: int) -> str | None:
    """The MODELS entry trained on `setting` at depth `layers` (named "SETTING L<layers>"), if there is one."""
    name = f"{setting} L{layers}"
    return name if name in MODELS else None


def decided(entry: Entry, overrides: list[str], channels: Channels) -> tuple[Solution, np.ndarray]:
    """The solution on every draw, each decided alone by the decision timer (`evaluation.timer`: one thread, after
    one warm-up decision; draw r from a generator seeded TEST_SEED + r), and the seconds of each decision
    (method=unfolded: its own `decision_s`; Table I's frozen agent: `methods.ddpg.frozen_decisions`')."""
    cfg = load_config(overrides).method
    if entry.model == "table1":
        decide = frozen_decisions(cfg, channels, torch.Generator().manual_seed(TEST_SEED))
        solutions, seconds = time_decisions(decide, channels.shape[0])
    else:
        solutions, seconds = time_method(cfg, channels, lambda r: TEST_SEED + r)
    return Solution.concatenate(solutions), seconds


def timed_rates(cfg: object, channels: Channels) -> tuple[np.ndarray, np.ndarray]:
    """The method of `cfg` (a method's config) on each draw alone by the decision timer (`time_method`, draw r
    from a generator seeded TEST_SEED + r): the sum rate of each draw's decision [R] and its seconds [R]."""
    solutions, seconds = time_method(cfg, channels, lambda r: TEST_SEED + r)
    solution = Solution.concatenate(solutions)
    return channels.sum_rates(solution.F, solution.thetas).double().numpy(), seconds


def batched_rate(entry: Entry, overrides: list[str]) -> float:
    """Decisions per second of one batched call on `entry.batch` draws, every core (after a warm-up call; the
    best of REPEATS more where a call takes under BATCH_REPEAT_S)."""
    cfg = load_config(overrides).method
    channels = test_draws(overrides, entry.batch)
    if cfg.name == "unfolded" and cfg.climb_iterations == 0:  # a policy's batched path: torch, not per channel

        def call() -> object:
            return decide_all(channels, parameters(cfg))
    else:
        solver = get_method(cfg.name)

        def call() -> object:
            return solver(cfg, channels, torch.Generator().manual_seed(TEST_SEED))

    call()
    _, seconds = timed(call)
    if seconds < BATCH_REPEAT_S:  # a slow spell of the shared machine would otherwise decide the row
        seconds = min(seconds, best_time(call, repeats=REPEATS))
    return entry.batch / seconds


def one_decision(overrides: list[str], channels: Channels, r: int) -> Callable[[], object]:
    """A call that decides draw r as the method's solver does; method=unfolded: its numpy decision alone (what
    `decision_s` times)."""
    cfg = load_config(overrides).method
    if cfg.name == "unfolded" and cfg.climb_iterations > 0:
        return partial(climbed_decisions(cfg, channels, parameters(cfg), torch.Generator().manual_seed(TEST_SEED)), r)
    if cfg.name == "unfolded":
        return partial(single_decisions(channels, parameters(cfg), compiled=cfg.compiled is not False), r)
    solver, one = get_method(cfg.name), channels.realization(r)
    return lambda: solver(cfg, one, torch.Generator().manual_seed(TEST_SEED + r))


def fraction_interval(fractions: np.ndarray, name: str = "fraction") -> dict[str, float]:
    """{name ci low, name ci high}: the Student interval of the mean of the draws' fractions of manifold
    (`intervals.mean_interval`, 95 %)."""
    span = intervals.mean_interval(fractions)
    return {f"{name} ci low": span.low, f"{name} ci high": span.high}


def part_latency(rows: Rows, out: Path, copies: Copies) -> pd.DataFrame:
    for setting, (overrides, draws) in SETTINGS.items():
        channels = test_draws(overrides, draws)
        reference = reference_rates(channels)
        measured: list[tuple[Entry, list[str], np.ndarray, np.ndarray]] = []  # entry, overrides, fractions, seconds
        for entry in ENTRIES:
            extra = list(entry.overrides)
            if entry.model == "table1":
                extra.append(f"method.checkpoint={table1_checkpoint(setting, out)}")
            elif entry.model is not None:
                name = policy_model(setting, int(entry.model[1:]))
                if name is None:
                    continue
                extra.append(f"method.checkpoint={train_model(name, out)}")
            given = [*overrides, *extra]
            solution, seconds = decided(entry, given, channels)
            share = channels.sum_rates(solution.F, solution.thetas).double() / reference
            measured.append((entry, given, share.numpy(), seconds))
        fast = {
            e.label: [one_decision(g, channels, r) for r in range(draws)]
            for e, g, _, t in measured
            if t.max() < FAST_S and e.model != "table1"
        }
        with one_thread():
            for call in (c for calls in fast.values() for c in calls):
                call()  # warm
            retimed = interleaved_best(fast, REPEATS)
        for entry, given, fractions, seconds in measured:
            seconds = retimed.get(entry.label, seconds)
            row = {
                "setting": setting,
                "method": entry.label,
                "draws": draws,
                "fraction mean": float(fractions.mean()),
                **fraction_interval(fractions),
                "fraction worst": float(fractions.min()),
                "decision ms median": statistics.median(seconds) * 1e3,
                "decision ms worst": float(seconds.max()) * 1e3,
                "batched decisions/s": batched_rate(entry, given),
            }
            rows.append(row)
    table = pd.DataFrame(rows)
    write_png(latency_figure.render(table)[0], out / "latency.png", copies.figure)
    if copies.bench_csv is not None:
        write_rows(policy_rows(table), copies.bench_csv)
    return table


def part_policy(rows: Rows, out: Path, copies: Copies) -> pd.DataFrame:
    for name, model in MODELS.items():
        checkpoint = train_model(name, out)
        trained = read_parameters(checkpoint)
        for test, (overrides, draws) in model.tests.items():
            channels = test_draws(overrides, draws)
            reference = reference_rates(channels)
            given = [*overrides, "method=unfolded", f"method.layers={model.layers}"]
            cfg = load_config(given).method
            plain, taught = decide_all(channels, parameters(cfg)), decide_all(channels, trained)
            untrained = channels.sum_rates(plain.F, plain.thetas).double() / reference
            learned = channels.sum_rates(taught.F, taught.thetas).double() / reference
            row = {
                "model": name,
                "test": test,
                "layers": model.layers,
                "draws": draws,
                "trained mean": float(learned.mean()),
                **fraction_interval(learned.numpy(), "trained"),
                "trained worst": float(learned.min()),
                "untrained mean": float(untrained.mean()),
                **fraction_interval(untrained.numpy(), "untrained"),
                "untrained worst": float(untrained.min()),
            }
            rows.append(row)
    return pd.DataFrame(rows)


WARM_MODELS = {"fig3 20 W": "fig3 20 W L4", "fig2 2 hops 10 m": "fig2 2 hops 10 m L8"}
"""The trained policy es starts from in the `warm` part, per setting."""
WARM_TARGET = 0.99
WARM_BUDGET = 100_000  # reward evaluations per draw


def evaluations_to(learner: PopulationLearner, channels: Channels, reference: torch.Tensor) -> np.ndarray:
    """Play method=es on every draw side by side until each draw's best rate reaches WARM_TARGET of the
    reference's or the budget is spent: the reward evaluations each draw needed ([R]; NaN: not within it)."""
    needed = np.full(channels.shape[0], math.nan)
    steps = (WARM_BUDGET - learner.start_evaluations) // learner.evaluations_per_step
    for step in run_episode(learner, channels, steps):
        search = learner.search
        assert search is not None
        if step.episode_step == 0:  # the start itself may already be there
            started = (learner.initial_rate().double().cpu() >= WARM_TARGET * reference).numpy()
            needed[started] = learner.start_evaluations
        reached = (search.best_rate.double().cpu() >= WARM_TARGET * reference).numpy()
        needed[reached & np.isnan(needed)] = step.evaluations
        if not np.isnan(needed).any():
            break
    return needed


def part_warm(rows: Rows, out: Path, copies: Copies) -> pd.DataFrame:
    for setting, (overrides, draws) in SETTINGS.items():
        channels = test_draws(overrides, draws)
        reference = reference_rates(channels)
        checkpoint = train_model(WARM_MODELS[setting], out)
        for start, extra in (
            ("its own (best of ones, spectral)", []),
            (f"the policy {WARM_MODELS[setting]}", ["method.start=unfolded", f"method.start_checkpoint={checkpoint}"]),
        ):
            cfg = load_config([*overrides, "method=es", *extra]).method
            learner = PopulationLearner(cfg, channels, torch.Generator().manual_seed(TEST_SEED))
            with one_thread():
                needed = evaluations_to(learner, channels, reference)
            started = (learner.initial_rate().double().cpu() / reference).numpy()
            row = {
                "setting": setting,
                "es starts from": start,
                "draws": draws,
                "start's fraction mean": float(started.mean()),
                **fraction_interval(started, "start's fraction"),
                f"evaluations to {WARM_TARGET} median": float(np.nanmedian(needed))
                if not np.isnan(needed).all()
                else math.nan,
                f"evaluations to {WARM_TARGET} worst": float(np.nanmax(needed))
                if not np.isnan(needed).any()
                else math.nan,
                "draws not there": int(np.isnan(needed).sum()),
            }
            rows.append(row)
    return pd.DataFrame(rows)


TRAINING_MODELS = ("fig3 20 W L4", "fig3 5 W L4", "fig2 2 hops 10 m L8", "fig2 1 hop 2-20 m L6", "fig3 los L4")
"""The models whose training curves the `training` part tabulates and draws."""
WINDOW = 50  # steps: the training curve's running mean


def training_curve(name: str, out: Path) -> pd.DataFrame:
    """`MODELS[name]`'s training run (trained first where it is not there), one row a step: `minibatch`, its
    minibatch's mean sum rate over the held-out draws' manifold mean (a running mean over WINDOW steps), and
    `validation`, the policy's mean fraction of manifold on the held-out draws (row 0: the untrained layers')."""
    train_model(name, out)
    rewards = read_table(model_folder(name, out) / "rewards.csv")
    ratio = rewards["reward"] / rewards["reference_bps_hz"]
    return pd.DataFrame(
        {
            "step": rewards["step"] + 1,
            "minibatch": ratio.rolling(WINDOW, min_periods=1).mean(),
            "validation": rewards["validation_over_reference"],
        }
    )


def curves_table(curves: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """The training curves as one table (`figures.policy_training.COLUMNS`), model by model."""
    return pd.concat([curve.assign(model=name) for name, curve in curves.items()], ignore_index=True)


def part_training(rows: Rows, out: Path, copies: Copies) -> pd.DataFrame:
    curves = {name: training_curve(name, out) for name in TRAINING_MODELS}
    for name, curve in curves.items():
        last = int(curve["step"].iloc[-1])
        for done in sorted({1, 50, 100, 200, 300, last // 2, last}):
            at = curve[curve["step"] == done].iloc[0]
            row = {
                "model": name,
                "steps done": done,
                f"minibatch / manifold (mean of {WINDOW} steps)": float(at["minibatch"]),
                "held-out fraction": float(at["validation"]),
            }
            rows.append(row)
    figure, _ = policy_training.render(curves_table(curves), WINDOW)
    write_png(figure, out / "policy_training.png", copies.training_figure)
    return pd.DataFrame(rows)


CHANNEL_POLICIES = ("fig3 20 W L4", "fig3 los L4", "fig3 multiray L4", "fig3 20 W L4, every channel model")
"""The policies the `channels` part decides on every channel model: trained on Rayleigh (the defaults), on los
(K = 10 dB), on multiray, and on a pool spread over Rayleigh, los at K = 3, 7 and 15 dB and multiray."""


def largest_user_cosine(channels: Channels, thetas: list[torch.Tensor]) -> np.ndarray:
    """Per draw [R]: max over user pairs k != j of |h_k h_j^H| / (||h_k|| ||h_j||), the effective channels h [R, K, M]
    under `thetas`: near 1 where two users' channels are near parallel (a near rank-one chain)."""
    h = effective_channel(channels.W, channels.H, channels.G, thetas).to(torch.complex128)
    unit = h / h.abs().square().sum(-1, keepdim=True).sqrt()
    gram = (unit @ unit.mH).abs()
    gram = gram - torch.diag_embed(torch.diagonal(gram, dim1=-2, dim2=-1))
    return gram.amax((-2, -1)).numpy()


def part_channels(rows: Rows, out: Path, copies: Copies) -> pd.DataFrame:
    """Each of `CHANNEL_POLICIES` decided on 16 unseen Fig. 3 (20 W) draws of every channel model of the motion
    study (`bench.motion.CHANNEL_MODELS`): its fraction of manifold (mean, its 95 % interval, worst), the median
    compiled decision time on one thread, and of its worst draw the start's fraction (the total-gain alignment
    and one WMMSE step, no layer) and the users' largest channel cosine under the policy's phases and manifold's."""
    from ristool.bench.motion import CHANNEL_MODELS

    for name in CHANNEL_POLICIES:
        checkpoint = train_model(name, out)
        trained = read_parameters(checkpoint)
        start = Parameters(neutral(0), trained.start_sweeps)
        for test, overrides in CHANNEL_MODELS.items():
            given = ["system=fig3", "pt=20", *overrides]
            channels = test_draws(given, 16)
            cfg = load_config([*given, "method=manifold"]).method
            optimum = get_method("manifold")(cfg, channels, torch.Generator().manual_seed(TEST_SEED))
            reference = channels.sum_rates(optimum.F, optimum.thetas).double()
            decision = decide_all(channels, trained)
            share = (channels.sum_rates(decision.F, decision.thetas).double() / reference).numpy()
            started = decide_all(channels, start)
            start_share = (channels.sum_rates(started.F, started.thetas).double() / reference).numpy()
            one = single_decisions(channels, trained)
            with one_thread():
                _, seconds = time_each(one, channels.shape[0])
            worst = int(np.argmin(share))
            policy_cos, optimum_cos = (largest_user_cosine(channels, t) for t in (decision.thetas, optimum.thetas))
            rows.append(
                {
                    "policy": name,
                    "decided on": test,
                    "draws": len(share),
                    "fraction mean": float(share.mean()),
                    **fraction_interval(share),
                    "fraction worst": float(share[worst]),
                    "decision ms median": float(np.median(seconds)) * 1e3,
                    "worst draw: start's fraction": float(start_share[worst]),
                    "worst draw: users' cosine, policy": float(policy_cos[worst]),
                    "worst draw: users' cosine, manifold": float(optimum_cos[worst]),
                }
            )
    return pd.DataFrame(rows)


FLOOR_LAYERS = (2, 4, 8, 12)


def machine_gflops(shape: tuple[int, int, int], dtype: type = np.complex64, repeats: int = 2000) -> float:
    """This machine's rate (GFLOP/s, 8 flops a complex multiply-add) on one thread for the product [n, k] @ [k, m]
    of `shape`, the best of `repeats` calls: what the decision's largest product can reach."""
    n, k, m = shape
    rng = np.random.default_rng(0)
    a: np.ndarray = (rng.standard_normal((n, k)) + 1j * rng.standard_normal((n, k))).astype(dtype)
    b: np.ndarray = (rng.standard_normal((k, m)) + 1j * rng.standard_normal((k, m))).astype(dtype)
    out: np.ndarray = np.empty((n, m), dtype)
    with one_thread():
        seconds = best_time(lambda: np.matmul(a, b, out=out), repeats)
    return 8 * n * k * m / seconds / 1e9


def part_floor(rows: Rows, out: Path, copies: Copies) -> pd.DataFrame:
    """The arithmetic floor of one compiled decision per setting and depth: its complex multiply-adds
    (`unfolded_compiled.decision_macs`) at this machine's one-thread rate on its largest product (complex64, the
    default precision), beside the decision's median time measured here (compiled, and the numpy reference;
    each draw's best of REPEATS, round-robin, as the latency part times its fast methods)."""
    for setting, (overrides, draws) in SETTINGS.items():
        channels = test_draws(overrides, draws)
        M, K = channels.W.shape[-1], channels.W.shape[-2]
        elements = [h.shape[-2] for h in channels.H]
        reaches = [g is not None for g in channels.G]
        sizes = [M, *elements]
        largest = max(((sizes[i + 1], sizes[i], M) for i in range(1, len(elements))), default=(K, sizes[1], M))
        rate = machine_gflops(largest)
        calls: dict[str, list[Callable[[], object]]] = {}
        macs: dict[int, int] = {}
        for layers in FLOOR_LAYERS:
            cfg = load_config([*overrides, "method=unfolded", f"method.layers={layers}"]).method
            macs[layers] = decision_macs(M, K, elements, reaches, layers, cfg.start_sweeps)
            for compiled in (True, False):
                one = single_decisions(channels, parameters(cfg), compiled=compiled)
                calls[f"L{layers} {'compiled' if compiled else 'numpy'}"] = [partial(one, r) for r in range(draws)]
        with one_thread():
            for call in (c for draw_calls in calls.values() for c in draw_calls):
                call()  # warm
            best = interleaved_best(calls, REPEATS)
        for layers in FLOOR_LAYERS:
            rows.append(
                {
                    "setting": setting,
                    "layers": layers,
                    "complex multiply-adds": macs[layers],
                    "GFLOP/s (one thread, largest product)": rate,
                    "floor ms": 8 * macs[layers] / rate / 1e6,
                    "compiled ms median": float(np.median(best[f"L{layers} compiled"])) * 1e3,
                    "numpy ms median": float(np.median(best[f"L{layers} numpy"])) * 1e3,
                }
            )
    return pd.DataFrame(rows)


BATCH_DRAWS = 256  # `ristool evaluate method=manifold system=fig3 pt=20 profile.realizations=256`'s solve
CUT_ITERATIONS = 50  # one iteration's time: one restart cut at this many iterations, over this many


def iteration_macs(antennas: int, users: int, elements: list[int], phase_steps: int) -> int:
    """The complex multiply-adds of one manifold iteration (one restart): per RIS i its affine form, what reaches
    it, sum_(1 <= j <= i) N_j N_(j-1) M, and how it reaches the users, sum_(j > i) K N_j N_(j-1); per phase step
    the rate, its gradient and one trial, 3 K N_i M; the WMMSE step's A and solve, K M^2 + M^3. The floor of an
    iteration is 8 flops a multiply-add times this over the machine's rate."""
    M, K = antennas, users
    sizes = [M, *elements]
    total = K * M * M + M**3
    for i in range(len(elements)):
        total += sum(sizes[j + 1] * sizes[j] * M for j in range(1, i + 1))
        total += sum(K * sizes[j + 1] * sizes[j] for j in range(i + 1, len(elements)))
        total += phase_steps * 3 * K * sizes[i + 1] * M
    return total


def part_compiled(rows: Rows, out: Path, copies: Copies) -> pd.DataFrame:
    """manifold compiled (`method.compiled`, the default on the CPU) against its torch reference
    (`method.compiled=false`) in the same run, per setting: one decision at the defaults (median and worst over
    the draws, one thread, warm), one iteration (one restart cut at CUT_ITERATIONS, its time over them) beside its
    arithmetic floor (`iteration_macs` at this machine's one-thread rate), the compiled rate over the reference's
    (mean and worst draw), and BATCH_DRAWS draws solved at once on every core (the solve alone, no process start)."""
    for setting, (overrides, draws) in SETTINGS.items():
        channels = test_draws(overrides, draws)
        M, K = channels.W.shape[-1], channels.W.shape[-2]
        elements = [h.shape[-2] for h in channels.H]
        sizes = [M, *elements]
        largest = max(((sizes[i + 1], sizes[i], M) for i in range(1, len(elements))), default=(K, sizes[1], M))
        rate_gflops = machine_gflops(largest)
        defaults = load_config([*overrides, "method=manifold"]).method
        row: dict[str, object] = {"setting": setting, "draws": draws}
        rates = {}
        batch = test_draws(overrides, BATCH_DRAWS)
        for label, compiled in (("compiled", True), ("reference", False)):
            cfg = dataclasses.replace(defaults, compiled=compiled)
            rates[label], seconds = timed_rates(cfg, channels)
            cut = dataclasses.replace(cfg, restarts=1, tolerance=0.0, max_iterations=CUT_ITERATIONS)
            _, cut_seconds = time_method(cut, channels, lambda r: TEST_SEED + r)
            solve = partial(get_method("manifold"), cfg, batch, torch.Generator().manual_seed(TEST_SEED))
            _, batch_s = timed(solve, CPU)
            row |= {
                f"{label} ms median": float(np.median(seconds)) * 1e3,
                f"{label} ms worst": float(np.max(seconds)) * 1e3,
                f"{label} ms / iteration": float(np.median(cut_seconds)) * 1e3 / CUT_ITERATIONS,
                f"{label} {BATCH_DRAWS} draws s": batch_s,
            }
        macs = iteration_macs(M, K, elements, defaults.phase_steps)
        ratio = rates["compiled"] / rates["reference"]
        row |= {
            "speed-up (median)": row["reference ms median"] / row["compiled ms median"],  # type: ignore[operator]
            f"speed-up ({BATCH_DRAWS} draws)": row[f"reference {BATCH_DRAWS} draws s"]
            / row[f"compiled {BATCH_DRAWS} draws s"],  # type: ignore[operator]
            "iteration floor ms": 8 * macs / rate_gflops / 1e6,
            "rate / reference (mean)": float(ratio.mean()),
            "rate / reference (worst)": float(ratio.min()),
        }
        rows.append(row)
    return pd.DataFrame(rows)


RESTART_COUNTS = (1, 2, 4, 8, 16)  # restarts read against the yardstick
RESTART_STOPS = ((1, 1e-5), (1, 1e-6), (4, 1e-5), (4, 1e-6))  # (wmmse_steps, tolerance), each with these counts
YARDSTICK = {"restarts": 32, "wmmse_steps": 4, "tolerance": 1e-8, "max_iterations": 2000}  # the best found
RESTART_DRAWS, RESTART_TIMED = 64, 4  # draws a channel model, and the first of them timed at each count
NEAR_BEST = 0.99  # a draw is at the best when within 1 % of the yardstick's rate


def part_restarts(rows: Rows, out: Path, copies: Copies) -> pd.DataFrame:
    """manifold's restarts, WMMSE steps and tolerance against the best it finds (`YARDSTICK`: 32 restarts of 4
    WMMSE steps an iteration, each to a tolerance of 1e-8), per setting and channel model of the motion study.
    One compiled solve at each of `RESTART_STOPS` returns
    every restart's final rate (`methods.manifold.restart_rates`), and restart s's start is the same draw at any
    count, so the best of the first S columns is `method.restarts=S`'s result. Per stop and count: the share of
    RESTART_DRAWS draws within NEAR_BEST of the yardstick, the worst and mean draw's ratio, and one decision's
    median time (one thread, the first RESTART_TIMED draws)."""
    from ristool.bench.motion import CHANNEL_MODELS
    from ristool.methods.manifold import restart_rates

    for setting, (overrides, _) in SETTINGS.items():
        for model, given in CHANNEL_MODELS.items():
            channels = test_draws([*overrides, *given], RESTART_DRAWS)
            defaults = load_config([*overrides, *given, "method=manifold"]).method
            generator = partial(torch.Generator().manual_seed, TEST_SEED)
            best = restart_rates(dataclasses.replace(defaults, **YARDSTICK), channels, generator()).max(1)
            timed_draws = channels.map(lambda x: x[:RESTART_TIMED])
            for wmmse_steps, tolerance in RESTART_STOPS:
                cfg = dataclasses.replace(
                    defaults,
                    wmmse_steps=wmmse_steps,
                    tolerance=tolerance,
                    max_iterations=YARDSTICK["max_iterations"],
                    restarts=RESTART_COUNTS[-1],
                )
                outcomes = restart_rates(cfg, channels, generator())
                floor, each = outcomes[:, -1], outcomes[:, :-1]
                for count in RESTART_COUNTS:
                    ratio = np.maximum(each[:, :count].max(1), floor) / best
                    _, seconds = time_method(
                        dataclasses.replace(cfg, restarts=count), timed_draws, lambda r: TEST_SEED + r
                    )
                    rows.append(
                        {
                            "setting": setting,
                            "channel": model,
                            "wmmse steps": wmmse_steps,
                            "tolerance": f"{tolerance:g}",
                            "restarts": count,
                            "draws": len(ratio),
                            f"share within {1 - NEAR_BEST:.0%} of the best": float((ratio >= NEAR_BEST).mean()),
                            "worst / best": float(ratio.min()),
                            "mean / best": float(ratio.mean()),
                            "decision ms median": float(np.median(seconds)) * 1e3,
                        }
                    )
    table = pd.DataFrame(rows)
    write_table(restarts_summary(table), out, RESTARTS_SUMMARY)
    return table


RESTARTS_SUMMARY = "restarts_summary"


def restarts_summary(table: pd.DataFrame) -> pd.DataFrame:
    """The restarts part as one line per setting, channel model and stop, a column per count: the share of draws
    within NEAR_BEST of the best and, in brackets, the worst draw's ratio ('0.98 (0.88)'); and per setting and
    stop a line of the median decision time at each count."""
    share = next(c for c in table.columns if c.startswith("share within"))
    names = ["setting", "channel", "wmmse steps", "tolerance"]
    lines: list[dict[str, object]] = []
    for keys, group in table.groupby(names, sort=False):
        line: dict[str, object] = dict(zip(names, keys, strict=True))
        for _, r in group.iterrows():
            line[f"{r['restarts']} restarts"] = f"{r[share]:.2f} ({r['worst / best']:.2f})"
        lines.append(line)
    for (setting, steps, tolerance), group in table.groupby(["setting", "wmmse steps", "tolerance"], sort=False):
        line = {"setting": setting, "channel": "decision ms (median)", "wmmse steps": steps, "tolerance": tolerance}
        for count, times in group.groupby("restarts")["decision ms median"]:
            line[f"{count} restarts"] = f"{times.median():.3g}"
        lines.append(line)
    return pd.DataFrame(lines)


FAST_POLICIES = {
    "fig3 20 W": ("fig3 default", None),
    "fig2 2 hops 2-20 m": ("fig2 2 hops 2-20 m L8", _fig2(2)),
}
"""The fast method's settings: the policy `ristool train method=unfolded system=fig3` writes (MODELS' "fig3
default") tested on every channel model of the motion study at 20 W, and Fig. 2's two-hop policy at each distance."""
FAST_DRAWS = 16


def fast_tests(setting: str) -> dict[str, list[str]]:
    """The fast part's test points of `setting`: {label: overrides}."""
    from ristool.bench.motion import CHANNEL_MODELS

    _, distances = FAST_POLICIES[setting]
    if distances is None:
        return {model: ["system=fig3", "pt=20", *given] for model, given in CHANNEL_MODELS.items()}
    return {label: ["system=fig2", *given] for label, (given, _) in distances.items()}


def part_fast(rows: Rows, out: Path, copies: Copies) -> pd.DataFrame:
    """The fast method (method=unfolded's default: the trained policy, then `climb_iterations` of manifold from
    its decision, the spectral phases and a random draw, the best kept) beside the policy's decision alone, on
    unseen draws of each test point of `FAST_POLICIES`: the fraction of manifold (mean, interval, worst) and one
    decision's median and worst time (one thread, warm: the method's own `decision_s`)."""
    for setting, (name, _) in FAST_POLICIES.items():
        checkpoint = train_model(name, out)
        layers = MODELS[name].layers
        for test, overrides in fast_tests(setting).items():
            channels = test_draws(overrides, FAST_DRAWS)
            reference = reference_rates(channels)
            for label, plain in (("policy alone", [PLAIN]), ("policy + climbs (the default)", [])):
                given = [*overrides, "method=unfolded", f"method.layers={layers}", f"method.checkpoint={checkpoint}"]
                cfg = load_config([*given, "method.reference=null", *plain]).method
                rates, seconds = timed_rates(cfg, channels)
                share = rates / reference.numpy()
                rows.append(
                    {
                        "setting": setting,
                        "test": test,
                        "decision": label,
                        "draws": len(share),
                        "fraction mean": float(share.mean()),
                        **fraction_interval(share),
                        "fraction worst": float(share.min()),
                        "decision ms median": float(np.median(seconds)) * 1e3,
                        "decision ms worst": float(np.max(seconds)) * 1e3,
                    }
                )
    return pd.DataFrame(rows)


PARTS = ("latency", "policy", "warm", "training", "channels", "floor", "compiled", "restarts", "fast")
RUNNERS = {
    "latency": part_latency,
    "policy": part_policy,
    "warm": part_warm,
    "training": part_training,
    "channels": part_channels,
    "floor": part_floor,
    "compiled": part_compiled,
    "restarts": part_restarts,
    "fast": part_fast,
}


def run(part: str, out: Path, copies: Copies | None = None) -> pd.DataFrame:
    """One part's table, written to `out/<part>.csv` and `.md` as its rows come; `copies`: what it writes beyond
    `out` (none unless given)."""
    rows = Rows(out, part, show=True)
    table = RUNNERS[part](rows, out, copies or Copies())
    write_table(table, out, part)
    return table


def assemble(out: Path, documents: list[Path]) -> list[str]:
    """Fill the `latency/PART` blocks of `documents` from `out/PART.md`."""
    return fill_blocks(documents, "latency", out, (*PARTS, RESTARTS_SUMMARY))
