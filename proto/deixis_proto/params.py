"""The parameter request and reply every service answers on `<prefix>/<service>/params`, in one shape.

Why typed: the services used to take different requests (fields `{"set": {...}}`, gesture_nets `{name: value}`,
the others none at all), so no client could talk to all of them. Now every service answers a `ParamsRequest`
with a `ParamsReply`: its parameters (its settings, or the live model parameters where it has them), which of
them can be set while it runs, what a set changed, and why a set was refused (a refused set changes nothing).
An empty request (an empty map, or no payload) reads the parameters like a `ParamsRequest` with nothing to set.
"""

from __future__ import annotations

from typing import Annotated, Any

import msgspec
from msgspec import Meta

from .base import Message
from .messages import Name

# Bounded sizes, as every list of the contract (messages.py): the fields model, the service with most
# parameters, has about 50; a reply's `error` is a sentence or a few.
MAX_PARAMS = 1024
MAX_TEXT = 8192
Value = bool | int | float | Annotated[str, Meta(max_length=MAX_TEXT)]


class ParamsRequest(Message, kw_only=True):
    """Read a service's parameters and, with `set`, change some of them at once (all or none)."""

    set: Annotated[dict[Name, Value], Meta(max_length=MAX_PARAMS)] = msgspec.field(default_factory=dict)


class ParamsReply(Message, kw_only=True):
    """A service's parameters after the request; `error` says why a set was refused (then `changed` is empty)."""

    service: Name
    params: Annotated[dict[Name, Any], Meta(max_length=MAX_PARAMS)] = msgspec.field(default_factory=dict)
    live: Annotated[list[Name], Meta(max_length=MAX_PARAMS)] = msgspec.field(default_factory=list)
    changed: Annotated[dict[Name, Value], Meta(max_length=MAX_PARAMS)] = msgspec.field(default_factory=dict)
    error: Annotated[str, Meta(max_length=MAX_TEXT)] | None = None
