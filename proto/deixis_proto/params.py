"""The parameter request and reply every service answers on `<prefix>/<service>/params`, in one shape.

Why typed: the services used to take different requests (fields `{"set": {...}}`, gesture_nets `{name: value}`,
the others none at all), so no client could talk to all of them. Now every service answers a `ParamsRequest`
with a `ParamsReply`: its parameters (its settings, or the live model parameters where it has them), which of
them can be set while it runs, what a set changed, and why a set was refused (a refused set changes nothing).
An empty request (an empty map, or no payload) reads the parameters like a `ParamsRequest` with nothing to set.
"""

from __future__ import annotations

from typing import Any

import msgspec

from .base import Message

Value = bool | int | float | str


class ParamsRequest(Message, kw_only=True):
    """Read a service's parameters and, with `set`, change some of them at once (all or none)."""

    set: dict[str, Value] = msgspec.field(default_factory=dict)


class ParamsReply(Message, kw_only=True):
    """A service's parameters after the request; `error` says why a set was refused (then `changed` is empty)."""

    service: str
    params: dict[str, Any] = msgspec.field(default_factory=dict)
    live: list[str] = msgspec.field(default_factory=list)
    changed: dict[str, Value] = msgspec.field(default_factory=dict)
    error: str | None = None
