"""Typed publish / subscribe over one Zenoh session, through proto/'s codec, with counters.

Why a wrapper: every service must reject a malformed payload the same way (a counter and a rate-limited log
line, never a crash), frames must reach a slow consumer newest-only, and nobody should write key strings by
hand. A `Bus` is the only object a service shell talks to.

A topic's deprecated key (proto's `Topic.alias`: the name it had while keys were named after their producer) is
read beside the new one for one release, so a user's own service that still publishes there keeps working: its
samples are decoded, followed and handed over as the topic's, counted under the old key, and the first one logs
one warning line naming the new key. Publishers publish the new key only.
"""

from __future__ import annotations

import logging
import threading
from collections import defaultdict
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import msgpack
import zenoh

from deixis_proto import DEFAULT_PREFIX, DecodeError, Message, Topic, decode

from .config import BusConfig
from .dataflow import covering_expr as covering_expr
from .endpoints import Mailbox, Publisher
from .endpoints import matching as matching  # the bus tools' import
from .ratelog import RateLimitedLog
from .session import open_session
from .sources import SourceGate, source_key

M = TypeVar("M", bound=Message)
log = logging.getLogger("deixis.bus")


class Counters:
    """Messages in, out, rejected and skipped (newest-only), callback errors, and samples from a publisher the
    service does not follow (`foreign`, sources.py), per key; thread-safe."""

    KINDS = ("in", "out", "rejected", "skipped", "errors", "foreign")

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._c: dict[str, dict[str, int]] = defaultdict(lambda: dict.fromkeys(self.KINDS, 0))

    def add(self, key: str, kind: str, n: int = 1) -> None:
        with self._lock:
            self._c[key][kind] += n

    def get(self, key: str, kind: str) -> int:
        with self._lock:
            return self._c[key][kind] if key in self._c else 0

    def total(self, kind: str) -> int:
        with self._lock:
            return sum(c[kind] for c in self._c.values())

    def snapshot(self) -> dict[str, dict[str, int]]:
        with self._lock:
            return {k: dict(v) for k, v in self._c.items()}


