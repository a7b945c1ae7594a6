"""Turning a raw sample into something a person reads: its type from the Zenoh encoding, the decoded message,
and a summary in which a camera frame is one line (its size and encoding, never its bytes) and long vectors are
their length and range.
"""

from __future__ import annotations

import json
import math
from typing import Any

import msgspec

from deixis_proto import TOPICS, CameraFrame, DecodeError, Message, current_key, decode
from deixis_proto.codec import ENCODING_PREFIX

_BY_NAME = {t.type.__name__: t.type for t in TOPICS.values()}


def type_name(encoding: str, key: str = "", prefix: str = "deixis") -> str:
    """`application/msgpack;deixis.CameraFrame/v3` -> `CameraFrame/v3`; else the contract's type for the key."""
    if encoding.startswith(ENCODING_PREFIX):
        return encoding[len(ENCODING_PREFIX):]
    topic = TOPICS.get(current_key(key[len(prefix) + 1:])) if key.startswith(prefix + "/") else None
    return f"{topic.type.__name__}?" if topic else encoding or "?"


def message_type(encoding: str, key: str, prefix: str = "deixis") -> type[Message] | None:
    name = type_name(encoding, key, prefix).split("/")[0].rstrip("?")
    return _BY_NAME.get(name)


def decode_sample(payload: bytes, encoding: str, key: str, prefix: str = "deixis") -> Message | dict | None:
    """The message, or a plain msgpack dict for a key outside the contract, or None if it does not decode."""
    cls = message_type(encoding, key, prefix)
    if cls is not None:
        try:
            return decode(payload, cls, key)
        except DecodeError:
            return None
    try:
        return msgspec.msgpack.decode(payload)
    except msgspec.DecodeError:
        return None


def _short(value: Any, depth: int = 0) -> Any:
    if isinstance(value, (bytes, bytearray, memoryview)):
        return f"<{len(value)} bytes>"
    if isinstance(value, float):
        return round(value, 4) if math.isfinite(value) else value
    if isinstance(value, list):
        if len(value) > 8 and all(isinstance(v, (int, float)) for v in value):
            return f"<{len(value)} values, {min(value):.3g}..{max(value):.3g}>"
        return [_short(v, depth + 1) for v in value]
    if isinstance(value, dict):
        return {k: _short(v, depth + 1) for k, v in value.items()}
    return value


def summary(msg: Message | dict | None) -> dict[str, Any] | None:
    """A JSON-able summary: bytes as their length, vectors longer than 8 as their length and range."""
    if msg is None:
        return None
    if isinstance(msg, CameraFrame):
        s = msg.stamp
        return {"stamp": {"seq": s.seq, "sim_time_s": round(s.sim_time_s, 4), "trial": s.trial, "run": s.run},
                "width": msg.width, "height": msg.height, "encoding": msg.encoding, "camera": msg.camera,
                "ahead_px": None if msg.ahead_px is None else [round(float(c), 2) for c in msg.ahead_px],
                "data": f"<{len(msg.data)} bytes>", "v": msg.v}
    raw = msgspec.to_builtins(msg, builtin_types=(bytes, bytearray, memoryview)) if isinstance(msg, Message) else msg
    return _short(raw)


def one_line(key: str, type_label: str, msg: Message | dict | None) -> str:
    s = summary(msg)
    if s is None:
        return f"{key} [{type_label}] (does not decode)"
    return f"{key} [{type_label}] {json.dumps(s, ensure_ascii=False, separators=(', ', ': '))}"
