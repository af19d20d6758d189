r"""The DDPG ablation (docs/ablation.md): each agent variant on fixed channels and seeds, as a fraction of
`method.reference`'s (manifold's) sum rate on the same channel.

A run is `episodes` episodes of `steps` steps of one agent (as `ristool train` plays them: episode e is the
channel of `jobs.train.episode_channels(cfg, e)`), all through `rl.rollout.rollout_step`. Per episode it records

    off        rate of the episode's initial action: the same pipeline with learning off (Table I: the max-min
               SINR action; closed-form F: every theta = 1 and that F)
    reward@N   mean reward over steps [0.9 N, N) (the exploring action's rate), / manifold
    policy@N   rate of the noise-free action mu(s_N) at step N, / manifold
    best       the best reward of the episode, / manifold

    python -m ristool.bench_ddpg --grid screen --out results/ablation   (CSV + markdown table)

Runs one process on one thread (torch.set_num_threads(1)); steps/s is measured on whatever else the machine runs.
"""

from __future__ import annotations

import argparse
import csv
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from ristool.channels.draw import episode_channels
from ristool.config.compose import load_config
from ristool.methods.base import reference_rate
from ristool.rl.agent import DdpgAgent
from ristool.rl.env import make_env
from ristool.rl.rollout import begin_episodes, rollout_step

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
COLUMNS = [
    "variant", "system", "pt_w", "seed", "episode", "steps", "manifold_bps_hz", "off",
    "reward@1000", "policy@1000", "reward@5000", "policy@5000", "reward@end", "policy@end", "best", "steps_per_s",
]  # fmt: skip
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
    agent: DdpgAgent | None = None
    rows = []
    for episode in range(run.episodes):
        channels = episode_channels(cfg, episode, device)
        reference = reference_rate(cfg, channels, episode)
        env = make_env(cfg.method, channels)
        if agent is None:
            agent = DdpgAgent(cfg.method, env.layout, run.steps, 1, device, generator)
        episodes = begin_episodes(agent, env, generator)
        rewards = torch.empty(run.steps)
        policy: dict[int, float] = {}
        start = time.perf_counter()
        for t in range(run.steps):
            _, reward, _ = rollout_step(agent, episodes)
            rewards[t] = reward[0]
            if t + 1 in MARKS or t + 1 == run.steps:
                greedy = agent.act(episodes.previous, episodes.features, explore=False)
                policy[t + 1] = float(env.rate(greedy)[0])
            if (t + 1) % PROGRESS_EVERY == 0:  # a long run shows where it stands even if it is stopped
                print(f"  {run.variant} pt={run.pt_w} seed={run.seed} ep={episode} step {t + 1}: reward over the last "
                      f"tenth / manifold {window(rewards[: t + 1], t + 1) / reference:.3f}", flush=True)  # fmt: skip
        seconds = time.perf_counter() - start
        agent.end_episode()

        rows.append(
            {
                "variant": run.variant,
                "system": run.system,
                "pt_w": run.pt_w,
                "seed": run.seed,
                "episode": episode,
                "steps": run.steps,
                "manifold_bps_hz": reference,
                "off": float(episodes.initial_rate[0]) / reference,
                **{f"reward@{n}": window(rewards, n) / reference for n in MARKS},
                **{f"policy@{n}": policy.get(n, math.nan) / reference for n in MARKS},
                "reward@end": window(rewards, run.steps) / reference,
                "policy@end": policy[run.steps] / reference,
                "best": float(rewards.max()) / reference,
                "steps_per_s": run.steps / seconds,
            }
        )
    return rows


