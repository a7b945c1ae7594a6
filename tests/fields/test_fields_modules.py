"""The fields package's modules import one another in one direction: no circle, and the layers in order.

Why a test: the noise methods and the step's loader once formed one (noise <-> noise_spectral, noise -> the
step's private loader); a circle forces imports inside functions and makes a module's meaning depend on who
imported first. Every module of deixis_fields is a node (a package's node is its `__init__`); an import counts
at run time, at a module's top level or inside a function (not under `if TYPE_CHECKING:`, which imports
nothing). The layers: spec (data) -> noise -> builder -> simulator -> the runs (trial) -> the service on top.
"""

from __future__ import annotations

import ast
from graphlib import CycleError, TopologicalSorter
from pathlib import Path

import deixis_fields

PACKAGE = Path(deixis_fields.__file__).parent


def _name(path: Path) -> str:
    """A module's dotted name inside deixis_fields ("" for the package itself, "spec" for spec/__init__)."""
    parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _exists(name: str) -> bool:
    base = PACKAGE.joinpath(*name.split(".")) if name else PACKAGE
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def _typing_only(tree: ast.AST) -> set[int]:
    """The ids of the imports under `if TYPE_CHECKING:`: names for annotations, no import at run time."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            out |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    return out


def _targets(path: Path, node: ast.ImportFrom) -> set[str]:
    """The package's own modules an `import from` loads (the module, or each name that is a submodule)."""
    if node.level:
        here = _name(path).split(".") if _name(path) else []
        if path.name != "__init__.py":
            here = here[:-1]
        base = here[: len(here) - node.level + 1]
        module = ".".join([*base, *(node.module.split(".") if node.module else [])])
    elif node.module and (node.module == "deixis_fields" or node.module.startswith("deixis_fields.")):
        module = node.module.removeprefix("deixis_fields").lstrip(".")
    else:
        return set()
    subs = {f"{module}.{a.name}".lstrip(".") for a in node.names if _exists(f"{module}.{a.name}".lstrip("."))}
    return subs or {module}


def graph() -> dict[str, set[str]]:
    """Module -> the package's modules it imports at run time."""
    out: dict[str, set[str]] = {}
    for path in PACKAGE.rglob("*.py"):
        me, tree = _name(path), ast.parse(path.read_text())
        skip = _typing_only(tree)
        deps = out.setdefault(me, set())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and id(node) not in skip:
                deps |= _targets(path, node) - {me}
    return out


def _reach(g: dict[str, set[str]], start: str) -> set[str]:
    """Every module `start` imports, directly or through others."""
    seen, todo = set(), [start]
    while todo:
        for d in g.get(todo.pop(), set()):
            if d not in seen:
                seen.add(d)
                todo.append(d)
    return seen


LAYERS = ("spec", "noise", "builder", "simulator", "trial", "service")


def _layer(module: str) -> str:
    return module.split(".")[0]


def test_no_module_of_fields_imports_itself_round_a_circle():
    g = {k: v - {""} for k, v in graph().items() if k}  # the package's __init__ imports its layers: not a layer
    try:
        list(TopologicalSorter(g).static_order())
    except CycleError as e:
        raise AssertionError(f"an import circle: {e.args[1]}") from None


def test_each_layer_imports_only_the_layers_below_it():
    g = {k: v - {""} for k, v in graph().items() if k}
    for module in g:
        if _layer(module) not in LAYERS:
            continue
        above = set(LAYERS[LAYERS.index(_layer(module)) + 1:])
        wrong = sorted(d for d in _reach(g, module) if _layer(d) in above)
        assert not wrong, f"{module} imports {wrong}, a layer above its own"
