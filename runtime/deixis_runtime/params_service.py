"""The params queryable every service answers (`<prefix>/<service>/params`), in the one typed shape of proto.

Why in the runtime: a client must be able to ask any service for its parameters the same way, and most services
have nothing to set while running; so the base answers with the service's settings (read-only), and a service
with live parameters (fields, gesture_nets) says which they are and how to apply a set, atomically.
"""

from __future__ import annotations

from collections.abc import Callable, Collection
from typing import Any

import msgpack
import msgspec

from deixis_proto import ParamsReply, ParamsRequest, decode

from .config import flat_fields


def settings_of(config: Any) -> dict[str, Any]:
    """A service's settings as flat, plain values (tuples as lists), without the bus block."""
    out: dict[str, Any] = {}
    for name, _, _ in flat_fields(type(config)):
        if name.startswith("bus."):
            continue
        value: Any = config
        for part in name.split("."):
            value = getattr(value, part)
        out[name] = list(value) if isinstance(value, tuple) else value
    return out


def params_handler(
    service: str,
    key: str,
    read: Callable[[], dict[str, Any]],
    live: Callable[[], Collection[str]],
    apply: Callable[[dict[str, Any]], None],
) -> Callable[[dict[str, Any]], dict[str, Any]]:
    """A Bus.queryable handler: decode a ParamsRequest (an empty map reads), apply its `set` through `apply`
    (which raises ValueError to refuse it whole), and answer a ParamsReply. A malformed request raises (the bus
    counts it and replies an error); a refused set is a reply with `error` and nothing changed."""

    def handle(request: dict[str, Any]) -> dict[str, Any]:
        req = decode(msgpack.packb(request), ParamsRequest, key) if request else ParamsRequest()
        changes, error = dict(req.set), None
        settable = set(live())
        fixed = sorted(set(changes) - settable)
        if fixed:
            known = ", ".join(sorted(settable)) or "none"
            error = f"not settable while running: {', '.join(fixed)} (live parameters: {known})"
        elif changes:
            try:
                apply(changes)
            except ValueError as e:
                error = str(e)
        reply = ParamsReply(service=service, params=read(), live=sorted(settable),
                            changed={} if error else changes, error=error)
        return msgspec.to_builtins(reply)

    return handle


def params_request(changes: dict[str, Any] | None = None) -> dict[str, Any]:
    """A ParamsRequest as the plain map `Bus.query` sends."""
    return msgspec.to_builtins(ParamsRequest(set=dict(changes or {})))


def parse_value(text: str) -> bool | int | float | str:
    """`NAME=VALUE`'s value as the type it reads as: true/false, an integer, a number, else the text."""
    low = text.strip().lower()
    if low in ("true", "false"):
        return low == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text
