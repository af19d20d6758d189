"""How a schema declares a key: `key(default, meaning, range)`, a dataclass field whose metadata holds the key's
meaning and, for an int or float key, its range (an `Interval`); and the ranges the schemas share.

Each field of `schema.py` is one such line, so that a key's default, range and meaning stand together and are
declared once. OmegaConf and Hydra ignore field metadata: a composed config is the same as with plain defaults.
`ranges.check_ranges` refuses a value outside its key's range (a float must also be finite: `nan`, `inf` and
`1e400` are refused by every float key; a key whose default is null takes null as well) and
`python -m ristool.config.ranges` writes the table of docs/keys.md from the same metadata.

This module sits below `schema` in the import order: it imports nothing from ristool.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

# Seeds reach numpy's SeedSequence (any integer >= 0), torch.Generator.manual_seed (up to 2^64 - 1, after the
# offsets below 2^20 that derived generators add) and the int64 `seed` columns of metrics, rewards and the
# aggregated tables, which set the bound: 2^63 - 1.
SEED_MAX = 2**63 - 1


@dataclass(frozen=True)
class Interval:
    """low <= x <= high (strict where `open_low` / `open_high`); None: unbounded on that side."""

    low: float | None = None
    high: float | None = None
    open_low: bool = False
    open_high: bool = False
    what: str = ""  # the quantity and its unit, for the message: "a transmit power in W"

    def contains(self, value: float) -> bool:
        if isinstance(value, float) and not math.isfinite(value):
            return False
        if self.low is not None and (value <= self.low if self.open_low else value < self.low):
            return False
        return not (self.high is not None and (value >= self.high if self.open_high else value > self.high))

    def describe(self, integer: bool) -> str:
        kind = "an integer" if integer else "a finite number"
        low = "" if self.low is None else f"{'(' if self.open_low else '['}{_number(self.low)}"
        high = "" if self.high is None else f"{_number(self.high)}{')' if self.open_high else ']'}"
        if low and high:
            span = f"in {low}, {high}"
        elif low:
            span = f"{'>' if self.open_low else '>='} {_number(self.low)}"  # type: ignore[arg-type]
        elif high:
            span = f"{'<' if self.open_high else '<='} {_number(self.high)}"  # type: ignore[arg-type]
        else:
            span = ""
        return " ".join(part for part in (kind, span, f"({self.what})" if self.what else "") if part)


def _number(x: float) -> str:
    if x == SEED_MAX:
        return "2^63 - 1"
    return str(int(x)) if float(x).is_integer() else repr(x)


def at_least(low: float, what: str = "") -> Interval:
    return Interval(low=low, what=what)


def positive(what: str = "") -> Interval:
    return Interval(low=0, open_low=True, what=what)


COUNT = at_least(1, "a count")
ANY = Interval(what="finite")
DB_GAIN = Interval(-100, 100, what="dB")  # beyond +-100 dB a gain is a typo, and 10^(x/10) overflows
DB_LOSS = Interval(0, 1000, what="dB of loss")  # 1000 dB already underflows every precision
TOLERANCE = Interval(0, 1, what="a relative change")
RADIANS = Interval(0, math.pi, open_low=True, what="rad")
SCS_EPS = Interval(0, 1, open_low=True, what="SCS tolerance")
LEARNING_RATE = positive("learning rate")
STD = at_least(0, "standard deviation")
WMMSE_UPDATES = at_least(0, "WMMSE updates")
MINUTES = at_least(1, "minutes")

_MEANING, _RANGE, _PATH = "ristool.meaning", "ristool.range", "ristool.path"


def key(
    default: Any = dataclasses.MISSING,
    meaning: str = "",
    range: Interval | None = None,
    *,
    path: bool = False,
    factory: Callable[[], Any] | None = None,
) -> Any:
    """One schema field: its default (`omegaconf.MISSING` where conf/ sets it; a list or a nested schema by
    `factory`), what it means, its range (every int and float key has one) and whether it holds a path (then a
    blank value is refused)."""
    metadata = {_MEANING: meaning, _RANGE: range, _PATH: path}
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def meaning_of(f: dataclasses.Field[Any]) -> str:
    """What field `f` means ("" where it was declared without `key`)."""
    return str(f.metadata.get(_MEANING, ""))


def range_of(f: dataclasses.Field[Any]) -> Interval | None:
    """The range of field `f`, an int or float key; None for any other."""
    interval = f.metadata.get(_RANGE)
    return interval if isinstance(interval, Interval) else None


def holds_path(f: dataclasses.Field[Any]) -> bool:
    """Whether field `f` holds a path (a file or folder, or null)."""
    return bool(f.metadata.get(_PATH, False))
