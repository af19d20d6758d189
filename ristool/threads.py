"""torch on one thread for a while: how a decision is timed as a user meets it (one channel, one core)."""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import ParamSpec, TypeVar

import torch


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
