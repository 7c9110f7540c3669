"""The import layering of coilbot: every module imports only its own layer and the layers below.

Bottom to top: leaf utilities (errors, files, _checks, the package root) →
layout → physics → actuation → mdp → planning / tabular / envs → deep →
control → experiments (and plots, sweep) → cli.  hardware sits beside control: it
may import layout, physics and the leaf utilities, and control may import it.
The board-file loader (boardfile) sits above hardware and actuation, whose
objects it builds; control, experiments and the CLI may import it, and
nothing below them takes the file, only the objects.

Imports are read with ``ast`` from the source files, including imports inside
functions and under ``TYPE_CHECKING``, so a lazy import cannot hide an
upward dependency.
"""

from __future__ import annotations

import ast
from pathlib import Path

import coilbot

SRC = Path(coilbot.__file__).resolve().parent

#: Layer of every top-level module or package of coilbot ("coilbot" is the package root).
LAYER_OF = {
    "coilbot": "leaf",
    "errors": "leaf",
    "files": "leaf",
    "_checks": "leaf",
    "registration": "leaf",
    "progress": "leaf",
    "runinfo": "leaf",
    "config": "leaf",
    "layout": "layout",
    "physics": "physics",
    "actuation": "actuation",
    "mdp": "mdp",
    "planning": "solvers",
    "tabular": "solvers",
    "envs": "solvers",
    "deep": "deep",
    "hardware": "hardware",
    "boardfile": "board",
    "control": "control",
    "experiments": "experiments",
    "plots": "experiments",
    "bench": "experiments",  # the benchmark suite: planners, learners, DQN checkpoints; experiments write its files
    "lab": "experiments",  # the dashboard: uses control and hardware and experiments.closed_loop's recorder
    "sweep": "experiments",  # runs CLI commands as subprocesses; the CLI hands it its click group
    "cli": "cli",
}

#: The layers each layer may import, written out in full (its own layer included).
MAY_IMPORT = {
    "leaf": {"leaf"},
    "layout": {"leaf", "layout"},
    "physics": {"leaf", "layout", "physics"},
    "actuation": {"leaf", "layout", "physics", "actuation"},
    "mdp": {"leaf", "layout", "physics", "actuation", "mdp"},
    "solvers": {"leaf", "layout", "physics", "actuation", "mdp", "solvers"},
    "deep": {"leaf", "layout", "physics", "actuation", "mdp", "solvers", "deep"},
    "hardware": {"leaf", "layout", "physics", "hardware"},
    "board": {"leaf", "layout", "physics", "actuation", "hardware", "board"},
    "control": {"leaf", "layout", "physics", "actuation", "mdp", "solvers", "deep", "hardware", "board", "control"},
    "experiments": {
        "leaf", "layout", "physics", "actuation", "mdp", "solvers", "deep", "hardware", "board", "control",
        "experiments",
    },
    "cli": {
        "leaf", "layout", "physics", "actuation", "mdp", "solvers", "deep", "hardware", "board", "control",
        "experiments", "cli",
    },
}


#: Layers bottom to top, for messages.
ORDER = [
    "leaf", "layout", "physics", "actuation", "mdp", "solvers", "deep", "hardware", "board", "control", "experiments",
    "cli",
]


def module_name(path: Path) -> str:
    """Dotted name of a source file under ``SRC`` (``coilbot.physics.table``)."""
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(["coilbot", *parts])


def coilbot_imports(source: str, module: str, *, is_package: bool = False) -> list[tuple[int, str]]:
    """``(line, imported module)`` for every import of coilbot in ``source``, at any depth."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "coilbot"]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: resolve against the importing module's package
                pkg = module.split(".") if is_package else module.split(".")[:-1]
                base = ".".join(pkg[: len(pkg) - node.level + 1] + ([base] if base else []))
            if base.split(".")[0] != "coilbot":
                continue
            if base == "coilbot":  # `from coilbot import layout` names a module; `__version__` the root
                out += [(node.lineno, f"coilbot.{a.name}" if a.name in LAYER_OF else "coilbot") for a in node.names]
            else:
                out.append((node.lineno, base))
    return out


def top_level(module: str) -> str:
    """``coilbot.physics.table`` -> ``physics``; the package root -> ``coilbot``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "coilbot"


