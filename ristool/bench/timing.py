"""What the benchmark families share: the channels of a config on a device (their times are taken by
`ristool.timing`), and a figure of `ristool.figures` written as PNG."""

from __future__ import annotations

import io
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


def channels_for(overrides: list[str], device: torch.device) -> Channels:
    """The realizations `ristool generate` would draw for `overrides`, on `device`."""
    cfg = load_config(overrides)
    return Channels.from_set(draw_channels(cfg), device, DTYPES[cfg.precision.value])


def write_png(figure: Figure, *paths: Path | None) -> None:
    """`figure` as PNG (130 dpi), drawn once, to each of `paths` that is not None, atomically: every copy the same
    bytes (matplotlib's constrained layout moves by a pixel between two saves of one figure)."""
    drawn = io.BytesIO()
    figure.savefig(drawn, format="png", dpi=130)
    for path in paths:
        if path is not None:
            atomic_write(path, lambda f: f.write(drawn.getvalue()))
