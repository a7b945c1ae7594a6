"""One topic's two ends on a Bus: a typed publisher, and a newest-only mailbox.

Why apart from bus.py: the Bus is the session and its verbs (subscribe, query, the counters and the source gate);
these are the objects two of its verbs hand back, each tied to one topic, and a service keeps them as fields.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Generic, TypeVar, cast

import zenoh

from deixis_proto import Message, Topic, encode, encoding_of

if TYPE_CHECKING:
    from .bus import Bus

M = TypeVar("M", bound=Message)


def matching(pub: zenoh.Publisher) -> bool:
    """Whether any subscriber listens to a Zenoh publisher (zenoh's stub types `matching_status` as a bool; at
    run time it is a MatchingStatus)."""
    return bool(cast(zenoh.MatchingStatus, pub.matching_status).matching)


class Publisher(Generic[M]):
    """A declared publisher of one topic; `put` checks the type, encodes and counts.

    A newest-only topic is sent with Zenoh's DROP congestion control (a slow link loses frames rather than
    stalling the sender), others with BLOCK. `lossless` sends a newest-only topic with BLOCK as well: a lock-step
    run has one frame in flight, so blocking costs nothing there, while a frame dropped by a busy link (Zenoh drops
    a large message whose batches do not free within about a millisecond) would change the run's result."""

    def __init__(self, bus: Bus, topic: Topic[M], lossless: bool = False) -> None:
        self.topic, self.key, self._bus = topic, topic.key(bus.prefix), bus
        drop = topic.latest_only and not lossless
        cc = zenoh.CongestionControl.DROP if drop else zenoh.CongestionControl.BLOCK
        self._pub = bus.session.declare_publisher(
            self.key, encoding=zenoh.Encoding(encoding_of(topic.type)), congestion_control=cc
        )
        bus.declare_source()
        self._id = self._pub.id
        self._sn = 0

    def put(self, msg: M) -> None:
        """Encode and send `msg` with this publisher's source info (who sent it: sources.py)."""
        if not isinstance(msg, self.topic.type):
            raise TypeError(f"{self.key} carries {self.topic.type.__name__}, not {type(msg).__name__}")
        self._sn += 1
        self._pub.put(encode(msg), source_info=zenoh.SourceInfo(self._id, self._sn))
        self._bus.counters.add(self.key, "out")

    @property
    def matched(self) -> bool:
        """Whether any subscriber listens (skip costly work when nobody does)."""
        return matching(self._pub)


class Mailbox(Generic[M]):
    """Newest-only delivery: holds the latest raw sample; older ones are skipped, never queued.

    Decoding happens in `get`, so a consumer pays only for the frames it uses.
    """

    def __init__(self, bus: Bus, topic: Topic[M]) -> None:
        self._bus, self.topic, self.key = bus, topic, topic.key(bus.prefix)
        self._cond = threading.Condition()
        self._payload: bytes | None = None
        self._sub = bus.session.declare_subscriber(self.key, lambda sample: self._on_sample(sample, self.key))
        old = topic.alias_key(bus.prefix)
        self._subs = [self._sub] + ([bus.session.declare_subscriber(
            old, lambda sample: self._on_sample(sample, old))] if old else [])

    def _on_sample(self, sample: zenoh.Sample, key: str) -> None:
        self._bus.counters.add(key, "in")
        if key != self.key:
            self._bus.deprecated(key, self.key)
        if not self._bus.gate.admit(self.key, self.topic.publisher, sample):
            # another publisher's frame displaces nothing; it is counted as what it is, malformed (rejected)
            # whoever sent it, or well-formed and foreign (a decode of a frame costs microseconds: no copy)
            if self._bus._decode(key, self.topic.type, sample.payload.to_bytes()) is not None:
                self._bus.counters.add(key, "foreign")
            return
        payload = sample.payload.to_bytes()
        with self._cond:
            if self._payload is not None:
                self._bus.counters.add(self.key, "skipped")
            self._payload = payload
            self._cond.notify_all()

    def get(self, timeout_s: float | None = None) -> M | None:
        """The newest message since the last get, waiting up to `timeout_s`; None if none or if rejected."""
        with self._cond:
            if self._payload is None and not self._cond.wait_for(
                lambda: self._payload is not None, timeout_s
            ):
                return None
            payload, self._payload = self._payload, None
        if payload is None:  # (wait_for saw one: only for the type checker)
            return None
        return self._bus._decode(self.key, self.topic.type, payload)

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()
