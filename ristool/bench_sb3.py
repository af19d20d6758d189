r"""An outside check of the agents: Stable-Baselines3's TD3 on the public gymnasium environment
(`rl.env.RisBeamformingEnv`), on the same channel and step budget as ristool's two agents.

The channel is episode 0 of `ristool train system=SYSTEM pt=PT seed=SEED` (`jobs.train.episode_channels`);
TD3 runs with the library's defaults except a buffer of the step budget and Gaussian action noise of std 0.1
(as Table I's exploration), on one thread. Each row: the mean reward over the last tenth of the steps and the
best reward, as fractions of manifold's sum rate on that channel, and steps/s.

    pip install 'ristool[bench]'
    python -m ristool.bench_sb3 --steps 1000 --out results/bench    (sb3.csv, sb3.md)
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np
import torch

from ristool.bench_ddpg import Run, run_variant
from ristool.channels.draw import episode_channels
from ristool.config.compose import load_config
from ristool.errors import RistoolError
from ristool.methods.base import reference_rate
from ristool.rl.env import RisBeamformingEnv

COLUMNS = ["agent", "system", "pt_w", "seed", "steps", "last_tenth", "best", "steps_per_s"]


def td3_row(system: str, pt_w: float, seed: int, steps: int) -> dict[str, object]:
    try:
        from stable_baselines3 import TD3
        from stable_baselines3.common.noise import NormalActionNoise
    except ImportError:
        raise RistoolError("the SB3 row needs stable-baselines3: pip install 'ristool[bench]'") from None
    cfg = load_config([f"system={system}", f"pt={pt_w}", f"seed={seed}", "method=ddpg", "device=cpu"])
    channels = episode_channels(cfg, 0, torch.device("cpu"))
    reference = reference_rate(cfg, channels, 0)
    env = RisBeamformingEnv(channels, steps, cfg.method.penalty, cfg.method.init.value)
    shape = env.action_space.shape or (env.layout.action_dim,)
    noise = NormalActionNoise(np.zeros(shape), 0.1 * np.ones(shape))  # 0.1 on the whitened action, as Table I
    model = TD3("MlpPolicy", env, buffer_size=steps, action_noise=noise, seed=seed, device="cpu", verbose=0)
    rewards: list[float] = []
    original_step = env.step

    def step(action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        result = original_step(action)
        rewards.append(float(result[1]))
        return result

    env.step = step  # type: ignore[method-assign]
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    seconds = time.perf_counter() - start
    tail = np.asarray(rewards[-max(1, steps // 10) :])
    return {
        "agent": "SB3 TD3 (defaults, buffer = budget, noise 0.1)",
        "system": system,
        "pt_w": pt_w,
        "seed": seed,
        "steps": steps,
        "last_tenth": float(tail.mean()) / reference,
        "best": max(rewards) / reference,
        "steps_per_s": steps / seconds,
    }


def ristool_rows(system: str, pt_w: float, seed: int, steps: int) -> list[dict[str, object]]:
    """ristool's two agents on the same channel (episode 0) and budget, through the ablation's runner."""
    rows = []
    for agent, method in (("ristool ddpg (Table I)", "ddpg"), ("ristool ddpg_hybrid", "ddpg_hybrid")):
        (row,) = run_variant(Run(agent, system, pt_w, seed, 1, steps), method, [])
        rows.append(
            {
                "agent": agent,
                "system": system,
                "pt_w": pt_w,
                "seed": seed,
                "steps": steps,
                "last_tenth": row["reward@end"],
                "best": row["best"],
                "steps_per_s": row["steps_per_s"],
            }
        )
    return rows


def markdown(rows: list[dict[str, object]]) -> str:
    lines = [
        "| agent | setting | steps | reward over the last tenth / manifold | best / manifold | steps/s |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r['agent']} | {r['system']}, {r['pt_w']:g} W, seed {r['seed']} | {r['steps']} | "
            f"{float(r['last_tenth']):.3f} | {float(r['best']):.3f} | {float(r['steps_per_s']):.1f} |"  # type: ignore[arg-type]
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--system", default="fig3")
    parser.add_argument("--pt", type=float, default=30.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--out", type=Path, default=Path("results/bench"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = [
        td3_row(args.system, args.pt, args.seed, args.steps),
        *ristool_rows(args.system, args.pt, args.seed, args.steps),
    ]
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "sb3.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    (args.out / "sb3.md").write_text(markdown(rows) + "\n")
    print(markdown(rows))


if __name__ == "__main__":
    main()