def markdown(rows: list[dict[str, object]]) -> str:
    """One line per run (variant, P_t, seed, episode), then, where a variant has several, the mean over its runs
    of each episode."""
    cols = ["off", "reward@1000", "policy@1000", "reward@5000", "policy@5000", "reward@end", "policy@end", "best"]
    lines = [
        "| variant | P_t (W) | seed | episode | steps | " + " | ".join(cols) + " | steps/s |",
        "|" + "---|" * (len(cols) + 6),
    ]

    def cells(group: list[dict[str, object]]) -> str:
        out = []
        for col in cols:
            values = [float(r[col]) for r in group if not math.isnan(float(r[col]))]  # type: ignore[arg-type]
            out.append(f"{sum(values) / len(values):.3f}" if values else "-")
        speed = sum(float(r["steps_per_s"]) for r in group) / len(group)  # type: ignore[misc, arg-type]
        return " | ".join(out) + f" | {speed:.0f} |"

    groups: dict[tuple, list[dict[str, object]]] = {}
    for r in rows:
        lines.append(f"| {r['variant']} | {float(r['pt_w']):g} | {int(r['seed'])} | {int(r['episode'])} | "  # type: ignore[call-overload, arg-type]
                     f"{int(r['steps'])} | " + cells([r]))  # type: ignore[call-overload]  # fmt: skip
        groups.setdefault((r["variant"], int(r["episode"]), int(r["steps"])), []).append(r)  # type: ignore[call-overload]
    for (variant, episode, steps), group in groups.items():
        if len(group) > 1:
            lines.append(f"| **{variant}, mean of {len(group)}** | | | {episode} | {steps} | " + cells(group))
    return "\n".join(lines) + "\n"


def evaluate_rates(overrides: list[str], out: Path) -> np.ndarray:
    """Per-realization sum rates [R] of `ristool evaluate` with `overrides` (its own code path)."""
    from ristool.jobs.evaluate import evaluate

    cfg = load_config([*overrides, f"output_dir={out}", "device=cpu"])
    return evaluate(cfg, overrides).metrics["sum_rate_bps_hz"].to_numpy()


FIG2_METHODS = {  # label -> overrides of `ristool evaluate`
    "zf (no RIS)": ["method=zf"],
    "off (theta=1, hybrid's F)": ["method=ddpg_hybrid", "method.steps_per_episode=1", "method.noise_std=0.0"],
    "random phases": ["method=random"],
    "ddpg (Table I)": ["method=ddpg"],
    "ddpg_hybrid": ["method=ddpg_hybrid"],
}


def fig2_rows(hops: list[int], distances: list[float], realizations: int, steps: int, out: Path) -> list[dict]:
    """Fig. 2 setting, online `ristool evaluate` at `steps` per draw: each method's mean sum rate / manifold's."""
    rows = []
    for hop in hops:
        for distance in distances:
            base = ["system=fig2", f"hop={hop}", f"distance={distance}", f"profile.realizations={realizations}",
                    f"profile.steps_per_episode={steps}"]  # fmt: skip
            where = out / f"hop{hop}_d{distance:g}"
            reference = evaluate_rates([*base, "method=manifold"], where / "manifold")
            row: dict[str, object] = {"hop": hop, "distance_m": distance, "steps": steps, "realizations": realizations,
                                      "manifold_bps_hz": float(reference.mean())}  # fmt: skip
            for label, overrides in FIG2_METHODS.items():
                start = time.perf_counter()
                rates = evaluate_rates([*base, *overrides], where / label.split()[0])
                row[label] = float(rates.mean() / reference.mean())
                row[f"{label} s"] = time.perf_counter() - start
            print(row, flush=True)
            rows.append(row)
    return rows


