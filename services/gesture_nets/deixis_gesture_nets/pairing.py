"""Pairs the edge and flow features of one camera frame by its sequence number.

Why: the edge and flow messages of a frame travel separately and may arrive in either order, so the service
must wait for both halves before it answers that frame, exactly once. A frame whose flow never comes (lost, or a
features stage that skipped it) is still answered, from its edges alone, once it is `max_wait_s` old or newer
frames have overtaken it; a flow half without its edges is dropped when it goes stale. A new trial (seq back to
0 after higher frames, as robot_sim starts each trial) forgets the old trial's frames, answering what was
pending from its edges. Pure: no bus, a clock passed in, thread-safe, because the two subscriptions call back
on different threads.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any


@dataclass
class Pair:
    """One frame's halves: `edges` is the EdgeFeatures message; `flow` the FlowFeatures message or None."""

    seq: int
    edges: Any
    flow: Any
    complete: bool


class Pairer:
    """Collects halves by seq; `add_*` and `expire` return the frames that are ready, oldest first."""

    def __init__(self, max_wait_s: float = 0.5, max_pending: int = 64) -> None:
        if max_wait_s <= 0 or max_pending < 1:
            raise ValueError("max_wait_s must be > 0 and max_pending >= 1")
        self.max_wait_s = max_wait_s
        self.max_pending = max_pending
        self._edges: dict[int, tuple[float, Any]] = {}
        self._flow: dict[int, tuple[float, Any]] = {}
        self._done: set[int] = set()
        self._high = -1
        self._lock = threading.Lock()
        self.unpaired_flow = 0
        self.edges_only = 0
        self.duplicates = 0

    def _new_trial(self, seq: int) -> list[Pair]:
        """Seq back at 0 (or far behind): the old trial's pending edges are answered and its state forgotten."""
        if not (self._high > 0 and (seq == 0 or seq < self._high - self.max_pending)):
            self._high = max(self._high, seq)
            return []
        out = [Pair(s, edges, None, False) for s, (_, edges) in sorted(self._edges.items())]
        self.edges_only += len(out)
        self._edges.clear()
        self._flow.clear()
        self._done.clear()
        self._high = seq
        return out

    def add_edges(self, seq: int, msg: Any, now_s: float) -> list[Pair]:
        with self._lock:
            out = self._new_trial(seq)
            if seq in self._done or seq in self._edges:
                self.duplicates += 1
                return out
            if seq in self._flow:
                _, flow = self._flow.pop(seq)
                return [*out, self._finish(Pair(seq, msg, flow, True)), *self._expire(now_s)]
            self._edges[seq] = (now_s, msg)
            return [*out, *self._expire(now_s)]

    def add_flow(self, seq: int, msg: Any, now_s: float) -> list[Pair]:
        with self._lock:
            out = self._new_trial(seq)
            if seq in self._done or seq in self._flow:
                self.duplicates += 1
                return out
            if seq in self._edges:
                _, edges = self._edges.pop(seq)
                return [*out, self._finish(Pair(seq, edges, msg, True)), *self._expire(now_s)]
            self._flow[seq] = (now_s, msg)
            return [*out, *self._expire(now_s)]

    def expire(self, now_s: float) -> list[Pair]:
        """Frames whose flow is overdue, answered from their edges alone."""
        with self._lock:
            return self._expire(now_s)

    def _finish(self, pair: Pair) -> Pair:
        self._done.add(pair.seq)
        if len(self._done) > 4 * self.max_pending:
            for old in sorted(self._done)[: len(self._done) - 2 * self.max_pending]:
                self._done.discard(old)
        return pair

    def _expire(self, now_s: float) -> list[Pair]:
        out = []
        newest = max([*self._edges, *self._flow], default=-1)
        for seq in sorted(self._edges):
            t, edges = self._edges[seq]
            if now_s - t >= self.max_wait_s or newest - seq >= self.max_pending:
                del self._edges[seq]
                self.edges_only += 1
                out.append(self._finish(Pair(seq, edges, None, False)))
        for seq in sorted(self._flow):
            t, _ = self._flow[seq]
            if now_s - t >= self.max_wait_s or newest - seq >= self.max_pending:
                del self._flow[seq]
                self.unpaired_flow += 1
        return out
