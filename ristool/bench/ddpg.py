r"""The DDPG ablation (docs/ablation.md): each agent variant on fixed channels and seeds, as a fraction of
`method.reference`'s (manifold's) sum rate on the same channel.

A run is `episodes` episodes of `steps` steps of one agent, through the shared loop (`rl.loop`) as `ristool
train` plays them (episode e is the channel of `channels.draw.episode_channels(cfg, e)`). Per episode it records

    off        rate of the episode's initial action: the same pipeline with learning off (Table I: the max-min
               SINR action; closed-form F: every theta = 1 and that F)
    reward@N   mean reward over steps [0.9 N, N) (the exploring action's rate), / manifold
    policy@N   rate of the noise-free action mu(s_N) at step N, / manifold
    best       the best reward of the episode, / manifold

The measurements docs/ablation.md reports are the `STAGES` (declared once, here), run one process at a time on
one thread each (about 45 minutes on the shared 2-core machine):

    python -m ristool.bench ddpg --stage all --out results/ablation       (or --stage 3, --from 4)
    python -m ristool.bench ddpg --variants hybrid --powers 5 --out results/mine   (one grid of your own)
    python -m ristool.bench ddpg --out results/ablation --assemble docs/ablation.md
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from ristool import api
from ristool.bench.timing import trained
from ristool.channels.draw import episode_channels
from ristool.config.compose import load_config
from ristool.io_atomic import atomic_write_text
from ristool.methods.base import reference_rate
from ristool.rl.learners import DdpgLearner
from ristool.rl.loop import run_episodes
from ristool.tables import Rows, fill_blocks, write_table

# name -> (method option, overrides): Table I, Table I with one change, the improved agent (conf/method/
# ddpg_hybrid.yaml) and the improved agent with one of its changes undone or replaced
VARIANTS: dict[str, tuple[str, list[str]]] = {
    "table1": ("ddpg", []),
    "table1+fresh": ("ddpg", ["method.fresh_per_episode=true"]),
    "table1+fresh+beta0": ("ddpg", ["method.fresh_per_episode=true", "method.gamma=0.0"]),
    "table1+td3": ("ddpg", ["method.twin_critics=true", "method.target_noise_std=0.05", "method.policy_delay=2"]),
    "hybrid": ("ddpg_hybrid", []),
    "hybrid-fresh": ("ddpg_hybrid", ["method.fresh_per_episode=false", "method.buffer_size=100000"]),
    "hybrid-anchor": ("ddpg_hybrid", ["method.actor_zero_init=false"]),
    "hybrid-anchor+residual": ("ddpg_hybrid", ["method.residual_scale=0.1"]),
    "hybrid-normalisation": ("ddpg_hybrid", ["method.reward_normalisation=none"]),
    "hybrid+channel_state": ("ddpg_hybrid", ["method.channel_state=true"]),
    "hybrid+beta0.99": ("ddpg_hybrid", ["method.gamma=0.99"]),
    "hybrid+lr1e-3": ("ddpg_hybrid", ["method.actor_lr=0.001"]),
    "hybrid+batch16": ("ddpg_hybrid", ["method.batch_size=16", "method.warmup=16"]),
    "hybrid+td3": (
        "ddpg_hybrid",
        ["method.twin_critics=true", "method.target_noise_std=0.05", "method.policy_delay=2"],
    ),
    "hybrid+zf": ("ddpg_hybrid", ["method.precoder=zf"]),
    "hybrid+wmmse3": ("ddpg_hybrid", ["method.wmmse_steps=3"]),
    "hybrid+anchor_decay": ("ddpg_hybrid", ["method.anchor_decay=true", "method.anchor_scale=1.0"]),
    "hybrid+nodecay": ("ddpg_hybrid", ["method.decay_mode=none"]),
}
MARKS = (1000, 5000)
PROGRESS_EVERY = 2500


@dataclass
class Run:
    variant: str
    system: str
    pt_w: float
    seed: int
    episodes: int
    steps: int


def window(rewards: torch.Tensor, n: int) -> float:
    """Mean of rewards [T] over steps [0.9 n, n); NaN past the episode's end."""
    if n > len(rewards):
        return math.nan
    return float(rewards[n - max(1, n // 10) : n].mean())


def run_variant(run: Run, method: str, overrides: list[str]) -> list[dict[str, object]]:
    cfg = load_config([f"system={run.system}", f"pt={run.pt_w}", f"seed={run.seed}", f"method={method}", "device=cpu",
                       *overrides])  # fmt: skip
    device = torch.device("cpu")
    generator = torch.Generator().manual_seed(run.seed)
    learner = DdpgLearner(cfg.method, episode_channels(cfg, 0, device), run.steps, generator)
    rows = []
    rewards = torch.empty(run.steps)
    policy: dict[int, float] = {}
    reference, start = math.nan, time.perf_counter()
    for step in run_episodes(learner, lambda e: episode_channels(cfg, e, device), run.steps, run.episodes):
        t = step.episode_step
        if t == 0:
            reference = reference_rate(cfg, step.channels, step.episode)
            start = time.perf_counter()  # the episode's steps, without the reference's solve
        rewards[t] = step.reward[0]
        if t + 1 in MARKS or t + 1 == run.steps:
            episodes = learner.episodes
            assert episodes is not None
            greedy = learner.agent.act(episodes.previous, episodes.features, explore=False)
            policy[t + 1] = float(episodes.env.rate(greedy)[0])
        if (t + 1) % PROGRESS_EVERY == 0:  # a long run shows where it stands even if it is stopped
            print(f"  {run.variant} pt={run.pt_w} seed={run.seed} ep={step.episode} step {t + 1}: reward over the "
                  f"last tenth / manifold {window(rewards[: t + 1], t + 1) / reference:.3f}", flush=True)  # fmt: skip
        if t + 1 < run.steps:
            continue
        rows.append(
            {
                "variant": run.variant,
                "system": run.system,
                "pt_w": run.pt_w,
                "seed": run.seed,
                "episode": step.episode,
                "steps": run.steps,
                "manifold_bps_hz": reference,
                "off": float(learner.initial_rate()[0]) / reference,
                **{f"reward@{n}": window(rewards, n) / reference for n in MARKS},
                **{f"policy@{n}": policy.get(n, math.nan) / reference for n in MARKS},
                "reward@end": window(rewards, run.steps) / reference,
                "policy@end": policy[run.steps] / reference,
                "best": float(rewards.max()) / reference,
                "steps_per_s": run.steps / (time.perf_counter() - start),
            }
        )
        policy = {}
    return rows


def ablation_table(rows: list[dict[str, object]]) -> pd.DataFrame:
    """One line per run (variant, P_t, seed, episode), then, where a variant has several, the mean over its runs
    of each episode."""
    cols = ["off", "reward@1000", "policy@1000", "reward@5000", "policy@5000", "reward@end", "policy@end", "best"]
    table = pd.DataFrame(rows)
    lines = table[["variant", "pt_w", "seed", "episode", "steps", *cols, "steps_per_s"]].copy()
    lines = lines.rename(columns={"pt_w": "P_t (W)", "steps_per_s": "steps/s"})
    lines[["seed", "episode", "steps"]] = lines[["seed", "episode", "steps"]].astype(int)
    means = []
    for (variant, episode, steps), group in table.groupby(["variant", "episode", "steps"], sort=False):
        if len(group) > 1:
            mean = {"variant": f"**{variant}, mean of {len(group)}**", "P_t (W)": "", "seed": "",
                    "episode": int(episode), "steps": int(steps)}  # fmt: skip
            mean.update({col: group[col].mean() for col in cols})
            mean["steps/s"] = group["steps_per_s"].mean()
            means.append(mean)
    return pd.concat([lines, pd.DataFrame(means)], ignore_index=True) if means else lines


def evaluate_rates(overrides: list[str], out: Path) -> np.ndarray:
    """Per-realization sum rates [R] of `ristool evaluate` with `overrides` (its own code path, `api.evaluate`)."""
    return (
        api.evaluate("overwrite=true", *overrides, output_dir=out, device="cpu").metrics["sum_rate_bps_hz"].to_numpy()
    )


FIG2_METHODS = {  # label -> overrides of `ristool evaluate`
    "zf (no RIS)": ["method=zf"],
    "off (theta=1, hybrid's F)": ["method=ddpg_hybrid", "method.steps_per_episode=1", "method.noise_std=0.0"],
    "random phases": ["method=random"],
    "ddpg (Table I)": ["method=ddpg"],
    "ddpg_hybrid": ["method=ddpg_hybrid"],
}


def fig2_rows(rows: Rows, hops: list[int], distances: list[float], realizations: int, steps: int, out: Path) -> None:
    """Fig. 2 setting, online `ristool evaluate` at `steps` per draw: each method's mean sum rate / manifold's."""
    for hop in hops:
        for distance in distances:
            base = ["system=fig2", f"hop={hop}", f"distance={distance}", f"profile.realizations={realizations}",
                    f"profile.steps_per_episode={steps}"]  # fmt: skip
            where = out / f"hop{hop}_d{distance:g}"
            reference = evaluate_rates([*base, "method=manifold"], where / "manifold")
            row: dict[str, object] = {"hop": hop, "distance (m)": distance, "steps": steps, "draws": realizations,
                                      "manifold (bit/s/Hz)": float(reference.mean())}  # fmt: skip
            seconds = {}
            for label, overrides in FIG2_METHODS.items():
                start = time.perf_counter()
                rates = evaluate_rates([*base, *overrides], where / label.split()[0])
                row[label] = float(rates.mean() / reference.mean())
                seconds[f"{label} s"] = time.perf_counter() - start
            print({**row, **seconds}, flush=True)
            rows.append(row)


def frozen_rows(rows: Rows, out: Path, steps: int) -> None:
    """Train each agent on episode 0's channel (Fig. 3, 30 W) for `steps` steps, then play its policy without
    learning on 8 unseen draws (seed 11): mean sum rate / manifold's there, beside the initial action's."""
    unseen = ["system=fig3", "pt=30", "seed=11", "profile.realizations=8", "device=cpu"]
    reference = evaluate_rates([*unseen, "method=manifold"], out / "manifold").mean()
    off = ["method=ddpg_hybrid", "method.steps_per_episode=1", "method.noise_std=0.0"]
    rows.append({"policy on 8 unseen draws (Fig. 3, 30 W)": "initial action (theta = 1, hybrid's F)",
                 "/ manifold": float(evaluate_rates([*unseen, *off], out / "off").mean() / reference)})  # fmt: skip
    for label, method in (("Table I agent, frozen", "ddpg"), ("ddpg_hybrid agent, frozen", "ddpg_hybrid")):
        agent = [f"method={method}", "system=fig3", "pt=30", "device=cpu"]
        checkpoint = trained(out / method / "train", agent, 1, steps, "method.reference=null")
        frozen = [f"method={method}", *unseen, "method.online=false", "method.steps_per_episode=1",
                  f"method.checkpoint={checkpoint}", f"output_dir={out / method / 'eval'}"]  # fmt: skip
        rate = api.evaluate("overwrite=true", *frozen).metrics["sum_rate_bps_hz"].mean()
        rows.append({"policy on 8 unseen draws (Fig. 3, 30 W)": label, "/ manifold": float(rate / reference)})


@dataclass(frozen=True)
class Stage:
    """One measurement of docs/ablation.md: a grid of variants (or the Fig. 2 rows, or the frozen policies), its
    folder under --out, and the section of the document its table goes to (stages with one title share it)."""

    number: int  # the order they run in (several stages may share a number)
    folder: str
    title: str
    variants: tuple[str, ...] = ()
    powers: tuple[float, ...] = ()
    seeds: tuple[int, ...] = ()
    episodes: int = 1
    steps: int = 1000
    kind: str = "variants"  # variants | fig2 | frozen


HYBRID = "The improved agent (method=ddpg_hybrid)"
SINGLE = ("hybrid-anchor", "hybrid-normalisation", "hybrid+channel_state", "hybrid+beta0.99", "hybrid+lr1e-3",
          "hybrid+td3", "hybrid+nodecay")  # fmt: skip
STAGES = (  # in the document's order
    Stage(3, "main_table1", "Table I as written", ("table1",), (5.0, 30.0), (0,), 2, 1000),
    Stage(1, "main_hybrid", HYBRID, ("hybrid",), (5.0,), (0,), 2, 5000),  # a first and a later episode
    Stage(2, "main_hybrid_b", HYBRID, ("hybrid",), (5.0, 30.0), (1,), 1, 5000),
    Stage(2, "main_hybrid_c", HYBRID, ("hybrid",), (30.0,), (0,), 1, 5000),
    Stage(8, "long_hybrid", "The improved agent, one 20,000-step episode", ("hybrid",), (20.0,), (0,), 1, 20000),
    Stage(6, "single_table1", "Table I with one change", ("table1+fresh",), (5.0, 30.0), (1,), 2, 1000),
    Stage(
        7,
        "single_hybrid",
        "The improved agent with one of its changes undone or replaced (30 W, seed 1)",
        SINGLE,
        (30.0,),
        (1,),
        1,
        1000,
    ),  # fmt: skip
    # the anchor question (hybrid-anchor beat hybrid on the one case of stage 7): one more case
    Stage(
        9,
        "single_hybrid_anchor",
        "Without the anchor (actor_zero_init=false), one more case",
        ("hybrid-anchor",),
        (5.0,),
        (0,),
        1,
        3000,
    ),  # fmt: skip
    Stage(4, "fig2", "Fig. 2 setting, online `ristool evaluate`", steps=200, kind="fig2"),
    Stage(5, "frozen", "A trained agent used frozen", steps=1000, kind="frozen"),
)
TABLE = "ablation"  # each stage's table: <out>/<folder>/ablation.csv and .md


def run_grid(rows: Rows, variants: list[str], powers: list[float], seeds: list[int], episodes: int, steps: int,
             system: str = "fig3") -> None:  # fmt: skip
    """Every variant at every power and seed, `episodes` episodes of `steps` steps each."""
    for variant in variants:
        for pt in powers:
            for seed in seeds:
                for row in run_variant(Run(variant, system, pt, seed, episodes, steps), *VARIANTS[variant]):
                    rows.append(row)
                    print(f"{variant} pt={pt} seed={seed} ep={row['episode']}: off {row['off']:.3f} "
                          f"reward@end {row['reward@end']:.3f} policy@end {row['policy@end']:.3f} "
                          f"best {row['best']:.3f} ({row['steps_per_s']:.0f} steps/s)", flush=True)  # fmt: skip


def run_stage(stage: Stage, out: Path) -> None:
    """One stage into `out/<folder>/`: its rows as they come (ablation.csv), then its table (ablation.md)."""
    folder = out / stage.folder
    print(f"== stage {stage.number} ({stage.folder}) {time.strftime('%H:%M:%S')}", flush=True)
    rows = Rows(folder, "rows")
    if stage.kind == "fig2":
        fig2_rows(rows, [1, 2], [5.0, 15.0], 2, stage.steps, folder / "runs")
        table = pd.DataFrame(list(rows))
    elif stage.kind == "frozen":
        frozen_rows(rows, folder, stage.steps)
        table = pd.DataFrame(list(rows))
    else:
        run_grid(rows, list(stage.variants), list(stage.powers), list(stage.seeds), stage.episodes, stage.steps)
        table = ablation_table(list(rows))
    write_table(table, folder, TABLE)


def assemble(out: Path, documents: list[Path]) -> list[str]:
    """The `ddpg/ablation` block of `documents`: each stage's table under its section title, in STAGES order."""
    sections: dict[str, list[str]] = {}
    for stage in STAGES:
        table = out / stage.folder / f"{TABLE}.md"
        if table.is_file():
            sections.setdefault(stage.title, []).append(table.read_text())
    if not sections:
        return []
    text = "\n".join(f"### {title}\n\n" + "\n".join(tables) for title, tables in sections.items())
    atomic_write_text(out / f"{TABLE}.md", text)
    return fill_blocks(documents, "ddpg", out, (TABLE,))
