"""Where the BS, the RISs of the chain and the users stand (scenario `chain`), and the array layouts.

Coordinates in metres, z = 0 plane for the nodes:
    BS at the origin, its M-antenna ULA along the y axis, facing +x.
    User k at distance d from the BS, at angle phi_k ~ U[-spread, spread] from the x axis (drawn per
    realization): p_k = d (cos phi_k, sin phi_k, 0).
    The RISs hang on the two walls of a corridor y = -offset and y = +offset, each a UPA in the wall's
    x-z plane facing the corridor, so that each RIS sees the next one across it:
        I = 1: RIS 1 beside the users, at (d, -offset).
        I >= 2: RIS 1 beside the BS at (first_ris_x_m, -offset), RIS I beside the users at x = d, the
                others evenly spaced in x between them; RIS i on the wall y = (-1)^i offset.
"""

from __future__ import annotations

import math

import numpy as np


def ris_positions_m(hop: int, distance_m: float, ris_offset_m: float, first_ris_x_m: float) -> np.ndarray:
    """Centres of the chain's RISs, [I, 3]."""
    if hop == 0:
        return np.zeros((0, 3))
    if hop == 1:
        return np.array([[distance_m, -ris_offset_m, 0.0]])
    x = np.linspace(first_ris_x_m, distance_m, hop)
    y = np.where(np.arange(1, hop + 1) % 2 == 1, -ris_offset_m, ris_offset_m)
    return np.stack([x, y, np.zeros(hop)], axis=-1)


def user_positions_m(
    realizations: int, users: int, distance_m: float, spread_deg: float, rng: np.random.Generator
) -> np.ndarray:
    """User positions [R, K, 3] on the arc of radius `distance_m` around the BS."""
    spread = math.radians(spread_deg)
    phi = rng.uniform(-spread, spread, size=(realizations, users))
    return np.stack([distance_m * np.cos(phi), distance_m * np.sin(phi), np.zeros_like(phi)], axis=-1)


def upa_shape(elements: int) -> tuple[int, int]:
    """(rows, columns) of the most nearly square UPA with `elements` cells: 128 -> (8, 16), 64 -> (8, 8)."""
    rows = max(r for r in range(1, int(math.isqrt(elements)) + 1) if elements % r == 0)
    return rows, elements // rows


def ula_offsets_m(antennas: int, spacing_m: float) -> np.ndarray:
    """BS antenna offsets from the array centre, [M, 3], along y."""
    y = (np.arange(antennas) - (antennas - 1) / 2) * spacing_m
    return np.stack([np.zeros_like(y), y, np.zeros_like(y)], axis=-1)


def upa_offsets_m(elements: int, spacing_m: float) -> np.ndarray:
    """RIS cell offsets from the surface centre, [N, 3], in the x-z plane (the wall), row-major."""
    rows, cols = upa_shape(elements)
    z = (np.arange(rows) - (rows - 1) / 2) * spacing_m
    x = (np.arange(cols) - (cols - 1) / 2) * spacing_m
    zz, xx = np.meshgrid(z, x, indexing="ij")
    return np.stack([xx.ravel(), np.zeros(elements), zz.ravel()], axis=-1)


def array_response(offsets_m: np.ndarray, direction: np.ndarray, wavelength_m: float) -> np.ndarray:
    """Plane-wave phase a_n(u) = exp(j 2 pi / lambda p_n . u) of every element.

    offsets_m: [N, 3]; direction: [..., 3] unit vectors; returns [..., N] complex.
    """
    phase = 2.0 * math.pi / wavelength_m * np.einsum("...c,nc->...n", direction, offsets_m)
    return np.exp(1j * phase)
