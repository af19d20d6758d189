"""What every benchmark family times with: the best wall time of a few repeats, and the channels of a config."""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import ParamSpec, TypeVar

import torch

from ristool.channels.channel_set import Channels
from ristool.channels.draw import draw_channels
from ristool.config.compose import load_config
from ristool.system_model import DTYPES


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


@contextmanager
def one_thread() -> Iterator[None]:
    """torch on one thread inside (the families measure one core), its thread count restored after, so that a
    caller in the same process (a notebook, the tests) keeps its own."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


P = ParamSpec("P")
T = TypeVar("T")


def on_one_thread(function: Callable[P, T]) -> Callable[P, T]:
    """`function` run inside `one_thread()`."""

    @functools.wraps(function)
    def wrapped(*args: P.args, **kwargs: P.kwargs) -> T:
        with one_thread():
            return function(*args, **kwargs)

    return wrapped