def violations(edges) -> list[str]:
    """Messages for the ``(module, line, imported)`` edges that break :data:`MAY_IMPORT`."""
    out = []
    for module, line, imported in edges:
        here, there = LAYER_OF[top_level(module)], LAYER_OF.get(top_level(imported))
        if there is None:
            out.append(f"{module}:{line} imports {imported}, which has no layer in LAYER_OF")
        elif there not in MAY_IMPORT[here]:
            allowed = ", ".join(x for x in ORDER if x in MAY_IMPORT[here])
            out.append(
                f"{module}:{line} imports {imported}: layer {here!r} may not import layer {there!r} "
                f"(it may import {allowed}); move the code down or the caller up"
            )
    return out


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle ``[a, b, ..., a]`` of a directed graph (self-loops ignored), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if nxt == node:
                continue
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def all_edges() -> list[tuple[str, int, str]]:
    edges = []
    for path in sorted(SRC.rglob("*.py")):
        module = module_name(path)
        for line, imported in coilbot_imports(path.read_text(), module, is_package=path.name == "__init__.py"):
            edges.append((module, line, imported))
    return edges


def test_every_module_has_a_layer():
    tops = {top_level(module_name(p)) for p in SRC.rglob("*.py")}
    unknown = sorted(tops - set(LAYER_OF))
    assert not unknown, f"modules without a layer: {unknown}; add them to LAYER_OF in {Path(__file__).name}"


def test_the_table_is_one_way():
    # Apart from its own layer, no layer may import one that may import it back.
    assert set(MAY_IMPORT) == set(LAYER_OF.values()) == set(ORDER)
    assert all(layer in allowed for layer, allowed in MAY_IMPORT.items())
    assert find_cycle(MAY_IMPORT) is None


def test_every_import_respects_the_layering():
    edges = all_edges()
    assert len(edges) > 100  # the scan found the package's imports
    bad = violations(edges)
    assert not bad, "upward imports:\n" + "\n".join(bad)


def test_no_package_level_import_cycle():
    graph: dict[str, set[str]] = {}
    for module, _, imported in all_edges():
        graph.setdefault(top_level(module), set()).add(top_level(imported))
    cycle = find_cycle(graph)
    assert cycle is None, f"import cycle between packages: {' -> '.join(cycle)}"


def test_the_checks_catch_a_planted_upward_import_and_a_cycle():
    # An import hidden in a function body is found, and an upward one is reported by name and line.
    source = "import numpy\n\ndef f():\n    from coilbot.mdp.model import TabularMDP\n    return TabularMDP\n"
    found = coilbot_imports(source, "coilbot.layout")
    assert found == [(4, "coilbot.mdp.model")]
    (msg,) = violations([("coilbot.layout", line, imp) for line, imp in found])
    assert msg.startswith("coilbot.layout:4 imports coilbot.mdp.model: layer 'layout' may not import layer 'mdp'")
    # Relative imports resolve against the importing module's package.
    assert coilbot_imports("from ..mdp import builders\n", "coilbot.physics.estimate") == [(1, "coilbot.mdp")]
    assert coilbot_imports("from . import table\n", "coilbot.physics", is_package=True) == [(1, "coilbot.physics")]
    # hardware sits beside control: control may import it, not the reverse, and not deep.
    assert not violations([("coilbot.control.loop", 1, "coilbot.hardware.board")])
    assert len(violations([("coilbot.hardware.board", 1, "coilbot.control.loop")])) == 1
    assert len(violations([("coilbot.deep.dqn", 1, "coilbot.hardware.board")])) == 1
    assert find_cycle({"physics": {"actuation", "physics"}, "actuation": {"mdp"}, "mdp": {"physics"}}) == [
        "actuation", "mdp", "physics", "actuation",
    ]
    assert find_cycle({"physics": {"physics", "layout"}, "layout": set()}) is None
