r"""ristool from Python: the command line's jobs with the same overrides, the channel files, and the score of a
beamformer written anywhere, computed exactly as ristool scores its own methods. The CLI calls these functions.

    import ristool.api as rt

    fig2 = rt.draw("hop=2", distance=10, profile__realizations=8)      # ChannelSet: Fig. 2's draws at 10 m
    F, thetas = my_method(fig2)                                         # F [R, M, K], thetas[i] [R, N_i]
    mine = rt.score(fig2, F, thetas)                                    # one row per realization
    ours = rt.evaluate("method=manifold", "hop=2", distance=10, profile__realizations=8)
    print(mine.sum_rate_bps_hz.mean() / ours.metrics.sum_rate_bps_hz.mean())

Overrides are given as `key=value` strings or as keyword arguments: `pt=10` is `pt=10`; a double underscore is a
dot (`profile__realizations=8` is `profile.realizations=8`, as is `**{"profile.realizations": 8}`); a list or tuple
is a sweep's list of values (`pt=[5, 20]` is `pt=5,20`); None is null. Bad input raises `RistoolError` with the
same one-line message the CLI prints.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import torch

from ristool.channels.channel_set import Channels, ChannelSet
from ristool.channels.draw import prepare_channels
from ristool.channels.files import load_channels, save_channels
from ristool.config.compose import load_config
from ristool.config.schema import RootConfig
from ristool.errors import RistoolError
from ristool.evaluation.scoring import solution_metrics
from ristool.jobs.evaluate import Evaluation
from ristool.jobs.generate import Generation
from ristool.jobs.train import Training
from ristool.methods.base import Solution
from ristool.sweeps.driver import SweepResult
from ristool.system_model import DTYPES

__all__ = [
    "config",
    "draw",
    "evaluate",
    "generate",
    "load_channels",
    "overrides",
    "save_channels",
    "score",
    "sweep",
    "train",
]


def _value(value: object) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (list, tuple)):
        return ",".join(_value(v) for v in value)
    return str(value)


def overrides(*items: str, **keys: object) -> list[str]:
    """The override list of `items` ("key=value") and `keys` (key=value, `__` for a dot), in that order."""
    return [*items, *(f"{key.replace('__', '.')}={_value(value)}" for key, value in keys.items())]


def config(*items: str, job: str = "evaluate", **keys: object) -> RootConfig:
    """The checked, typed config these overrides give (as `ristool config` prints it); `job="train"` defaults the
    method to Table I's agent and requires a learner."""
    return load_config(overrides(*items, **keys), job=job)


def evaluate(*items: str, **keys: object) -> Evaluation:
    """`ristool evaluate`: run `method` on the configured (or `channel_file`'s) realizations. Returns the run folder
    (`run_dir`, with config.yaml, metrics.csv, solution.npz), `metrics` (one row per realization), the summary the
    CLI prints, the `solution` (F [R, M, K], thetas[i] [R, N_i]) and the true `channels` it was measured on."""
    from ristool.jobs.evaluate import evaluate as run

    given = overrides(*items, **keys)
    return run(load_config(given), given)


def generate(*items: str, **keys: object) -> Generation:
    """`ristool generate`: draw the configured realizations into `run_dir/channels.npz` (`channel_set`)."""
    from ristool.jobs.generate import generate as run

    given = overrides(*items, **keys)
    return run(load_config(given), given)


def train(*items: str, **keys: object) -> Training:
    """`ristool train`: Z episodes of T steps of a learner (method=ddpg by default). Returns its summary and run
    folder; `.rewards` is rewards.csv as a DataFrame (one row per step, rewards in bit/s/Hz)."""
    from ristool.jobs.train import train as run

    given = overrides(*items, **keys)
    return run(load_config(given, job="train"), given)


def sweep(*items: str, **keys: object) -> SweepResult:
    """`ristool sweep`: the grid of jobs through a Hydra launcher (`launcher=basic` runs them one by one in this
    machine's processes). Returns the sweep folder, the counts, the failures and `tables.results` (and
    `tables.rewards` for train jobs) as DataFrames. Raises `ristool.sweeps.driver.LaunchError` if the launcher
    itself fails."""
    from ristool.sweeps.driver import sweep as run

    return run(overrides(*items, **keys))


def draw(*items: str, **keys: object) -> ChannelSet:
    """The realizations `ristool evaluate` would run on for these overrides (drawn, or read from `channel_file`):
    W [R, K, M], H_i [R, N_i, N_(i-1)], G_i [R, K, N_i], P_t and the noise power in W."""
    return prepare_channels(load_config(overrides(*items, **keys)))


def score(
    channel_set: ChannelSet,
    F: torch.Tensor | np.ndarray,
    thetas: list[torch.Tensor] | list[np.ndarray],
    precision: str = "complex64",
) -> pd.DataFrame:
    """A beamformer's (F [R, M, K], thetas[i] [R, N_i], one per RIS, complex) sum rates on `channel_set`, computed
    as `ristool evaluate` computes its methods' (the effective channel h = W + sum_i G_i diag(theta_i) H_i ... H_1,
    per-user SINR, sum_k log2(1 + SINR_k)). One row per realization: sum_rate_bps_hz, throughput_bps, power_w
    (tr F F^H), power_over_pt, modulus_error (max_n ||theta_n| - 1|, 0 without RISs), mean_sinr_db, and `feasible`
    (power within P_t and every |theta| = 1, to 1e-4)."""
    channels = Channels.from_set(channel_set, torch.device("cpu"), DTYPES[precision])
    R, K, M = channels.shape
    dtype = channels.W.dtype
    F_t = torch.as_tensor(F).to(dtype)
    phases = [torch.as_tensor(t).to(dtype) for t in thetas]
    if tuple(F_t.shape) != (R, M, K):
        raise RistoolError(f"score: F has shape {tuple(F_t.shape)}; expected [R, M, K] = [{R}, {M}, {K}]")
    elements = [h.shape[1] for h in channels.H]
    if [tuple(t.shape) for t in phases] != [(R, n) for n in elements]:
        shapes = ", ".join(f"[{R}, {n}]" for n in elements) or "none (no RIS)"
        raise RistoolError(f"score: thetas have shapes {[tuple(t.shape) for t in phases]}; expected {shapes}")
    return solution_metrics(channels, Solution(F=F_t, thetas=phases))
