r"""An outside check of the agents: Stable-Baselines3's TD3 on the public gymnasium environment
(`rl.env.RisBeamformingEnv`), on the same channel and step budget as ristool's two agents.

The channel is episode 0 of `ristool train system=SYSTEM pt=PT seed=SEED` (`channels.draw.episode_channels`);
TD3 runs with the library's defaults except a buffer of the step budget and Gaussian action noise of std 0.1
(as Table I's exploration), on one thread. Each row: the mean reward over the last tenth of the steps and the
best reward, as fractions of manifold's sum rate on that channel, and steps/s.

    pip install 'ristool[bench]'
    python -m ristool.bench sb3 --steps 1000 --out results/bench    (sb3.csv, sb3.md)
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from ristool.bench.ddpg import Run, run_variant
from ristool.channels.draw import episode_channels
from ristool.config.compose import load_config
from ristool.errors import RistoolError
from ristool.methods.base import reference_rate
from ristool.rl.env import RisBeamformingEnv
from ristool.tables import write_table
from ristool.timing import on_one_thread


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


@on_one_thread
def run(system: str, pt_w: float, seed: int, steps: int, out: Path) -> pd.DataFrame:
    """TD3's row and ristool's two, written to `out/sb3.csv` and `.md` (one thread)."""
    rows = [td3_row(system, pt_w, seed, steps), *ristool_rows(system, pt_w, seed, steps)]
    table = pd.DataFrame(rows)
    table.insert(1, "setting", [f"{r['system']}, {r['pt_w']:g} W, seed {r['seed']}" for r in rows])
    table = table.drop(columns=["system", "pt_w", "seed"]).rename(
        columns={
            "last_tenth": "reward over the last tenth / manifold",
            "best": "best / manifold",
            "steps_per_s": "steps/s",
        }  # fmt: skip
    )
    write_table(table, out, "sb3")
    return table
