"""The model file: elements, parameters, couplings and input channels declared as data (TOML or JSON).

A model file names its scalars once under `[params]` (with per-variant overrides, e.g. IOWA's ages) and every
element, coupling and input refers to them by name or by a small arithmetic expression ("-c_ar_gi",
"2*pi/3"). That is what makes `params set NAME VALUE` a live change: the engine re-resolves the numbers and
recompiles its coefficient arrays, keeping its state. Every key is checked, so a typo is an error that names
the key, never a silently ignored setting.
"""

from __future__ import annotations

import ast
import copy
import json
import math
import operator
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

MODELS_DIR = Path(__file__).parent / "models"

ELEMENT_KEYS = {"kind": True, "tau": True, "h": True, "beta": True, "noise": False, "noise_sigma": False}
COUPLING_KEYS = {
    "kernel": {"c_exc", "sigma_exc", "c_inh", "sigma_inh", "c_glob", "mask_sigma", "support"},
    "sum": {"weight"},
    "pattern": {"offset", "amplitude", "sigma", "position"},
    "scalar": {"weight"},
}
INPUT_KEYS = {
    "box": {"c_smooth", "sigma_smooth", "support"},
    "gauss": {"sigma", "amplitude"},
    "level": set(),
}
_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
        ast.Pow: operator.pow, ast.USub: operator.neg, ast.UAdd: operator.pos}


class SpecError(ValueError):
    """A model or protocol file that does not fit; the message names the file and the offending key."""


