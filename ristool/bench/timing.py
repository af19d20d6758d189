"""What the benchmark families share: the channels of a config on a device (their times are taken by
`ristool.timing`), a training run they decide with, a measurement in a fresh process of its own, and a figure of
`ristool.figures` written as PNG."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import torch

from ristool.channels.channel_set import Channels
from ristool.channels.draw import draw_channels
from ristool.config.compose import load_config
from ristool.io_atomic import atomic_write
from ristool.system_model import DTYPES

if TYPE_CHECKING:
    from matplotlib.figure import Figure

PLAIN = "method.climb_iterations=0"
"""The unfolded policy's decision alone: without it method=unfolded climbs from the decision (`methods.unfolded`)."""
PLAIN_POLICY = ["method=unfolded", PLAIN]


def channels_for(overrides: list[str], device: torch.device) -> Channels:
    """The realizations `ristool generate` would draw for `overrides`, on `device`."""
    cfg = load_config(overrides)
    return Channels.from_set(draw_channels(cfg), device, DTYPES[cfg.precision.value])


def trained(folder: Path, overrides: list[str], episodes: int, steps: int, *extra: str) -> Path:
    """`ristool train` of `overrides` for `episodes` episodes of `steps` steps (then `extra`) into `folder`,
    resumed where a checkpoint is there, so that a finished run is taken as it is; its checkpoint."""
    from ristool import api

    checkpoint = folder / "checkpoint.pt"
    api.train(
        *overrides,
        f"profile.episodes={episodes}",
        f"profile.steps_per_episode={steps}",
        f"profile.checkpoint_every={steps}",
        *extra,
        f"resume={str(checkpoint.is_file()).lower()}",
        f"output_dir={folder}",
    )
    return checkpoint


def write_png(figure: Figure, *paths: Path | None) -> None:
    """`figure` as PNG (130 dpi), drawn once, to each of `paths` that is not None, atomically: every copy the same
    bytes (matplotlib's constrained layout moves by a pixel between two saves of one figure)."""
    drawn = io.BytesIO()
    figure.savefig(drawn, format="png", dpi=130)
    for path in paths:
        if path is not None:
            atomic_write(path, lambda f: f.write(drawn.getvalue()))


ONE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def in_fresh_process(function: str, *args: object, one_thread: bool = True) -> object:
    """`function` ("module:name") called on `args` (JSON values) in a fresh Python process, so that its peak
    resident memory is its own, with one BLAS and OpenMP thread where `one_thread`: its result (JSON, the last
    line it prints), or the last line of its error as a string."""
    module, name = function.split(":")
    code = f"import json, sys; from {module} import {name}; print(json.dumps({name}(*json.loads(sys.argv[1]))))"
    env = dict(os.environ, **ONE_THREAD) if one_thread else None
    done = subprocess.run(
        [sys.executable, "-c", code, json.dumps(args)], capture_output=True, text=True, env=env, check=False
    )
    if done.returncode != 0:
        return (done.stderr.strip().splitlines() or ["failed"])[-1]
    return json.loads(done.stdout.strip().splitlines()[-1])
