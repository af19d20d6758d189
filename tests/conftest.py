"""Shared fixtures: configs composed through the real conf/, small systems, and channel tensors."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ristool.config.compose import load_config
from ristool.system_model import Channels


@pytest.fixture
def small_overrides() -> list[str]:
    """A small two-hop system that keeps tests fast."""
    return ["antennas=4", "users=3", "elements=16", "hop=2", "profile.realizations=8"]


@pytest.fixture
def small_cfg(small_overrides):
    return load_config(small_overrides)


def cn(rng: np.random.Generator, *shape: int) -> np.ndarray:
    return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) / np.sqrt(2)


def random_channels(
    rng: np.random.Generator, R: int, K: int, M: int, elements: list[int], g_present: list[bool] | None = None
) -> Channels:
    """Unit-variance CN channels in complex128 (for identities that need double precision)."""
    H, G = [], []
    previous = M
    g_present = g_present or [True] * len(elements)
    for n, present in zip(elements, g_present, strict=True):
        H.append(torch.as_tensor(cn(rng, R, n, previous)))
        G.append(torch.as_tensor(cn(rng, R, K, n)) if present else None)
        previous = n
    return Channels(torch.as_tensor(cn(rng, R, K, M)), H, G, pt_w=1.0, noise_w=1e-2, bandwidth_hz=1e9)
