"""Keys of the model and protocol files: each declared once, checked, and read with its numbers evaluated.

Why one place: a key is a dataclass field declared with `key(default, help, read)`, so the keys a table may
have, those it must have, their defaults and how a value is read (a number or expression, an integer, a
string, a flag) are one declaration (model.py, protocol.py); `build` checks a file's table against it and makes
the frozen object. A misspelled key is an error naming the file, the key and the nearest valid key.
"""

from __future__ import annotations

import ast
import dataclasses
import difflib
import math
import operator
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

_OPS: dict[type[ast.AST], Callable[..., float]] = {
    ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
    ast.Pow: operator.pow, ast.USub: operator.neg, ast.UAdd: operator.pos}


class SpecError(ValueError):
    """A model or protocol file that does not fit; the message names the file and the offending key."""


def evaluate(value: Any, params: Mapping[str, float], where: str) -> float:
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
                near = difflib.get_close_matches(node.id, list(params), n=1)
                raise SpecError(f"{where}: unknown parameter {node.id!r}"
                                + (f" (did you mean {near[0]!r}?)" if near else ""))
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
    for name in table:
        if name not in allowed:
            near = difflib.get_close_matches(str(name), sorted(allowed), n=1)
            hint = f"did you mean {near[0]!r}? " if near else ""
            raise SpecError(f"{where}: unknown key {name!r} ({hint}allowed: {', '.join(sorted(allowed))})")
    for name in sorted(required):
        if name not in table:
            raise SpecError(f"{where}: missing key {name!r}")


Reader = Callable[[Any, Mapping[str, float], str], Any]


@dataclass(frozen=True)
class Range:
    """The values a numeric key may take, and why: a model file or a live change outside it is refused.

    Why ranges and not only finiteness: a value the engine can hold but the model cannot mean (a negative width,
    a time constant of 1e300, a gain of 1e300) ran, and drove activations to 1e298 or froze a field; a width of
    1e300 asked for a kernel of 8e300 samples. Each kind of key has one range (model.py), so a parameter used by
    a key inherits that key's range (ModelSpec.param_range).
    """

    lo: float
    hi: float
    why: str
    lo_open: bool = False  # (lo, ...: for what must be positive
    hi_open: bool = False

    def holds(self, v: float) -> bool:
        return ((v > self.lo if self.lo_open else v >= self.lo)
                and (v < self.hi if self.hi_open else v <= self.hi))

    def negated(self) -> Range:
        """The range of x where -x is in this one (a key set to "-name")."""
        return Range(-self.hi, -self.lo, self.why, lo_open=self.hi_open, hi_open=self.lo_open)

    def intersect(self, other: Range) -> Range:
        """Where both hold (a parameter several keys use); `why` is this one's."""
        lo = max(self.lo, other.lo)
        hi = min(self.hi, other.hi)
        lo_open = (self.lo_open and self.lo == lo) or (other.lo_open and other.lo == lo)
        hi_open = (self.hi_open and self.hi == hi) or (other.hi_open and other.hi == hi)
        return Range(lo, hi, self.why, lo_open, hi_open)

    def __str__(self) -> str:
        return f"{'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}"


def in_range(value: Any, rng: Range | None, where: str) -> Any:
    """`value` if it is in `rng` (or no range applies), else a SpecError naming the key, the value and the range."""
    if rng is not None and isinstance(value, int | float) and not isinstance(value, bool) and not rng.holds(value):
        raise SpecError(f"{where} = {value:g} is outside {rng} ({rng.why})")
    return value


def number(value: Any, params: Mapping[str, float], where: str) -> float:
    return evaluate(value, params, where)


def integer(value: Any, params: Mapping[str, float], where: str) -> int:
    return int(evaluate(value, params, where))


def text(value: Any, params: Mapping[str, float], where: str) -> str:
    if not isinstance(value, str):
        raise SpecError(f"{where}: expected a string, got {value!r}")
    return value


def flag(value: Any, params: Mapping[str, float], where: str) -> bool:
    if not isinstance(value, bool):
        raise SpecError(f"{where}: expected true or false, got {value!r}")
    return value


def key(default: Any = dataclasses.MISSING, help: str = "", read: Reader = number, valid: Range | None = None) -> Any:
    """One key of a model file: its default (none: required), its meaning, how its value is read and, for a
    number, the range it must lie in (`valid`)."""
    return dataclasses.field(default=default, metadata={"help": help, "read": read, "range": valid})


def range_of(cls: type, name: str) -> Range | None:
    """The declared range of key `name` of `cls`, if it has one."""
    for f in dataclasses.fields(cls):
        if f.name == name:
            return f.metadata.get("range")
    return None


def table_keys(cls: type) -> tuple[set[str], set[str]]:
    """The keys a table of this kind may have, and those it must have (from the dataclass's fields)."""
    fields = dataclasses.fields(cls)
    return {f.name for f in fields}, {f.name for f in fields if f.default is dataclasses.MISSING}


def check_table(cls: type, table: Any, where: str, extra: frozenset[str] = frozenset()) -> None:
    """Reject a table with a key `cls` does not declare (or one it requires missing); `extra`: the
    discriminator (`kind`, `shape`) that chose `cls`."""
    allowed, required = table_keys(cls)
    check_keys(table, allowed | extra, required, where)


def build(cls: type, table: dict[str, Any], params: Mapping[str, float], where: str,
          extra: frozenset[str] = frozenset()) -> Any:
    """An instance of `cls` from a file's table: keys checked, each value read as its field declares."""
    check_table(cls, table, where, extra)
    values = {f.name: in_range(f.metadata["read"](table[f.name], params, f"{where}.{f.name}"),
                               f.metadata.get("range"), f"{where}.{f.name}")
              for f in dataclasses.fields(cls) if f.name in table}
    return cls(**values)


def describe(cls: type) -> dict[str, str]:
    """Each key of `cls` with its meaning (and default): for help texts and the README."""
    out = {}
    for f in dataclasses.fields(cls):
        default = "required" if f.default is dataclasses.MISSING else f"default {f.default!r}"
        rng = f.metadata.get("range")
        out[f.name] = f"{f.metadata['help']} ({default}{'' if rng is None else f', in {rng}'})"
    return out
