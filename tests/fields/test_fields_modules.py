"""The fields package's modules import one another in one direction: no circle.

Why a test: the noise methods and the engine's loader once formed one (noise <-> noise_spectral, noise -> the
step's private loader); a circle forces imports inside functions and makes a module's meaning depend on who
imported first. Every module and subpackage of deixis_fields is a node; an import of a subpackage's module counts
as an import of that subpackage, so the layers (spec, noise, build, simulator, the runs, the service) stay in order.
"""

from __future__ import annotations

import ast
from graphlib import CycleError, TopologicalSorter
from pathlib import Path

import deixis_fields

PACKAGE = Path(deixis_fields.__file__).parent


def _node(path: Path) -> str:
    """A module's node: its subpackage (noise, spec, ...) or, at the top level, its own name."""
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _target(path: Path, node: ast.ImportFrom) -> list[str]:
    """The package's own nodes an `import from` names (relative, or absolute `deixis_fields.`)."""
    if node.level:
        base = path.relative_to(PACKAGE).parent.parts[: len(path.relative_to(PACKAGE).parent.parts) - node.level + 1]
        parts = [*base, *(node.module.split(".") if node.module else [])]
        if not parts:  # `from . import x` at the top level: x is a module or subpackage
            return [a.name for a in node.names]
        return [parts[0]]
    if node.module and node.module.startswith("deixis_fields."):
        return [node.module.split(".")[1]]
    if node.module == "deixis_fields":
        return [a.name for a in node.names]
    return []


def _typing_only(tree: ast.AST) -> set[int]:
    """The ids of the imports under `if TYPE_CHECKING:`: names for annotations, no import at run time."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            out |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    return out


def graph() -> dict[str, set[str]]:
    """Node -> the nodes it imports at run time (at its top level or inside functions)."""
    out: dict[str, set[str]] = {}
    for path in PACKAGE.rglob("*.py"):
        me = _node(path)
        deps = out.setdefault(me, set())
        tree = ast.parse(path.read_text())
        skip = _typing_only(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and id(node) not in skip:
                deps |= {t for t in _target(path, node) if t != me and t != "__init__"}
    return out


def test_no_module_of_fields_imports_itself_round_a_circle():
    g = graph()
    try:
        order = list(TopologicalSorter(g).static_order())
    except CycleError as e:
        raise AssertionError(f"an import circle: {e.args[1]}") from None
    assert order.index("noise") < order.index("engine")