def evaluate(value: Any, params: dict[str, float], where: str) -> float:
    """A number, or an expression of numbers, `pi` and parameter names, evaluated without eval()."""
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise SpecError(f"{where}: expected a number or an expression, got {value!r}")
    if not isinstance(value, str):
        return float(value)

    def walk(node: ast.AST) -> float:
        if isinstance(node, ast.Expression):
            return walk(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
            return float(node.value)
        if isinstance(node, ast.Name):
            if node.id == "pi":
                return math.pi
            if node.id not in params:
                raise SpecError(f"{where}: unknown parameter {node.id!r}")
            return float(params[node.id])
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](walk(node.left), walk(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](walk(node.operand))
        raise SpecError(f"{where}: unsupported expression {value!r}")

    try:
        tree = ast.parse(value, mode="eval")
    except SyntaxError as exc:
        raise SpecError(f"{where}: cannot parse {value!r}") from exc
    return walk(tree)


def check_keys(table: Any, allowed: set[str], required: set[str], where: str) -> None:
    """Reject a table that is not a table, has an unknown key or lacks a required one."""
    if not isinstance(table, dict):
        raise SpecError(f"{where}: expected a table, got {type(table).__name__}")
    for key in table:
        if key not in allowed:
            raise SpecError(f"{where}: unknown key {key!r} (allowed: {', '.join(sorted(allowed))})")
    for key in required:
        if key not in table:
            raise SpecError(f"{where}: missing key {key!r}")


def read_table(path: str | Path) -> dict[str, Any]:
    """Read a TOML or JSON file into a dict (by suffix)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise SpecError(f"{path}: cannot read ({exc.strerror})") from exc
    try:
        return json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise SpecError(f"{path}: not valid {path.suffix[1:]}: {exc}") from exc


def write_table(data: dict[str, Any], path: str | Path) -> None:
    """Write a dict as TOML or JSON (by suffix)."""
    path = Path(path)
    path.write_text(json.dumps(data, indent=2) + "\n" if path.suffix == ".json" else tomli_w.dumps(data))


@dataclass
class ModelSpec:
    """A validated model file. `data` is the file's content; numbers are resolved on demand."""

    data: dict[str, Any]
    source: str = "<dict>"
    variant: str | None = None
    overrides: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.data = copy.deepcopy(self.data)
        self.validate()
        if self.variant is None:
            self.variant = self.data.get("variant")
        if self.variant is not None and str(self.variant) not in self.data.get("variants", {}):
            raise SpecError(f"{self.source}: unknown variant {self.variant!r} "
                            f"(known: {', '.join(self.data.get('variants', {}))})")
        self.variant = None if self.variant is None else str(self.variant)
        self.resolve()  # fail now on a bad reference

    @property
    def name(self) -> str:
        return str(self.data["name"])

    @classmethod
    def load(cls, path_or_name: str | Path, variant: str | None = None) -> ModelSpec:
        """A model by file path, or by the name of a shipped model (`iowa`, `paper`)."""
        path = Path(path_or_name)
        if not path.suffix and not path.exists():
            path = MODELS_DIR / f"{path_or_name}.toml"
        return cls(read_table(path), source=str(path), variant=variant)

    def save(self, path: str | Path) -> None:
        """Write the file back (with live overrides folded into `[params]` under the current variant)."""
        data = copy.deepcopy(self.data)
        target = data["variants"][self.variant] if self.variant else data["params"]
        target.update(self.overrides)
        write_table(data, path)

    def validate(self) -> None:
        src, d = self.source, self.data
        check_keys(d, {"name", "doc", "variant", "space", "params", "variants", "elements", "couplings",
                       "inputs"}, {"name", "space", "elements"}, src)
        check_keys(d["space"], {"samples", "min", "max", "unit"}, {"samples", "min", "max"}, f"{src}: space")
        n = d["space"]["samples"]
        if not isinstance(n, int) or n < 3 or n % 2 == 0:
            raise SpecError(f"{src}: space.samples must be an odd integer >= 3, got {n!r}")
        params = d.get("params", {})
        check_keys(params, set(params), set(), f"{src}: params")
        for name, table in d.get("variants", {}).items():
            check_keys(table, set(params), set(), f"{src}: variants.{name}")
        elements = d["elements"]
        check_keys(elements, set(elements), set(), f"{src}: elements")
        for name, el in elements.items():
            where = f"{src}: elements.{name}"
            check_keys(el, set(ELEMENT_KEYS), {k for k, req in ELEMENT_KEYS.items() if req}, where)
            if el["kind"] not in ("field", "node"):
                raise SpecError(f"{where}: kind must be 'field' or 'node', got {el['kind']!r}")
        for i, c in enumerate(d.get("couplings", [])):
            where = f"{src}: couplings[{i}]"
            if not isinstance(c, dict) or c.get("kind") not in COUPLING_KEYS:
                raise SpecError(f"{where}: kind must be one of {sorted(COUPLING_KEYS)}")
            check_keys(c, {"source", "target", "kind"} | COUPLING_KEYS[c["kind"]], {"source", "target"}, where)
            for end in ("source", "target"):
                if c[end] not in elements:
                    raise SpecError(f"{where}: {end} {c[end]!r} is not an element")
            kinds = (elements[c["source"]]["kind"], elements[c["target"]]["kind"])
            allowed = {"kernel": [("field", "field")], "sum": [("field", "node")],
                       "pattern": [("node", "field")], "scalar": [("node", "node"), ("node", "field")]}
            if kinds not in allowed[c["kind"]]:
                raise SpecError(f"{where}: a {c['kind']} coupling cannot go from a {kinds[0]} to a {kinds[1]}")
        for name, inp in d.get("inputs", {}).items():
            where = f"{src}: inputs.{name}"
            if not isinstance(inp, dict) or inp.get("shape") not in INPUT_KEYS:
                raise SpecError(f"{where}: shape must be one of {sorted(INPUT_KEYS)}")
            check_keys(inp, {"target", "shape", "suppress_in_saccade", "doc"} | INPUT_KEYS[inp["shape"]],
                       {"target"}, where)
            if inp["target"] not in elements:
                raise SpecError(f"{where}: target {inp['target']!r} is not an element")

    def params(self) -> dict[str, float]:
        """Every named parameter with the variant's and the live overrides applied."""
        values = dict(self.data.get("params", {}))
        if self.variant:
            values.update(self.data["variants"][self.variant])
        values.update(self.overrides)
        return values

    def set_param(self, name: str, value: float) -> None:
        """A live override; the caller recompiles (Engine.set_param does both)."""
        if name not in self.data.get("params", {}):
            raise SpecError(f"{self.source}: unknown parameter {name!r}")
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise SpecError(f"{self.source}: parameter {name!r} must be a finite number, got {value!r}")
        old = self.overrides.get(name)
        self.overrides[name] = float(value)
        try:
            self.resolve()
        except SpecError:
            self.overrides.pop(name) if old is None else self.overrides.__setitem__(name, old)
            raise

    def resolve(self) -> dict[str, Any]:
        """The file with every number evaluated: elements, couplings and inputs as plain dicts of floats."""
        params = self.params()
        for name, v in params.items():
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise SpecError(f"{self.source}: params.{name} must be a number, got {v!r}")

        def numbers(table: dict[str, Any], where: str, keep: set[str]) -> dict[str, Any]:
            return {k: (v if k in keep else evaluate(v, params, f"{where}.{k}")) for k, v in table.items()}

        src = self.source
        space = dict(self.data["space"])
        for k in ("min", "max"):
            space[k] = evaluate(space[k], params, f"{src}: space.{k}")
        if not space["min"] < space["max"]:
            raise SpecError(f"{src}: space.min must be < space.max")
        return {
            "space": space,
            "elements": {n: numbers(e, f"{src}: elements.{n}", {"kind"}) for n, e in self.data["elements"].items()},
            "couplings": [numbers(c, f"{src}: couplings[{i}]", {"source", "target", "kind"})
                          for i, c in enumerate(self.data.get("couplings", []))],
            "inputs": {n: numbers(c, f"{src}: inputs.{n}", {"target", "shape", "suppress_in_saccade", "doc"})
                       for n, c in self.data.get("inputs", {}).items()},
        }
