"""What every benchmark family times with: the best wall time of a few repeats, and the channels of a config."""

from __future__ import annotations

import time
from collections.abc import Callable

import torch

from ristool.channels.channel_set import Channels
from ristool.channels.draw import draw_channels
from ristool.config.compose import load_config
from ristool.system_model import DTYPES
from ristool.threads import on_one_thread, one_thread

__all__ = ["best_time", "channels_for", "on_one_thread", "one_thread"]


def best_time(run: Callable[[], object], repeats: int = 3, device: torch.device | None = None) -> float:
    """Best wall time of `repeats` calls after one warm-up call (seconds)."""

    def timed() -> float:
        if device is not None and device.type == "cuda":
            torch.cuda.synchronize(device)
        start = time.perf_counter()
        run()
        if device is not None and device.type == "cuda":
            torch.cuda.synchronize(device)
        return time.perf_counter() - start

    timed()
    return min(timed() for _ in range(repeats))


def channels_for(overrides: list[str], device: torch.device) -> Channels:
    """The realizations `ristool generate` would draw for `overrides`, on `device`."""
    cfg = load_config(overrides)
    return Channels.from_set(draw_channels(cfg), device, DTYPES[cfg.precision.value])
