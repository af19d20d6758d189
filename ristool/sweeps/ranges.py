"""Sweep values on the command line: `a:b` (inclusive, step 1), `a:b:step` and `x,y,z`, mixed freely.

    expand_values("distance", "1:4")      -> ["1", "2", "3", "4"]
    expand_values("pt", "5,20,30")        -> ["5", "20", "30"]
    expand_values("distance", "0:1:0.25") -> ["0", "0.25", "0.5", "0.75", "1"]
    expand_values("seed", "0:2,10")       -> ["0", "1", "2", "10"]

Commas inside brackets or quotes do not split (`method.hidden=[128,128]` is one value). An item holding ':' is
a range unless the key holds a path (declared so in the schemas, `config.ranges.path_keys`: `output_dir`,
`channel_file` or its former name `channels`, `method.checkpoint`); an empty or malformed range is a
`RistoolError` naming the key.
"""

from __future__ import annotations

import math
import re
from decimal import Decimal, InvalidOperation

from ristool.config.compose import current_name
from ristool.config.ranges import path_keys
from ristool.errors import RistoolError

_PATHS = path_keys()
PATH_KEYS = tuple(key for key in _PATHS if "." not in key)  # top-level keys holding a path, by their names now
_NESTED_PATHS = tuple(dict.fromkeys(key.rpartition(".")[2] for key in _PATHS if "." in key))  # checkpoint
MAX_VALUES = 100_000  # a range longer than this is surely a typo (0:1e9)
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_RANGE = re.compile(rf"^\s*({_NUMBER})\s*:\s*({_NUMBER})\s*(?::\s*({_NUMBER})\s*)?$")


def split_items(text: str) -> list[str]:
    """Split `text` on the commas that are outside brackets and quotes."""
    items: list[str] = []
    current: list[str] = []
    depth, quote = 0, ""
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "[{(":
            depth += 1
        elif ch in "]})":
            depth -= 1
        elif ch == "," and depth == 0:
            items.append("".join(current))
            current = []
            continue
        current.append(ch)
    items.append("".join(current))
    return items


def _is_path_key(key: str) -> bool:
    """Whether `key` holds a path: a top-level path key under its name now or a former one, or any key that ends
    in a group's path key (`method.checkpoint`)."""
    return current_name(key) in PATH_KEYS or key.endswith(_NESTED_PATHS)


def _format(value: Decimal) -> str:
    """A range point as the shortest text: 3, 2.5, 0.25 (never 0.30000000000000004)."""
    if value == value.to_integral_value():
        return str(int(value))
    return format(value.normalize(), "f")


def expand_range(key: str, item: str) -> list[str]:
    """`a:b` or `a:b:step`, inclusive of b when the steps land on it."""
    match = _RANGE.match(item)
    if not match:
        raise RistoolError(f"{key}={item}: malformed range; expected a:b or a:b:step with numbers, e.g. {key}=1:20")
    try:
        start, stop = Decimal(match.group(1)), Decimal(match.group(2))
        step = Decimal(match.group(3)) if match.group(3) is not None else Decimal(1)
    except InvalidOperation:
        raise RistoolError(f"{key}={item}: malformed range; expected numbers") from None
    if not all(math.isfinite(float(x)) for x in (start, stop, step)):
        raise RistoolError(f"{key}={item}: malformed range; expected finite numbers")
    if step <= 0:
        raise RistoolError(f"{key}={item}: the step must be positive, got {_format(step)}")
    if stop < start:
        raise RistoolError(
            f"{key}={item}: empty range ({_format(start)} > {_format(stop)}); write it as a:b with a <= b"
        )
    count = int((stop - start) / step) + 1
    if count > MAX_VALUES:
        raise RistoolError(f"{key}={item}: {count} values, more than the {MAX_VALUES} a sweep allows")
    return [_format(start + i * step) for i in range(count)]


def expand_values(key: str, text: str) -> list[str]:
    """Every value `key=text` stands for, in order, duplicates dropped."""
    if _is_path_key(key):
        items = split_items(text)
    else:
        items = []
        for item in split_items(text):
            items += expand_range(key, item) if ":" in item and not _quoted(item) else [item]
    if any(item.strip() == "" for item in items):
        raise RistoolError(f"{key}={text}: an empty value in the list; expected e.g. {key}=a,b,c")
    return list(dict.fromkeys(item.strip() for item in items))


def _quoted(item: str) -> bool:
    item = item.strip()
    return len(item) >= 2 and item[0] == item[-1] and item[0] in "'\""
