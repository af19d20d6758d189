"""The channels of a config, on a device, for the benchmark families (their times are taken by `ristool.timing`)."""

from __future__ import annotations

import torch

from ristool.channels.channel_set import Channels
from ristool.channels.draw import draw_channels
from ristool.config.compose import load_config
from ristool.system_model import DTYPES


def channels_for(overrides: list[str], device: torch.device) -> Channels:
    """The realizations `ristool generate` would draw for `overrides`, on `device`."""
    cfg = load_config(overrides)
    return Channels.from_set(draw_channels(cfg), device, DTYPES[cfg.precision.value])
