"""The model file: elements, parameters, couplings and input channels declared as data (TOML or JSON).

A model file names its scalars once under `[params]` (with per-variant overrides, e.g. IOWA's ages) and every
element, coupling and input refers to them by name or by a small arithmetic expression ("-c_ar_gi",
"2*pi/3"). That is what makes `params set NAME VALUE` a live change: the engine re-resolves the numbers and
recompiles its coefficient arrays, keeping its state. Every key is checked, so a typo is an error that names
the key, never a silently ignored setting.
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from .keys import Range, SpecError, build, check_keys, check_table, evaluate, range_of
from .model import COUPLINGS, INPUTS, Element, MemoryTrace, Model, Space

# A parameter no key uses by its plain name (only inside expressions, or not at all) gets this range: the
# widest any key has (a time constant's); the keys the expression reaches still check what it evaluates to.
ANY_PARAM = Range(-1e15, 1e15, "a model parameter: no key of this model takes it as it is, so the widest range of "
                  "any key applies (the keys its expressions reach check what they evaluate to)")

__all__ = ["MODELS_DIR", "ModelSpec", "SpecError", "check_keys", "evaluate", "read_table", "write_table"]

MODELS_DIR = Path(__file__).parent.parent / "models"
MODEL_KEYS = {"name", "doc", "variant", "space", "params", "variants", "elements", "couplings", "inputs", "traces"}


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
        self.model()  # fail now on a bad reference or number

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
        """Every key of the file against its declaration (model.py); numbers are evaluated by `model()`."""
        src, d = self.source, self.data
        check_keys(d, MODEL_KEYS, {"name", "space", "elements"}, src)
        check_table(Space, d["space"], f"{src}: space")
        n = d["space"]["samples"]
        if not isinstance(n, int) or n < 3 or n % 2 == 0:
            raise SpecError(f"{src}: space.samples must be an odd integer >= 3, got {n!r}")
        ny = d["space"].get("samples_y", 0)
        if ny != 0 and (not isinstance(ny, int) or ny < 3 or ny % 2 == 0):
            raise SpecError(f"{src}: space.samples_y must be 0 (1-D) or an odd integer >= 3, got {ny!r}")
        params = d.get("params", {})
        check_keys(params, set(params), set(), f"{src}: params")
        for name, table in d.get("variants", {}).items():
            check_keys(table, set(params), set(), f"{src}: variants.{name}")
        elements = d["elements"]
        check_keys(elements, set(elements), set(), f"{src}: elements")
        for name, el in elements.items():
            where = f"{src}: elements.{name}"
            check_table(Element, el, where)
            if el["kind"] not in ("field", "node"):
                raise SpecError(f"{where}: kind must be 'field' or 'node', got {el['kind']!r}")
        traces = d.get("traces", {})
        check_keys(traces, set(traces), set(), f"{src}: traces")
        kinds_of = {n: el["kind"] for n, el in elements.items()}
        for name, tr in traces.items():
            where = f"{src}: traces.{name}"
            check_table(MemoryTrace, tr, where)
            if name in elements:
                raise SpecError(f"{where}: {name!r} is an element's name too")
            if kinds_of.get(tr["source"]) != "field":
                raise SpecError(f"{where}: source {tr['source']!r} is not a field")
            kinds_of[name] = "memory"
        for i, c in enumerate(d.get("couplings", [])):
            where = f"{src}: couplings[{i}]"
            if not isinstance(c, dict) or c.get("kind") not in COUPLINGS:
                raise SpecError(f"{where}: kind must be one of {sorted(COUPLINGS)}")
            cls = COUPLINGS[c["kind"]]
            check_table(cls, c, where, frozenset({"kind"}))
            for end in ("source", "target"):
                if c[end] not in kinds_of:
                    raise SpecError(f"{where}: {end} {c[end]!r} is not an element"
                                    + (" or a memory trace" if traces else ""))
            kinds = (kinds_of[c["source"]], kinds_of[c["target"]])
            if kinds not in cls.ENDS:
                raise SpecError(f"{where}: a {c['kind']} coupling cannot go from a {kinds[0]} to a {kinds[1]}")
        for name, inp in d.get("inputs", {}).items():
            where = f"{src}: inputs.{name}"
            if not isinstance(inp, dict) or inp.get("shape") not in INPUTS:
                raise SpecError(f"{where}: shape must be one of {sorted(INPUTS)}")
            check_table(INPUTS[inp["shape"]], inp, where, frozenset({"shape"}))
            if inp["target"] not in elements:
                raise SpecError(f"{where}: target {inp['target']!r} is not an element")

    def params(self) -> dict[str, float]:
        """Every named parameter with the variant's and the live overrides applied."""
        values = dict(self.data.get("params", {}))
        if self.variant:
            values.update(self.data["variants"][self.variant])
        values.update(self.overrides)
        return values

    def uses(self, name: str) -> list[tuple[str, Range]]:
        """Where the model takes parameter `name` as a key's whole value (`"name"` or `"-name"`), with the range
        that puts on the parameter: what `param_range` intersects."""
        d, out = self.data, []
        tables: list[tuple[str, type, dict[str, Any]]] = [("space", Space, d["space"])]
        tables += [(f"elements.{n}", Element, e) for n, e in d["elements"].items()]
        tables += [(f"couplings[{i}]", COUPLINGS[c["kind"]], c) for i, c in enumerate(d.get("couplings", []))]
        tables += [(f"inputs.{n}", INPUTS[i["shape"]], i) for n, i in d.get("inputs", {}).items()]
        tables += [(f"traces.{n}", MemoryTrace, t) for n, t in d.get("traces", {}).items()]
        for where, cls, table in tables:
            for k, v in table.items():
                rng = range_of(cls, k) if k not in ("kind", "shape") else None
                if rng is None or not isinstance(v, str):
                    continue
                if v.strip() == name:
                    out.append((f"{where}.{k}", rng))
                elif v.replace(" ", "") == f"-{name}":
                    out.append((f"{where}.{k}", rng.negated()))
        return out

    def param_range(self, name: str) -> tuple[Range, list[str]]:
        """The values parameter `name` may take: the intersection of the ranges of the keys that take it as it
        is (ANY_PARAM where none does), and those keys."""
        uses = self.uses(name)
        rng = ANY_PARAM
        for i, (_, r) in enumerate(uses):
            rng = r if i == 0 else rng.intersect(r)
        return rng, [w for w, _ in uses]

    def set_param(self, name: str, value: float) -> None:
        """A live override, refused (nothing changed) outside the parameter's range (`param_range`) or where
        an expression of it takes a key out of that key's range; the caller rebuilds (Simulator.set_param)."""
        if name not in self.data.get("params", {}):
            raise SpecError(f"{self.source}: unknown parameter {name!r}")
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise SpecError(f"{self.source}: parameter {name!r} must be a finite number, got {value!r}")
        rng, keys = self.param_range(name)
        if not rng.holds(value):
            used = f" (it is {', '.join(keys)})" if keys else ""
            raise SpecError(f"{self.source}: parameter {name!r} = {value:g} is outside its range {rng}{used}: "
                            f"{rng.why}")
        old = self.overrides.get(name)
        self.overrides[name] = float(value)
        try:
            self.model()
        except SpecError as e:
            self.overrides.pop(name) if old is None else self.overrides.__setitem__(name, old)
            raise SpecError(f"parameter {name!r} = {value:g} refused: {e}") from e

    def model(self) -> Model:
        """The file with every number evaluated (variant and live overrides applied), as frozen typed objects."""
        params = self.params()
        for name, v in params.items():
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise SpecError(f"{self.source}: params.{name} must be a number, got {v!r}")
        src, d = self.source, self.data
        space: Space = build(Space, d["space"], params, f"{src}: space")
        if not space.min < space.max:
            raise SpecError(f"{src}: space.min must be < space.max")
        return Model(
            name=self.name,
            space=space,
            elements={n: build(Element, e, params, f"{src}: elements.{n}") for n, e in d["elements"].items()},
            couplings=tuple(build(COUPLINGS[c["kind"]], c, params, f"{src}: couplings[{i}]", frozenset({"kind"}))
                            for i, c in enumerate(d.get("couplings", []))),
            inputs={n: build(INPUTS[c["shape"]], c, params, f"{src}: inputs.{n}", frozenset({"shape"}))
                    for n, c in d.get("inputs", {}).items()},
            traces={n: build(MemoryTrace, t, params, f"{src}: traces.{n}") for n, t in d.get("traces", {}).items()},
        )

    def resolve(self) -> dict[str, Any]:
        """`model()` as plain dicts of every key, defaults filled in (for callers that read a key or two)."""
        return self.model().as_dict()
