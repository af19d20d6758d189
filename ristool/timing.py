"""Timing as a user meets it: torch on one thread for a while (one channel, one core), a call's wall time with the
device synchronised on both sides, and each of a run of decisions timed alone after a warm-up. The one place a
time is taken: the decision timer (`evaluation.timer`), the policy's solver and every benchmark family call these."""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import ParamSpec, TypeVar

import numpy as np
import torch
from threadpoolctl import threadpool_limits


@contextmanager
def one_thread() -> Iterator[None]:
    """torch and every BLAS and OpenMP pool (numpy's, scipy's, which the compiled decision calls: `threadpoolctl`)
    on one thread inside (the families measure one core), their thread counts restored after, so that a caller in
    the same process (a notebook, the tests) keeps its own."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with threadpool_limits(limits=1):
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


def synchronise(device: torch.device | None) -> None:
    """Wait for a CUDA device's queued work (nothing on the CPU), so that a wall time covers what was asked."""
    if device is not None and device.type == "cuda":
        torch.cuda.synchronize(device)


def timed(call: Callable[[], T], device: torch.device | None = None) -> tuple[T, float]:
    """(call(), its wall time in s), `device` synchronised before and after."""
    synchronise(device)
    began = time.perf_counter()
    result = call()
    synchronise(device)
    return result, time.perf_counter() - began


def time_each(
    decide: Callable[[int], T], count: int, device: torch.device | None = None, warm: bool = True
) -> tuple[list[T], np.ndarray]:
    """decide(r) for r = 0..count-1, each timed alone (`timed`), after one untimed decide(0) where `warm`: (the
    results, seconds [count])."""
    if warm:
        decide(0)
    results, seconds = [], []
    for r in range(count):
        result, took = timed(functools.partial(decide, r), device)
        results.append(result)
        seconds.append(took)
    return results, np.asarray(seconds)


def best_time(run: Callable[[], object], repeats: int = 3, device: torch.device | None = None) -> float:
    """Best wall time of `repeats` calls after one warm-up call (seconds)."""
    timed(run, device)
    return min(timed(run, device)[1] for _ in range(repeats))


def interleaved_best(calls: dict[str, list[Callable[[], object]]], repeats: int) -> dict[str, np.ndarray]:
    """The best of `repeats` timings (`timed`) of each call, the repeats taken round-robin over every name and
    call, so that a slow spell of a shared machine falls on all of them alike: {name: seconds per call}."""
    best = {name: np.full(len(each), np.inf) for name, each in calls.items()}
    for _ in range(repeats):
        for name, each in calls.items():
            for r, call in enumerate(each):
                best[name][r] = min(best[name][r], timed(call)[1])
    return best
