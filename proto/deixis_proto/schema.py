"""The language-neutral description of every message: a JSON Schema generated from the Structs.

`python -m deixis_proto.schema > proto/schema.json` rewrites it; a test fails when the file drifts.
"""

from __future__ import annotations

import json
import sys
from typing import Any

import msgspec

from .codec import encoding_of
from .topics import DEFAULT_PREFIX, TOPICS


def schema() -> dict[str, Any]:
    types = sorted({t.type for t in TOPICS.values()}, key=lambda c: c.__name__)
    (_, components) = msgspec.json.schema_components(types, ref_template="#/$defs/{name}")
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
        "$defs": components,
    }


def render() -> str:
    return json.dumps(schema(), indent=2, sort_keys=True) + "\n"


if __name__ == "__main__":
    sys.stdout.write(render())
