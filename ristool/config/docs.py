"""The lists that the documents hold, read from the code: the methods (name, help line, figure label, from the
method table), the config groups and their options (the files of `conf/`), the channel models and their keys
(`GROUP_OPTION_SCHEMAS`), the launchers and their settings (`LAUNCHER_SCHEMAS`), the schemas' ConfigStore bases
and docs/keys.md's table of every key (`ranges.markdown_table`).

Each list is a generated block of its document, `<!-- begin generated: config/NAME -->` ... `<!-- end generated:
config/NAME -->` (`tables.fill_text`): on lines of their own around a table, or inline around a list in a
sentence or a table cell. `python -m ristool.config.docs` rewrites every such block of README.md and docs/*.md in place, so
that a new method, channel model, launcher or group option needs no edit of the documents, only this command;
`tests/test_docs.py` fails, naming the document, while one of them differs from what the code gives.

The documents describe ristool itself: its own methods (`BUILTIN_METHODS`), not those of a plugin that happens to
be installed where the command runs.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable
from dataclasses import fields
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from ristool.config import schema as s
from ristool.config.compose import config_dir, group_options
from ristool.config.ranges import markdown_table
from ristool.errors import RistoolError
from ristool.io_atomic import atomic_write_text
from ristool.tables import block_names, fill_text, marker

FAMILY = "config"
ROOT = Path(__file__).resolve().parents[2]


def documents(root: Path = ROOT) -> list[str]:
    """The documents whose `config/` blocks this module writes: README.md and every docs/*.md under `root` (the
    repository's root), relative to it."""
    return ["README.md", *sorted(path.relative_to(root).as_posix() for path in (root / "docs").glob("*.md"))]


def _names(names: list[str] | tuple[str, ...]) -> str:
    """`a`, `b`, `c`: each name in backticks, comma-separated."""
    return ", ".join(f"`{name}`" for name in names)


def _row(*cells: str) -> str:
    """A markdown table row of `cells` (a `|` in a cell escaped)."""
    return "| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |"


def _sentence(doc: str | None) -> str:
    """A schema's docstring as a table cell: its first paragraph on one line, without the final full stop, its
    first letter in lower case unless the first word is an acronym ("SLURM")."""
    text = " ".join((doc or "").split("\n\n")[0].split()).removesuffix(".")
    return text[:1].lower() + text[1:] if text[1:2].islower() else text


def method_names() -> str:
    """ristool's methods, in the method table's order (the figures' order): "`zf`, `random`, ..."."""
    return _names(list(s.BUILTIN_METHODS))


def learner_names() -> str:
    """The methods that learn (`ristool train` trains them; es from rewards, unfolded from the gradient), in order."""
    return _names([name for name in s.LEARNERS if name in s.BUILTIN_METHODS])


def methods_table() -> str:
    """One row per method: `method=NAME`, its help line (as `ristool evaluate --help` shows it), its label in the
    figures, and whether `ristool train` trains it."""
    lines = [_row("`method=`", "what it does", "in the figures", "trained by `ristool train`"), _row(*["---"] * 4)]
    for name, method in s.BUILTIN_METHODS.items():
        lines.append(_row(f"`{name}`", method.help, method.label, "yes" if name in s.LEARNERS else ""))
    return "\n".join(lines) + "\n"


def method_modules() -> str:
    """The module of `methods/` that solves each method, the methods one module serves together:
    "`zf` (`zf.py`), ..., `ddpg` and `ddpg_hybrid` (`ddpg.py`), ..."."""
    modules: dict[str, list[str]] = {}
    for name, method in s.BUILTIN_METHODS.items():
        modules.setdefault(method.solver.rsplit(".", 2)[-2], []).append(f"`{name}`")
    return ", ".join(f"{' and '.join(names)} (`{module}.py`)" for module, names in modules.items())


def default_options() -> dict[str, str]:
    """Each group's default option, as conf/config.yaml's defaults list names it: {"system": "fig2", ...}."""
    root = OmegaConf.load(config_dir() / "config.yaml")
    declared = OmegaConf.to_container(root.get("defaults", [])) if isinstance(root, DictConfig) else []
    assert isinstance(declared, list)
    return {group: option for entry in declared if isinstance(entry, dict) for group, option in entry.items()}


def _ordered_options(group: str) -> list[str]:
    """`group`'s options in conf/ (plugins' methods left out): the default first, then in the order of the group's
    schema table (the method table for `method`), then the presets without a schema of their own by name."""
    options = [o for o in group_options()[group] if group != "method" or o in s.BUILTIN_METHODS]
    table = list(s.BUILTIN_METHODS) if group == "method" else list(s.GROUP_OPTION_SCHEMAS.get(group, {}))
    default = default_options().get(group)
    rank = {name: i for i, name in enumerate([default, *table])}
    return sorted(options, key=lambda option: (rank.get(option, len(rank)), option))


def group_option_names(group: str) -> str:
    """`group`'s options, the default marked: "`fig2` (default), `fig3`"."""
    default = default_options().get(group)
    return ", ".join(f"`{o}`" + (" (default)" if o == default else "") for o in _ordered_options(group))


def channel_keys() -> str:
    """Each channel model's keys beyond its name, by model: "`channel.k_factor_db` (los); `channel.rays`, ...
    (multiray)"; a model without keys is left out."""
    parts = []
    for option, schema in s.GROUP_OPTION_SCHEMAS["channel"].items():
        keys = [f"`channel.{f.name}`" for f in fields(schema) if f.name != "name"]
        if keys:
            parts.append(f"{', '.join(keys)} ({option})")
    return "; ".join(parts)


def bases() -> str:
    """The ConfigStore bases a preset of its own starts from, one per schema, named after its first option (as
    `compose.group_bases` stores them): the methods' bases, then the channel models'."""
    groups = []
    for group in sorted(s.GROUP_OPTION_SCHEMAS, key=lambda group: group != "method"):
        schemas = s.GROUP_OPTION_SCHEMAS[group]
        first: dict[type, str] = {}
        for option, schema in schemas.items():
            if group != "method" or option in s.BUILTIN_METHODS:
                first.setdefault(schema, option)
        groups.append(_names([f"base_{option}" for option in first.values()]))
    return " and ".join(groups)


def launcher_names() -> str:
    """The launchers, in the launcher table's order: "`basic`, `joblib`, ..."."""
    return _names(list(s.LAUNCHER_SCHEMAS))


def launchers_table() -> str:
    """One row per launcher, the default first: `launcher=NAME`, how it runs the jobs (its schema's docstring) and
    its settings (the schema's keys beyond its name; docs/keys.md gives their defaults and meanings)."""
    order = sorted(s.LAUNCHER_SCHEMAS, key=lambda name: name != s.DEFAULT_LAUNCHER)
    lines = [_row("`launcher=`", "runs the jobs", "settings (`launcher.KEY=VALUE`)"), _row("---", "---", "---")]
    for name in order:
        schema = s.LAUNCHER_SCHEMAS[name]
        settings = [f.name for f in fields(schema) if f.name != "name"]
        default = " (default)" if name == s.DEFAULT_LAUNCHER else ""
        lines.append(_row(f"`{name}`{default}", _sentence(schema.__doc__), _names(settings) or "none"))
    return "\n".join(lines) + "\n"


def keys_table() -> str:
    """docs/keys.md's table of every key (`ranges.markdown_table`)."""
    return markdown_table() + "\n"


def blocks() -> dict[str, Callable[[], str]]:
    """Each block's name (without `config/`) and the function that writes its text; a group option list per
    config group of `conf/` (`options/GROUP`), so that a new group's row cannot be forgotten."""
    table: dict[str, Callable[[], str]] = {
        "methods": methods_table,
        "method-names": method_names,
        "method-modules": method_modules,
        "learners": learner_names,
        "channel-keys": channel_keys,
        "bases": bases,
        "launchers": launchers_table,
        "launcher-names": launcher_names,
        "keys": keys_table,
    }
    for group in group_options():
        table[f"options/{group}"] = lambda group=group: group_option_names(group)  # type: ignore[misc]
    return table


def generated(text: str, where: str) -> str:
    """`text` (the document `where`) with each of its `config/` blocks holding what the code gives now. A block
    this module does not write is a `RistoolError` naming `where` and the block."""
    writers = blocks()
    for name in block_names(text, FAMILY, where):
        if name not in writers:
            raise RistoolError(f"{where}: no list {FAMILY}/{name} to generate (known: {', '.join(writers)})")
        begin = marker(f"{FAMILY}/{name}")[0]
        if re.search(rf"^[ \t]*{re.escape(begin)}[^\n]", text, re.MULTILINE):
            raise RistoolError(
                f"{where}: the inline block {FAMILY}/{name} starts its line, where markdown reads the whole line as "
                "HTML; put a word before it, or end the line after its begin marker"
            )
        text = fill_text(text, f"{FAMILY}/{name}", writers[name]())
    return text


def stale(root: Path = ROOT) -> list[str]:
    """The documents under `root` (`documents`) whose blocks differ from what the code gives, and the blocks no
    document holds ("nowhere: NAME"), one line each; empty when every list is up to date."""
    found, used = [], set()
    for document in documents(root):
        text = (root / document).read_text()
        used |= set(block_names(text, FAMILY, document))
        if generated(text, document) != text:
            found.append(document)
    return found + [f"nowhere: {FAMILY}/{name}" for name in blocks() if name not in used]


def write(root: Path = ROOT) -> list[str]:
    """Rewrite the blocks of every document under `root` (`documents`; atomically, only those that change).
    Returns the documents rewritten."""
    texts = {document: (root / document).read_text() for document in documents(root)}
    new = {document: generated(text, document) for document, text in texts.items()}  # every check before a write
    changed = [document for document in texts if new[document] != texts[document]]
    for document in changed:
        atomic_write_text(root / document, new[document])
    return changed


def main() -> int:
    """`python -m ristool.config.docs`: rewrite the documents' lists; prints those rewritten, and any list that no
    document holds yet (a new config group: its row goes into README.md's table of groups). Returns the exit
    code: 0; 1 while a list has no place; 2, with one line, for a malformed or unknown block."""
    try:
        changed = write()
        nowhere = [line for line in stale() if line.startswith("nowhere: ")]
    except RistoolError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print("\n".join(f"rewrote {document}" for document in changed) or "every list is up to date")
    for line in nowhere:
        name = line.removeprefix("nowhere: ")
        print(f"no document holds {name}: add '{marker(name)[0]}{marker(name)[1]}' where it belongs", file=sys.stderr)
    return 1 if nowhere else 0


if __name__ == "__main__":
    sys.exit(main())
