"""Methods from other packages: an installed distribution that declares an entry point in the group
`ristool.methods` names a method, `NAME = "package.module:OBJECT"`, OBJECT a `config.keys.Method` (its schema, its
solver's import path, its help line and figure label). It then works wherever a built-in method does:
`method=NAME` and `method.KEY=VALUE` overrides with the same checks and errors, evaluate, sweeps on every launcher
(each job's process finds the same entry points), `ristool --help`, the figures' legends.

Only entry points of installed packages are loaded; nothing is instantiated from a config string. A plugin that
fails to import, or whose method is not a valid one (the name taken or not an option name; a schema that is not a
dataclass with its `name` first, defaulting to NAME, every field declared with `key`, a meaning for each and a
range for each number, and that OmegaConf takes as a structured config), is left out with a one-line reason naming
its package (`Plugins.errors`, which the CLI prints); the built-in methods keep working.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from importlib.metadata import EntryPoint, entry_points

from ristool.config.keys import Method, undeclared

GROUP = "ristool.methods"
_OPTION = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


@dataclass
class Plugins:
    methods: dict[str, Method] = field(default_factory=dict)
    errors: list[str] = field(default_factory=list)  # one line per plugin left out


def _where(point: EntryPoint) -> str:
    dist = point.dist.name if point.dist is not None else "an unknown package"
    return f"plugin {point.name!r} of {dist} ({GROUP}: {point.value})"


def check_method(name: str, method: object, taken: set[str]) -> str | None:
    """Why `method` cannot be `method=name` (None: it can)."""
    if not isinstance(method, Method):
        return f"expected a ristool.config.keys.Method, got {type(method).__name__}"
    if name in taken:
        return f"method={name} exists already"
    if not _OPTION.fullmatch(name):
        return "a method name is a letter, then letters, digits and underscores"
    schema = method.schema
    if not (isinstance(schema, type) and dataclasses.is_dataclass(schema)):
        return f"its schema {schema!r} is not a dataclass"
    first = dataclasses.fields(schema)[0] if dataclasses.fields(schema) else None
    if first is None or first.name != "name" or first.default != name:
        return f"its schema {schema.__name__} must start with a field `name` whose default is {name!r}"
    if not isinstance(method.solver, str) or "." not in method.solver:
        return f"its solver must be an import path 'package.module.function', got {method.solver!r}"
    problems = undeclared(schema)
    if problems:
        return f"its schema {problems[0]}"
    from omegaconf import OmegaConf

    try:
        OmegaConf.structured(schema)
    except Exception as error:  # the structured-config check: unsupported field types, bad defaults
        return f"its schema is not a valid structured config ({type(error).__name__}: {' '.join(str(error).split())})"
    return None


def plugin_methods(builtin: dict[str, Method]) -> Plugins:
    """The valid methods of every installed `ristool.methods` entry point, and a reason for each one left out."""
    found = Plugins()
    for point in sorted(entry_points(group=GROUP), key=lambda p: p.name):
        try:
            method = point.load()
        except Exception as error:  # a plugin's import error must not stop ristool
            found.errors.append(f"{_where(point)}: failed to import ({type(error).__name__}: {error})")
            continue
        reason = check_method(point.name, method, set(builtin) | set(found.methods))
        if reason is None:
            found.methods[point.name] = method
        else:
            found.errors.append(f"{_where(point)}: left out, {reason}")
    return found
