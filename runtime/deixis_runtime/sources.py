"""Who published a message, and which publisher of each key a stage follows.

Why: a stamp's run and trial ids say nothing of who wrote them. One camera frame with trial 2**62 from a plain
client stalled the fields for good, and 30 frames with a new run from `replay` made the stages follow it and drop
the robot's. So a stamp's counters belong to the publisher that sent them:

* every publisher of the runtime says who it is: each sample carries Zenoh's source info (its session's id, the
  `zid`), and the session holds a liveliness token `<prefix>/source/<identity>/<zid>` while it lives (its
  identity is its certificate's name on the secured profile, its service name on the plain bus);
* a stage follows one publisher per key (`SourceGate.admit`). The first it hears is followed. Another is taken
  instead only when it ranks higher (a live token of the key's own publisher, proto's `Topic.publisher`, ranks
  above any other token, which ranks above a sample with no source info or no token), when it ranks as high
  and has a token (a new session of the same rank: the newest wins, as a restarted service's does), when the
  followed one's token went away (it stopped or died), or when the followed one has been silent `hold_s` and the
  newcomer ranks as high. Everything else is dropped and counted (`foreign` in the bus's counters);
* so a new run (proto's `SourceRuns`) is only ever seen from the publisher followed: while robot_sim is live,
  frames from `replay`, the camera service or a plain client reach no stage (the secured profile's rule that
  `replay` may publish only while robot_sim is not live is kept by every stage, as the router's access policy is
  read once at start-up and cannot say "while"); once robot_sim is gone, the stages follow what comes.

What it cannot do: on the plain bus nothing is authenticated, so a client that declares a token under the key's
publisher's name and copies a live publisher's zid into its source info passes as it; there the gate stops the
accident and the cheap forgery (no source info, an unknown or lower-ranked id while the real publisher lives),
and proto's `SourceRuns` bounds what a stamp that gets through can do (an absurd trial jump is refused). On the
secured profile only identity X may declare `source/X/*` (access.py), and an identity that may publish a key
(replay, camera) cannot subscribe to it, so it never sees the live publisher's zid to copy.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import zenoh

SOURCE = "source"
HOLD_S = 2.0  # a followed publisher silent this long may be replaced by one that ranks as high


def source_key(identity: str, zid: str, prefix: str) -> str:
    """The liveliness token that says session `zid` publishes as `identity`."""
    return f"{prefix}/{SOURCE}/{identity}/{zid}"


def source_of(sample: zenoh.Sample) -> str:
    """The zid of the session that published `sample`, from Zenoh's source info; "" when it says none."""
    try:
        info = sample.source_info
    except Exception:  # an unstable API: a build without it says nothing
        return ""
    return "" if info is None else str(info.source_id.zid)


@dataclass
class _Followed:
    zid: str
    last_s: float
    switches: int = 0
    foreign: int = 0


class SourceGate:
    """Per key, the publisher a stage follows (the module docstring's rules); thread-safe.

    `start()` subscribes to the source tokens; `admit_from(key, owner, zid)` is the rule itself, pure but for the
    tokens, so tests can drive it without a bus.
    """

    def __init__(self, prefix: str, hold_s: float = HOLD_S, clock: Callable[[], float] = time.monotonic) -> None:
        self.prefix, self.hold_s, self.clock = prefix, hold_s, clock
        self._lock = threading.Lock()
        self._live: dict[str, str] = {}  # zid -> identity, of the tokens live now
        self._gone: set[str] = set()  # zids whose token went away
        self._followed: dict[str, _Followed] = {}
        self._sub: Any = None

    def start(self, session: zenoh.Session) -> SourceGate:
        self._sub = session.liveliness().declare_subscriber(f"{self.prefix}/{SOURCE}/**", self._on_token,
                                                            history=True)
        return self

    def close(self) -> None:
        if self._sub is not None:
            try:
                self._sub.undeclare()
            except Exception:  # already undeclared with its session
                pass
            self._sub = None

    def _on_token(self, sample: zenoh.Sample) -> None:
        parts = str(sample.key_expr).split("/")
        if len(parts) < 2:
            return
        identity, zid = parts[-2], parts[-1]
        self.token(identity, zid, sample.kind == zenoh.SampleKind.PUT)

    def token(self, identity: str, zid: str, live: bool) -> None:
        """A source token appeared (`live`) or went away."""
        with self._lock:
            if live:
                self._live[zid] = identity
                self._gone.discard(zid)
            else:
                self._live.pop(zid, None)
                self._gone.add(zid)

    def _rank(self, zid: str, owner: str) -> int:
        identity = self._live.get(zid) if zid else None
        if identity is None:
            return 0
        return 2 if identity == owner else 1

    def admit(self, key: str, owner: str, sample: zenoh.Sample) -> bool:
        return self.admit_from(key, owner, source_of(sample))

    def admit_from(self, key: str, owner: str, zid: str) -> bool:
        """Whether a sample of `key` (published by proto's `owner` by right) from session `zid` ("" unknown) is
        taken; a refusal is counted in `info`."""
        now = self.clock()
        with self._lock:
            f = self._followed.get(key)
            if f is None:
                self._followed[key] = _Followed(zid, now)
                return True
            if zid == f.zid:
                f.last_s = now
                return True
            new, old = self._rank(zid, owner), self._rank(f.zid, owner)
            gone = f.zid in self._gone if f.zid else False
            silent = now - f.last_s >= self.hold_s
            if new > old or gone or new == old >= 1 or (silent and new >= old):
                f.zid, f.last_s = zid, now
                f.switches += 1
                return True
            f.foreign += 1
            return False

    def info(self) -> dict[str, dict[str, Any]]:
        """Per key: whom the stage follows (identity, or `unknown` without a token), switches, foreign samples."""
        with self._lock:
            return {k: {"following": self._live.get(f.zid, "unknown") if f.zid else "anonymous",
                        "switches": f.switches, "foreign": f.foreign} for k, f in self._followed.items()}