def fig2_markdown(rows: list[dict]) -> str:
    labels = list(FIG2_METHODS)
    lines = ["| hop | distance (m) | steps | draws | manifold (bit/s/Hz) | " + " | ".join(labels) + " |",
             "|" + "---|" * (len(labels) + 5)]  # fmt: skip
    for r in rows:
        cells = " | ".join(f"{r[label]:.3f}" for label in labels)
        lines.append(f"| {r['hop']} | {r['distance_m']:g} | {r['steps']} | {r['realizations']} | "
                     f"{r['manifold_bps_hz']:.3f} | {cells} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def read_rows(path: Path) -> list[dict[str, object]]:
    with open(path, newline="") as f:
        return [
            {k: (v if k in ("variant", "system") else float(v)) for k, v in row.items()} for row in csv.DictReader(f)
        ]


def frozen_markdown(folder: Path) -> str:
    """Frozen policies on unseen draws (scripts/ddpg_ablation.sh's `frozen/`): mean sum rate / manifold's."""
    import pandas as pd

    reference = pd.read_csv(folder / "manifold" / "metrics.csv")["sum_rate_bps_hz"]
    lines = ["| policy on 8 unseen draws (Fig. 3, 30 W) | / manifold |", "|---|---|"]
    for label, sub in (("initial action (theta = 1, hybrid's F)", "off"), ("Table I agent, frozen", "ddpg/eval"),
                       ("ddpg_hybrid agent, frozen", "ddpg_hybrid/eval")):  # fmt: skip
        path = folder / sub / "metrics.csv"
        if path.is_file():
            rate = pd.read_csv(path)["sum_rate_bps_hz"]
            lines.append(f"| {label} | {float((rate / reference).mean()):.3f} |")
    return "\n".join(lines) + "\n"


BEGIN, END = "<!-- begin generated by python -m ristool.bench_ddpg --assemble -->", "<!-- end generated -->"


def assemble(folder: Path, doc: Path) -> None:
    """Write the tables of `folder` (scripts/ddpg_ablation.sh's output) into `doc` between BEGIN and END."""
    parts = []
    sections = (
        (("main_table1",), "Table I as written"),
        (("main_hybrid", "main_hybrid_b", "main_hybrid_c"), "The improved agent (method=ddpg_hybrid)"),
        (("long_hybrid",), "The improved agent, one 20,000-step episode"),
        (("single_table1",), "Table I with one change"),
        (("single_hybrid",), "The improved agent with one of its changes undone or replaced (30 W, seed 1)"),
        (("single_hybrid_anchor",), "Without the anchor (actor_zero_init=false), one more case"),
    )
    for names, title in sections:
        rows = [row for name in names if (folder / name / "ablation.csv").is_file()
                for row in read_rows(folder / name / "ablation.csv")]  # fmt: skip
        if rows:
            parts.append(f"### {title}\n\n" + markdown(rows))
    if (folder / "fig2" / "fig2.md").is_file():
        parts.append("### Fig. 2 setting, online `ristool evaluate`\n\n" + (folder / "fig2" / "fig2.md").read_text())
    if (folder / "frozen" / "manifold" / "metrics.csv").is_file():
        parts.append("### A trained agent used frozen\n\n" + frozen_markdown(folder / "frozen"))
    text = doc.read_text()
    head, _, rest = text.partition(BEGIN)
    _, _, tail = rest.partition(END)
    doc.write_text(head + BEGIN + "\n\n" + "\n".join(parts) + "\n" + END + tail)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS))
    parser.add_argument("--powers", nargs="+", type=float, default=[5.0, 30.0])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--system", default="fig3")
    parser.add_argument("--out", type=Path, required=True, help="folder for ablation.csv and ablation.md")
    parser.add_argument("--assemble", type=Path, help="write the tables of --out into this markdown file instead")
    parser.add_argument("--fig2", action="store_true", help="the Fig. 2 evaluate rows instead (fig2.csv, fig2.md)")
    parser.add_argument("--hops", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--distances", nargs="+", type=float, default=[5.0, 15.0])
    parser.add_argument("--realizations", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.assemble:
        assemble(args.out, args.assemble)
        return
    args.out.mkdir(parents=True, exist_ok=True)
    if args.fig2:
        rows2 = fig2_rows(args.hops, args.distances, args.realizations, args.steps, args.out / "runs")
        with open(args.out / "fig2.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, list(rows2[0]))
            writer.writeheader()
            writer.writerows(rows2)
        (args.out / "fig2.md").write_text(fig2_markdown(rows2))
        print(fig2_markdown(rows2))
        return
    path = args.out / "ablation.csv"
    rows: list[dict[str, object]] = []
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, COLUMNS)
        writer.writeheader()
        for variant in args.variants:
            for pt in args.powers:
                for seed in args.seeds:
                    run = Run(variant, args.system, pt, seed, args.episodes, args.steps)
                    for row in run_variant(run, *VARIANTS[variant]):
                        writer.writerow(row)
                        f.flush()
                        rows.append(row)
                        print(
                            f"{variant} pt={pt} seed={seed} ep={row['episode']}: off {row['off']:.3f} "
                            f"reward@end {row['reward@end']:.3f} policy@end {row['policy@end']:.3f} "
                            f"best {row['best']:.3f} ({row['steps_per_s']:.0f} steps/s)",
                            flush=True,
                        )
    (args.out / "ablation.md").write_text(markdown(rows))
    print(markdown(rows))


if __name__ == "__main__":
    main()
