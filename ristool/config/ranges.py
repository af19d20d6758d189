"""Every key's range and meaning, read from the schemas, where each field declares them (`schema.py`, `keys.key`).

`check_ranges(obj, prefix)` walks a config's dataclasses and refuses the first value outside its range with a
one-line `RistoolError` naming the key. A field is checked wherever its schema appears (`system.hop` and the
top-level `hop` each against their own range). A float must also be finite: `nan`, `inf` and `1e400` are refused
by every float key. Optional keys take null as well as their range. A key that holds a path (`key(path=True)`)
takes a path or null, never a blank value.

Every int and float field of every schema has a range, and every field a meaning (a test walks the schemas to
keep it so); `markdown_table` is the table that docs/keys.md holds (`python -m ristool.config.docs` writes it
there). Checks that join several keys (`method.buffer_size >= method.batch_size`, `hop <= scenario.max_ris`,
`scenario.user_hops`) stay in `compose.check_values`.
"""

from __future__ import annotations

import typing
from dataclasses import MISSING, Field, fields, is_dataclass
from enum import Enum
from typing import Any

from ristool.config import schema as s
from ristool.config.keys import hint_types, holds_path, meaning_of, numeric_fields, range_of
from ristool.errors import RistoolError


def _enum(schema: type, name: str) -> type[Enum] | None:
    """The Enum a field of `schema` takes, if it takes one."""
    for arg in hint_types(typing.get_type_hints(schema)[name]):
        if isinstance(arg, type) and issubclass(arg, Enum):
            return arg
    return None


def _nested(schema: type, prefix: str = "") -> dict[type, str]:
    """Each dataclass schema reachable from `schema` through its fields, with the key prefix a user types."""
    found = {schema: prefix}
    for name, hint in typing.get_type_hints(schema).items():
        if is_dataclass(hint):
            found.update(_nested(hint, f"{prefix}{name}."))  # type: ignore[arg-type]
    return found


def all_schemas() -> list[type]:
    """Every schema of the config and the sweep launchers."""
    return list(_prefixes())


def check_ranges(obj: Any, prefix: str = "") -> None:
    """Refuse the first int or float value of `obj` (a config dataclass, walked recursively) outside its range,
    and a blank value of a key that holds a path."""
    integer = numeric_fields(type(obj))
    for f in fields(obj):
        value = getattr(obj, f.name)
        key = f"{prefix}{f.name}"
        interval = range_of(f)
        if is_dataclass(value):
            check_ranges(value, f"{key}.")
        elif interval is not None and value is not None:
            if isinstance(value, bool) or not interval.contains(value):
                raise RistoolError(f"{key}: expected {interval.describe(integer[f.name])}, got {value!r}")
        elif holds_path(f) and value is not None and not str(value).strip():
            raise RistoolError(f"{key}: expected a path or null, got {value!r}")


def _prefixes() -> dict[type, str]:
    """Where each schema sits in the config, as the key prefix a user types: the root's nested schemas
    (`system.atmosphere.`), then each group option's (`method.(ddpg, ddpg_hybrid) `) and each launcher's."""
    where = _nested(s.RootConfig)
    for group, options in s.GROUP_OPTION_SCHEMAS.items():
        for schema in dict.fromkeys(options.values()):  # one schema may serve several options (ddpg, ddpg_hybrid)
            names = ", ".join(name for name, other in options.items() if other is schema)
            where[schema] = f"{group}.({names}) "
    where.update({schema: f"launcher.({name}) " for name, schema in s.LAUNCHER_SCHEMAS.items()})
    return where


def path_keys() -> list[str]:
    """Every key of the config that holds a path, as a user types it: `output_dir`, `channel_file`,
    `method.checkpoint` (a group option's key without its option)."""
    found = []
    for schema, prefix in _prefixes().items():
        if not prefix.startswith("launcher."):
            found += [prefix.partition("(")[0] + f.name for f in fields(schema) if holds_path(f)]
    return list(dict.fromkeys(found))


def _default(schema: type, f: Field[Any]) -> str:
    """A field's default as docs/keys.md writes it: as in the YAML (`null`, `true`, an enum's value; `???` where
    conf/ sets it), blank for a nested schema or a group's option (`channel`, `method`)."""
    value = f.default if f.default_factory is MISSING else f.default_factory()
    if is_dataclass(value) or typing.get_type_hints(schema)[f.name] is Any:
        return ""
    if value is None:
        return "`null`"
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, Enum):
        value = value.value
    if isinstance(value, float) and len(repr(value)) > 10 and float(f"{value:g}") == value:
        return f"`{value:g}`"
    return f"`{value}`"


def _range(schema: type, f: Field[Any]) -> str:
    """A field's range as docs/keys.md writes it: the interval of a numeric key, the options of an enum."""
    interval = range_of(f)
    if interval is not None:
        return interval.describe(numeric_fields(schema)[f.name])
    options = _enum(schema, f.name)
    return "one of " + ", ".join(member.value for member in options) if options else ""


def markdown_table() -> str:
    """The table of docs/keys.md: every key of every schema, in field order, with its default, range and meaning."""
    lines = ["| key | default | range | meaning |", "| --- | --- | --- | --- |"]
    prefixes = _prefixes()
    for schema in all_schemas():
        prefix = prefixes[schema]
        group, _, option = prefix.partition("(")
        for f in fields(schema):
            key = f"`{group}{f.name}`" + (f" ({option.split(')')[0]})" if option else "")
            cells = (key, _default(schema, f), _range(schema, f), meaning_of(f))
            lines.append("| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |")
    return "\n".join(lines)