class Bus:
    """One Zenoh session, a key prefix, counters, and the typed verbs every service uses.

    Every subscription follows one publisher per key (sources.py: a stamp's run and trial are its publisher's),
    and every publisher says who it is (source info, and a token `<prefix>/source/<identity>/<zid>`).
    `identity` is the name the session's certificate carries on the secured profile (else `name`).
    """

    def __init__(self, session: zenoh.Session, prefix: str = DEFAULT_PREFIX, name: str = "deixis",
                 identity: str = "") -> None:
        self.session, self.prefix, self.name = session, prefix, name
        self.identity = identity or name
        self.gate = SourceGate(prefix)
        self._gate_started = False
        self._source_token: Any = None
        self._source_lock = threading.Lock()
        self.counters = Counters()
        # every per-message failure path of a service logs through this: one line per kind per period
        self.rejections = RateLimitedLog(logging.getLogger(f"deixis.{name}"))
        self._declared: list[Any] = []
        # what this bus opened, in order: ("out", key suffix) per publisher, ("in", key expression suffix) per
        # subscriber; a service's declared dataflow is checked against it (service.py, dataflow.py)
        self.opened: list[tuple[str, str]] = []
        self._closed = False
        self._warned: set[str] = set()  # the deprecated keys a sample arrived on (one warning line each)
        self._warned_lock = threading.Lock()

    @classmethod
    def open(cls, cfg: BusConfig, name: str = "deixis") -> Bus:
        return cls(open_session(cfg, name), cfg.prefix, name, cfg.identity or name)

    def declare_source(self) -> None:
        """Hold this session's source token (once): what says its samples are `identity`'s (sources.py)."""
        with self._source_lock:
            if self._source_token is None and not self._closed:
                key = source_key(self.identity, str(self.session.zid()), self.prefix)
                self._source_token = self.session.liveliness().declare_token(key)
                self._declared.append(self._source_token)

    def _watch_sources(self) -> None:
        with self._source_lock:
            if not self._gate_started:
                self._gate_started = True
                self.gate.start(self.session)

    def admit(self, key: str, topic: Topic[Any], sample: zenoh.Sample) -> bool:
        """Whether `sample` of `key` comes from the publisher this bus follows for `topic`; else counted
        `foreign` under `key`. The gate follows one publisher per topic, over its new and its deprecated key."""
        if self.gate.admit(topic.key(self.prefix), topic.publisher, sample):
            return True
        self.counters.add(key, "foreign")
        return False

    def deprecated(self, old_key: str, new_key: str) -> None:
        """One warning line per deprecated key a sample arrived on, naming the key to publish instead."""
        with self._warned_lock:
            if old_key in self._warned:
                return
            self._warned.add(old_key)
        log.warning("%s: a sample on the deprecated key %s; publish %s instead (the old key is read for one "
                    "release)", self.name, old_key, new_key)

    def key(self, topic: Topic) -> str:
        return topic.key(self.prefix)

    def publisher(self, topic: Topic[M], lossless: bool = False) -> Publisher[M]:
        """A publisher of `topic`; `lossless`: never dropped, even on a newest-only topic (see Publisher)."""
        self.opened.append(("out", topic.suffix))
        return Publisher(self, topic, lossless)

    def _decode(self, key: str, cls: type[M], payload: bytes) -> M | None:
        try:
            return decode(payload, cls, key)
        except DecodeError as e:
            self.counters.add(key, "rejected")
            self.rejections.warning(key, f"rejected: {e}")
            return None

    def _deliver(self, key: str, topic: Topic[Any], sample: zenoh.Sample, callback: Callable[[Any], None]) -> None:
        """One sample of `topic` on `key`: counted, decoded (a bad one rejected), handed over; a handler that
        raises is counted and logged, and the service goes on."""
        self.counters.add(key, "in")
        if key != topic.key(self.prefix):
            self.deprecated(key, topic.key(self.prefix))
        msg = self._decode(key, topic.type, sample.payload.to_bytes())
        # decoded first: a malformed payload is counted as rejected whoever sent it (the decoders stay what a
        # fuzz from outside reaches); a well-formed one from a publisher not followed is counted as foreign
        if msg is None or not self.admit(key, topic, sample):
            return
        try:
            callback(msg)
        except Exception as e:
            self.counters.add(key, "errors")
            self.rejections.exception(f"{key}:handler", f"{self.name}: handler of {key} failed; the service goes on "
                                      f"({self.counters.get(key, 'errors')} so far)", e)

    def subscribe(self, topic: Topic[M], callback: Callable[[M], None]) -> zenoh.Subscriber:
        """Every message of `topic`, decoded and validated, to `callback` on a Zenoh thread.

        Returns the subscriber (`.undeclare()` ends it early; the bus undeclares the rest when it closes).
        """
        key = topic.key(self.prefix)
        self._watch_sources()
        self.opened.append(("in", topic.suffix))
        sub = self.session.declare_subscriber(key, lambda sample: self._deliver(key, topic, sample, callback))
        self._declared.append(sub)
        old = topic.alias_key(self.prefix)
        if old:
            self._declared.append(self.session.declare_subscriber(
                old, lambda sample: self._deliver(old, topic, sample, callback)))
        return sub

    def subscribe_ordered(self, topics: Sequence[Topic[Any]], callback: Callable[[Any], None]) -> zenoh.Subscriber:
        """Every message of several topics, decoded and validated, to `callback` in the order they arrived.

        Why one subscriber: Zenoh calls each subscriber's callback on its own thread, so two subscriptions
        race, and a stage that must see one publisher's messages in publication order (robot_sim: a saccade
        before the ack that follows it) needs them from one. The key expression is the narrowest one over the
        topics' keys (`prefix/attention/*` for the saccade and the ack); messages of other keys under it are
        ignored, each topic's are decoded, counted and rejected as `subscribe` does. The deprecated keys are
        read the same way, through a second subscriber over them (`prefix/fields/*`).
        """
        by_key = {t.key(self.prefix): t for t in topics}
        if not by_key:
            raise ValueError("subscribe_ordered needs at least one topic")
        old_keys = {t.alias_key(self.prefix): t for t in topics if t.alias}
        by_key.update(old_keys)

        def on_sample(sample: zenoh.Sample) -> None:
            key = str(sample.key_expr)
            topic = by_key.get(key)
            if topic is not None:
                self._deliver(key, topic, sample, callback)

        self._watch_sources()
        self.opened.append(("in", covering_expr([t.suffix for t in topics])))
        sub = self.session.declare_subscriber(covering_expr([t.key(self.prefix) for t in topics]), on_sample)
        self._declared.append(sub)
        if old_keys:
            self._declared.append(self.session.declare_subscriber(covering_expr(list(old_keys)), on_sample))
        return sub

    def mailbox(self, topic: Topic[M]) -> Mailbox[M]:
        self._watch_sources()
        self.opened.append(("in", topic.suffix))
        box = Mailbox(self, topic)
        self._declared.extend(box._subs)
        return box

    def queryable(self, key: str, handler: Callable[[dict[str, Any]], dict[str, Any]]) -> None:
        """Request-reply with msgpack maps; a handler error goes back to the caller as an error reply."""

        def on_query(query: zenoh.Query) -> None:
            try:
                request = msgpack.unpackb(query.payload.to_bytes()) if query.payload is not None else {}
                if not isinstance(request, dict):
                    raise ValueError("request must be a msgpack map")
                # On our own key, not the query's: a wildcard query (`info/*`) gets one reply per service,
                # where replies on the query's one key would be consolidated into one.
                query.reply(key, msgpack.packb(handler(request)))
            except Exception as e:
                self.counters.add(key, "rejected")
                self.rejections.warning(key, f"query rejected: {e}")
                query.reply_err(msgpack.packb({"error": str(e)}))

        self._declared.append(self.session.declare_queryable(key, on_query))

    def query(self, key: str, request: dict[str, Any] | None = None, timeout_s: float = 2.0) -> list[dict]:
        """Ask every queryable on `key`; replies as dicts, errors as {'error': ...}."""
        out = []
        payload = msgpack.packb(request or {})
        for reply in self.session.get(key, payload=payload, timeout=timeout_s):
            if reply.ok is not None:
                out.append(msgpack.unpackb(reply.ok.payload.to_bytes()))
            elif reply.err is not None:
                try:
                    out.append(msgpack.unpackb(reply.err.payload.to_bytes()))
                except Exception:
                    out.append({"error": reply.err.payload.to_string()})
        return out

    def close(self) -> None:
        """Undeclare everything and close the session (always, or the process hangs at exit)."""
        if self._closed:
            return
        self._closed = True
        self.rejections.flush()
        self.gate.close()
        for d in reversed(self._declared):
            try:
                d.undeclare()
            except Exception:  # already undeclared by its owner
                pass
        self.session.close()

    def __enter__(self) -> Bus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
