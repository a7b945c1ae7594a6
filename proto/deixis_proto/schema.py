"""The language-neutral description of every message: a JSON Schema generated from the Structs.

`python -m deixis_proto.schema > proto/schema.json` rewrites it; a test fails when the file drifts, and another
checks that the schema accepts exactly what the decoder accepts, on real and on fuzzed payloads.

It describes the msgpack map a decoder sees (after a plain msgpack decode), not JSON text. Three keywords of
this contract's own say what JSON Schema cannot:
* `"x-msgpack": "bin"`: the value is msgpack bin (bytes), not a string;
* `"x-finite": true`: the number is finite (msgpack can carry NaN and infinities; the decoder rejects them);
* `"x-rules"` on an object: relations between its fields, each a Python expression over the field names
  (`channels` maps an encoding to its channel count).
"""

from __future__ import annotations

import json
import sys
from typing import Any

import msgspec

from .base import Message
from .codec import encoding_of
from .messages import ENCODINGS, FLOW_FEATURES
from .params import ParamsReply, ParamsRequest
from .topics import ALIASES, DEFAULT_PREFIX, TOPICS

RULES = {
    "CameraFrame": ["len(data) == width * height * channels[encoding]"],
    "FieldActivation": ["all(len(v) == samples for v in fields.values())"],
}
CONDITIONS = {
    "FlowFeatures": {"if": {"properties": {"valid": {"const": True}}},
                     "then": {"required": ["values"], "properties": {"values": {"minItems": FLOW_FEATURES}}},
                     "else": {"properties": {"values": {"maxItems": 0}}}},
}


def _tighten(name: str, d: dict[str, Any], version: int | None) -> None:
    """What the generic generator leaves loose: bin fields, the required version, cross-field rules."""
    for prop in d.get("properties", {}).values():
        if prop.get("contentEncoding") == "base64":
            prop.pop("contentEncoding")
            prop.pop("type")
            prop["x-msgpack"] = "bin"
    if version is not None:
        d["properties"]["v"] = {"const": version, "description": "schema version: always sent"}
        d["required"] = ["v", *[r for r in d.get("required", []) if r != "v"]]
    if name in RULES:
        d["x-rules"] = RULES[name]
    d.update(CONDITIONS.get(name, {}))


def schema() -> dict[str, Any]:
    wire: set[type[Message]] = {t.type for t in TOPICS.values()} | {ParamsRequest, ParamsReply}
    types = sorted(wire, key=lambda c: c.__name__)
    (_, components) = msgspec.json.schema_components(types, ref_template="#/$defs/{name}")
    versions = {t.__name__: t.VERSION for t in types}
    for name, d in components.items():
        _tighten(name, d, versions.get(name))
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "deixis wire messages (msgpack maps; bytes fields are msgpack bin)",
        "x-key-prefix": DEFAULT_PREFIX,
        "x-topics": {
            f"{DEFAULT_PREFIX}/{suffix}": {
                "type": t.type.__name__,
                "version": t.type.VERSION,
                "encoding": encoding_of(t.type),
                "publisher": t.publisher,
                "delivery": "newest-only" if t.latest_only else "every message",
                "doc": t.doc,
            }
            for suffix, t in sorted(TOPICS.items())
        },
        # the keys named after their producer, read for one release beside the new ones (topics.py)
        "x-deprecated-keys": {
            f"{DEFAULT_PREFIX}/{old}": f"{DEFAULT_PREFIX}/{new}" for old, new in sorted(ALIASES.items())
        },
        "x-queryables": {
            f"{DEFAULT_PREFIX}/<service>/params": {
                "request": "ParamsRequest", "reply": "ParamsReply", "answered_by": "every service",
                "doc": "read a service's parameters; `set` changes live ones, all or none (an empty map reads)",
            },
        },
        "x-channels": dict(ENCODINGS),
        "$defs": components,
    }


def render() -> str:
    return json.dumps(schema(), indent=2, sort_keys=True) + "\n"


if __name__ == "__main__":
    sys.stdout.write(render())
