"""Where the BS, the RISs of the chain and the users stand (scenario `chain`), and the array layouts.

Coordinates in metres, z = 0 plane for the nodes:
    BS at the origin, its M-antenna ULA along the y axis, facing +x.
    User k at distance d from the BS, in a cluster of fixed lateral extent: y_k ~ U[-w, w] with
    w = min(user_half_width_m, d / 2), p_k = (sqrt(d^2 - y_k^2), y_k, 0) (drawn per realization).
    RIS 1 stands beside the BS at (first_ris_x_m, first_ris_y_m), as the BS's external analog precoder.
    A chain of I >= 2 continues along the two walls of a corridor y = +-ris_offset_m: RIS i (i >= 2) at
    x_i = x_1 + (i - 1) / (I - 1) (x_I - x_1), on the wall y = (-1)^i ris_offset_m, so that each RIS sees the
    next across the corridor. The last RIS stands beside the users, x_I = d (default), half-way,
    x_I = x_1 + (d - x_1) / 2, or at a fixed x_I (`scenario.last_ris`). Every RIS is a UPA in a vertical plane
    (x-z) facing the corridor.
"""

from __future__ import annotations

import math

import numpy as np

from ristool.channels.streams import Rng


def last_ris_x_m(where: str, distance_m: float, first_ris_x_m: float, fixed_x_m: float) -> float:
    """x_I of a chain of I >= 2: beside the users (`users`), `halfway` from RIS 1 to them, or `fixed`."""
    return {"users": distance_m, "halfway": first_ris_x_m + (distance_m - first_ris_x_m) / 2, "fixed": fixed_x_m}[where]


def ris_positions_m(
    hop: int, last_x_m: float, ris_offset_m: float, first_ris_x_m: float, first_ris_y_m: float
) -> np.ndarray:
    """Centres of the chain's RISs, [I, 3], from RIS 1 at (x_1, y_1) to the last at x = `last_x_m`."""
    if hop == 0:
        return np.zeros((0, 3))
    x = np.linspace(first_ris_x_m, last_x_m, hop) if hop > 1 else np.array([first_ris_x_m])
    index = np.arange(1, hop + 1)
    y = np.where(index % 2 == 1, -ris_offset_m, ris_offset_m)
    y[0] = first_ris_y_m
    return np.stack([x, y, np.zeros(hop)], axis=-1)


def user_positions_m(realizations: int, users: int, distance_m: float, half_width_m: float, rng: Rng) -> np.ndarray:
    """User positions [R, K, 3] on the arc of radius `distance_m` around the BS, |y| <= min(w, d / 2)."""
    width = min(half_width_m, distance_m / 2)
    y = rng.uniform(-width, width, size=(realizations, users))
    return np.stack([np.sqrt(distance_m**2 - y**2), y, np.zeros_like(y)], axis=-1)


def upa_shape(elements: int) -> tuple[int, int]:
    """(rows, columns) of the most nearly square UPA with `elements` cells: 128 -> (8, 16), 64 -> (8, 8)."""
    rows = max(r for r in range(1, int(math.isqrt(elements)) + 1) if elements % r == 0)
    return rows, elements // rows


def ula_offsets_m(antennas: int, spacing_m: float) -> np.ndarray:
    """BS antenna offsets from the array centre, [M, 3], along y."""
    y = (np.arange(antennas) - (antennas - 1) / 2) * spacing_m
    return np.stack([np.zeros_like(y), y, np.zeros_like(y)], axis=-1)


def upa_offsets_m(elements: int, spacing_m: float, rows: int | None = None) -> np.ndarray:
    """RIS cell offsets from the surface centre, [N, 3], in the x-z plane (the wall), row-major: `rows` rows
    along z (a divisor of N; None: `upa_shape`'s most nearly square) of N / rows cells along x."""
    rows, cols = upa_shape(elements) if rows is None else (rows, elements // rows)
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
