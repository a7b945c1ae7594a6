"""A JSON-Schema validator for proto/schema.json as a client in any language would apply it to msgpack maps.

It knows the contract's three keywords (`x-msgpack`, `x-finite`, `x-rules`) and that an integer is a msgpack
int (not 1.0). Imports nothing of the project: the schema file alone is the contract.
"""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path

import jsonschema

SCHEMA = json.loads((Path(__file__).resolve().parents[2] / "proto" / "schema.json").read_text())


def _msgpack(validator, kind, instance, schema):
    if kind == "bin" and not isinstance(instance, bytes | bytearray):
        yield jsonschema.ValidationError(f"{type(instance).__name__} is not msgpack bin")


def _finite(validator, on, instance, schema):
    if on and isinstance(instance, float) and not math.isfinite(instance):
        yield jsonschema.ValidationError(f"{instance!r} is not finite")


def _rules(validator, rules, instance, schema):
    if not isinstance(instance, dict):
        return
    names = {"channels": SCHEMA["x-channels"], "len": len, "all": all, **instance}
    for rule in rules:
        try:
            ok = eval(rule, {"__builtins__": {}, **names})
        except Exception as e:  # a field a rule needs is missing or of the wrong type: the rule fails
            ok, rule = False, f"{rule} ({e})"
        if not ok:
            yield jsonschema.ValidationError(f"rule {rule!r} does not hold")


_types = jsonschema.Draft202012Validator.TYPE_CHECKER.redefine(
    "integer", lambda _, x: isinstance(x, int) and not isinstance(x, bool))
Validator = jsonschema.validators.extend(
    jsonschema.Draft202012Validator, {"x-msgpack": _msgpack, "x-finite": _finite, "x-rules": _rules},
    type_checker=_types)


@functools.cache
def validator(type_name: str) -> jsonschema.protocols.Validator:
    """A validator of one message type, its $refs resolved inside the schema."""
    return Validator({"$ref": f"#/$defs/{type_name}", "$defs": SCHEMA["$defs"]})


def accepts(type_name: str, instance: object) -> bool:
    return validator(type_name).is_valid(instance)
