"""The scene model's modules import one another in one direction: no circle (cue, gesture and scenario had one).

Why a test: a circle forces imports inside functions and makes a module's meaning depend on who imported first;
the composition (timeline -> cue -> scenario -> the placing and posing modules) keeps the data apart from the
code that draws it.
"""

from __future__ import annotations

import ast
from graphlib import CycleError, TopologicalSorter
from pathlib import Path

import deixis_robot_sim

PACKAGE = Path(deixis_robot_sim.__file__).parent


def local_imports(path: Path) -> set[str]:
    """The package's own modules that `path` imports, at its top level or inside functions."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level == 1:
                out |= {node.module} if node.module else {a.name for a in node.names}
            elif node.module and node.module.startswith("deixis_robot_sim."):
                out.add(node.module.split(".")[1])
    return out


def test_no_module_of_robot_sim_imports_itself_round_a_circle():
    graph = {p.stem: local_imports(p) for p in PACKAGE.glob("*.py")}
    try:
        order = list(TopologicalSorter(graph).static_order())
    except CycleError as e:
        raise AssertionError(f"an import circle: {e.args[1]}") from None
    assert order.index("timeline") < order.index("cue") < order.index("scenario") < order.index("layout")
    assert "scenario" not in graph["cue"] and "gesture" not in graph["cue"] and "cue" not in graph["gesture"]
