"""`method=coordinate`: a ristool method declared by an installed package (the entry point in pyproject.toml).

Element-wise coordinate ascent of the RIS phases for the true sum rate: from the spectral closed form, each sweep
visits every element of every RIS in turn and sets its phase to the best of `grid` levels (or keeps it), the
precoder being zero forcing with water-filling on h(theta) (regularised ZF when K > M); at the end, F takes
`wmmse_steps` WMMSE updates and the better of that and the closed form is kept. A classical search that needs no
gradient, a fair point of comparison for the learners that see only rewards.

This module may import `ristool.config.keys` (and nothing else of ristool's config) at import time: it is loaded
while ristool builds its method table. The solver module is imported only when the method runs.
"""

from __future__ import annotations

from dataclasses import dataclass

from ristool.config.keys import COUNT, TOLERANCE, Interval, Method, at_least, key


@dataclass
class CoordinateConfig:
    """Options of `method=coordinate` (each with its range, as ristool's own keys)."""

    name: str = key("coordinate", "the option's name")
    sweeps: int = key(3, "passes over every element of every RIS", COUNT)
    grid: int = key(16, "phase levels tried per element, 2 pi l / grid", Interval(2, 4096, what="levels"))
    tolerance: float = key(1e-4, "stop when a sweep raises the sum rate by less than this fraction", TOLERANCE)
    wmmse_steps: int = key(20, "WMMSE updates of F after the last sweep", at_least(0, "WMMSE updates"))


METHOD = Method(
    schema=CoordinateConfig,
    solver="ristool_coordinate.solver.solve_coordinate",
    help="element-wise phase search on a grid, ZF (plugin example)",
    label="coordinate ascent",
)
