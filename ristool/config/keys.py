"""How the config declares its parts: a method (`Method`, a row of the method table) and a key:
`key(default, meaning, range)`, a dataclass field whose metadata holds the key's
meaning and, for an int or float key, its range (an `Interval`); and the ranges the schemas share.

Each field of `schema.py` is one such line, so that a key's default, range and meaning stand together and are
declared once. OmegaConf and Hydra ignore field metadata: a composed config is the same as with plain defaults.
`ranges.check_ranges` refuses a value outside its key's range (a float must also be finite: `nan`, `inf` and
`1e400` are refused by every float key; a key whose default is null takes null as well) and
`python -m ristool.config.docs` writes the table of docs/keys.md from the same metadata (`ranges.markdown_table`).

This module sits below `schema` in the import order: it imports nothing from ristool.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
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


@dataclass(frozen=True)
class Method:
    """One `method=NAME`: its schema, its solver and what the help and the figures say of it.

    schema: a dataclass whose fields are declared with `key` (a `name` field with the method's name as its
    default first), so that its options are typed, ranged and explained like ristool's own.
    solver: the import path of `solve(cfg, channels, generator) -> Solution` ("package.module.function"), imported
    only when the method runs (`methods.base.get_method`), so that naming the solvers imports nothing.
    warm_start: whether the solver also takes `start=` (a previous decision, a `Solution`) to start from, which a
    moving evaluation with `motion.warm_start` passes.
    A package adds a method by declaring one of these as an entry point of the group `ristool.methods`
    (`config.plugins`)."""

    schema: type
    solver: str
    help: str
    label: str  # in the figures' legends
    warm_start: bool = False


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


def hint_types(hint: Any) -> set[Any]:
    """The types a field's hint allows: {int, NoneType} for `int | None`, {float} for `float`."""
    return set(typing.get_args(hint)) if typing.get_origin(hint) in (typing.Union, types.UnionType) else {hint}


def numeric_fields(schema: type) -> dict[str, bool]:
    """{name: is_integer} of `schema`'s int and float fields (optional ones included), in field order."""
    hints = typing.get_type_hints(schema)
    found = {}
    for f in dataclasses.fields(schema):
        args = hint_types(hints[f.name])
        if bool not in args and (int in args or float in args):
            found[f.name] = float not in args
    return found


def undeclared(schema: type) -> list[str]:
    """What the fields of `schema` fail to declare: every key a meaning, every int and float key a range (and no
    other key one). Empty for every schema of `all_schemas()` (a test checks it)."""
    numeric = numeric_fields(schema)
    problems = []
    for f in dataclasses.fields(schema):
        where = f"{schema.__name__}.{f.name}"
        if not meaning_of(f).strip():
            problems.append(f"{where}: no meaning")
        if f.name in numeric and range_of(f) is None:
            problems.append(f"{where}: an int or float key without a range")
        if f.name not in numeric and range_of(f) is not None:
            problems.append(f"{where}: a range on a key that is neither int nor float")
    return problems
