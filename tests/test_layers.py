"""Imports run one way: every ristool module imports only from its own layer or the layers below it
(docs/architecture.md). Imports inside functions count as well as those at the top of a module."""

from __future__ import annotations

import ast
from pathlib import Path

import ristool

# From the bottom up; a module's layer is that of its package (or of the module itself, at the top level).
LAYERS: list[set[str]] = [
    {"errors", "io_atomic", "tables", "arrays", "timing", "intervals", "__init__"},
    {"config"},
    {"physics"},
    {"system_model"},
    {"channels", "user_slots"},
    {"beamforming"},
    {"rl"},
    {"methods"},
    {"evaluation"},
    {"figures", "claims", "benchmarks", "terminal"},
    {"jobs"},
    {"sweeps"},
    {"api", "bench", "cli"},
    {"__main__"},
]
SOURCE = Path(ristool.__file__).resolve().parent


def layer_of(unit: str) -> int:
    (index,) = [i for i, units in enumerate(LAYERS) if unit in units]
    return index


def unit_of(module: str) -> str:
    """'ristool.methods.manifold' -> 'methods'; 'ristool' -> '__init__'."""
    parts = module.split(".")
    if len(parts) == 1 or not ((SOURCE / parts[1]).is_dir() or (SOURCE / f"{parts[1]}.py").is_file()):
        return "__init__"  # the package itself, or a name defined in ristool/__init__.py
    return parts[1]


def imports(path: Path) -> list[tuple[int, str]]:
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] if node.module != "ristool" else [f"ristool.{a.name}" for a in node.names]
            found += [(node.lineno, name) for name in names if name.split(".")[0] == "ristool"]
        elif isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "ristool"]
    return found


def test_every_module_has_a_layer():
    units = {path.relative_to(SOURCE).parts[0].removesuffix(".py") for path in SOURCE.rglob("*.py")}
    assert units <= set().union(*LAYERS), units - set().union(*LAYERS)


def test_no_import_runs_up_the_layers():
    upward = []
    for path in sorted(SOURCE.rglob("*.py")):
        here = path.relative_to(SOURCE).parts[0].removesuffix(".py")
        for line, name in imports(path):
            there = unit_of(name)
            if layer_of(there) > layer_of(here):
                upward.append(f"{path.relative_to(SOURCE.parent)}:{line} ({here}) imports {name} ({there})")
    assert not upward, "\n".join(upward)


def test_only_the_command_line_the_api_and_the_sweeps_import_the_jobs():
    """jobs/ composes a config, calls the library and writes files; what computes (solving, scoring, timing a
    decision, the moving evaluation's timeline) lives below it in evaluation/, so nothing else needs a job."""
    allowed = {"jobs", "cli", "api", "sweeps", "__main__"}
    found = []
    for path in sorted(SOURCE.rglob("*.py")):
        here = path.relative_to(SOURCE).parts[0].removesuffix(".py")
        found += [
            f"{path.relative_to(SOURCE.parent)}:{line} imports {name}"
            for line, name in imports(path)
            if unit_of(name) == "jobs" and here not in allowed
        ]
    assert not found, "\n".join(found)


def test_no_import_loop_inside_a_package():
    """Within a package the imports form no cycle (methods/base.py once imported every solver, which import it)."""
    graph: dict[str, set[str]] = {}
    for path in SOURCE.rglob("*.py"):
        module = ".".join(("ristool", *path.relative_to(SOURCE).with_suffix("").parts)).removesuffix(".__init__")
        graph[module] = {name for _, name in imports(path) if name != module}
    cycles = []

    def visit(module: str, trail: list[str]) -> None:
        for name in graph.get(module, ()):
            if name in trail:
                cycles.append(" -> ".join([*trail[trail.index(name) :], name]))
            elif name.startswith(module.rsplit(".", 1)[0]) and len(trail) < 12:
                visit(name, [*trail, name])

    for module in sorted(graph):
        if module.count(".") >= 2:  # a module inside a package
            visit(module, [module])
    assert not cycles, "\n".join(sorted(set(cycles)))


def test_the_method_table_names_a_solver_in_methods_for_every_method_and_the_help_lists_them():
    from typer.testing import CliRunner

    from ristool.cli import app
    from ristool.config.schema import METHODS
    from ristool.methods import get_method

    shown = CliRunner().invoke(app, ["evaluate", "--help"], terminal_width=200).output
    lines = [" ".join(line.split()) for line in shown.splitlines()]
    for name, method in METHODS.items():
        solver = get_method(name)
        assert callable(solver) and solver.__module__.startswith("ristool.methods."), name
        assert f"{name} {method.help}" in lines, name
    assert f"method={'|'.join(METHODS)}" in " ".join(lines)
