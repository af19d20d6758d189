"""What every figure draws a method and a hop count with: one colour per method (the method table's order, the
same colour at every hop and in every figure), one line style per hop count."""

from __future__ import annotations

from collections.abc import Iterable

from ristool.config.schema import METHODS

HOP_STYLES = {0: ":", 1: "--", 2: "-"}  # the line style of each hop count (more hops: dash-dot)
MORE_HOPS = "-."


def hop_style(hop: int) -> str:
    return HOP_STYLES.get(int(hop), MORE_HOPS)


def method_colours(methods: Iterable[str]) -> dict[str, str]:
    """One colour per method, by its place in the method table (so ZF is always C0, random phases C1, ...), a
    method not in the table after them: the same method keeps its colour at every hop and in every figure."""
    order = list(METHODS)
    others = sorted(m for m in dict.fromkeys(methods) if m not in METHODS)
    return {m: f"C{i % 10}" for i, m in enumerate([*order, *others])}
