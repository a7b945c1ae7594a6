"""Pairs the edge and flow features of one camera frame by its stamp's key, (trial, seq).

Why: the edge and flow messages of a frame travel separately and may arrive in either order, so the service
must wait for both halves before it answers that frame, exactly once. A frame whose flow never comes (lost, or a
features stage that skipped it) is still answered, from its edges alone, once it is `max_wait_s` old or newer
frames have overtaken it; a flow half without its edges is dropped when it goes stale.

Why the trial in the key: "seq went back to 0" is not a trial boundary one can trust (a missed frame 0 made
the old rule take a whole trial for resends of the last one's frames and drop it). The stamp carries its trial,
so the state is keyed on (trial, seq): a half of an older trial than the current one is dropped and counted
(`stale_trial`), never logged line by line; a half of a newer trial answers what was pending of the old trial
from its edges alone and forgets the old trial's record of answered frames.

A source that restarts (robot_sim started anew per scenario, or after a crash) counts its trials from 0 again.
When it says so (a new `Stamp.run`), the new run's trial starts at once and stragglers of the old run are
stale. For a source that gives no run id:
Late halves of an older trial come one or two at a time, so when `restart_after` halves in a row all belong to
one older trial, that trial is taken as the current one (`restarts`, one log line) and those halves are paired,
not lost. Pure: no bus, a clock passed in,
thread-safe, because the two subscriptions call back on different threads.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass
from typing import Any

from deixis_proto import SourceRuns
from deixis_runtime.ratelog import RateLimitedLog

Key = tuple[int, int]  # (trial, seq), as `Stamp.key`
log = logging.getLogger(__name__)


@dataclass
class Pair:
    """One frame's halves: `edges` is the EdgeFeatures message; `flow` the FlowFeatures message or None."""

    key: Key
    edges: Any
    flow: Any
    complete: bool

    @property
    def trial(self) -> int:
        return self.key[0]

    @property
    def seq(self) -> int:
        return self.key[1]


class Pairer:
    """Collects halves by (trial, seq); `add_*` and `expire` return the frames that are ready, oldest first."""

    def __init__(self, max_wait_s: float = 0.5, max_pending: int = 64, restart_after: int = 8) -> None:
        if max_wait_s <= 0 or max_pending < 1 or restart_after < 1:
            raise ValueError("max_wait_s must be > 0, max_pending >= 1 and restart_after >= 1")
        self.notes = RateLimitedLog(log)  # a run or a restart once per period: forged stamps make no flood
        self.restart_after = restart_after
        self.max_wait_s = max_wait_s
        self.max_pending = max_pending
        self.trial = -1  # the current trial: the newest seen
        self._edges: dict[int, tuple[float, Any]] = {}  # by seq, within the current trial
        self._flow: dict[int, tuple[float, Any]] = {}
        self._done: set[int] = set()
        self._lock = threading.Lock()
        self.unpaired_flow = 0
        self.edges_only = 0
        self.duplicates = 0
        self.stale_trial = 0
        self.trial_jumps = 0
        self.trials = 0
        self.restarts = 0
        self._stale_run: list[tuple[bool, Key, Any, float]] = []  # halves in a row of one older trial
        self.source_runs = SourceRuns()
        self.newest_t = float("-inf")  # the newest stamp time seen of the current trial (a pause's yardstick)

    def _enter(self, trial: int) -> tuple[bool, list[Pair]]:
        """(whether a half of `trial` is taken, the old trial's frames answered if `trial` starts a new one)."""
        if trial < self.trial:
            self.stale_trial += 1
            return False, []
        self._stale_run.clear()
        if trial == self.trial:
            return True, []
        return True, self._switch(trial)

    def _switch(self, trial: int) -> list[Pair]:
        """Make `trial` the current one: the old trial's pending edges answered alone, its record forgotten."""
        out = [Pair((self.trial, s), edges, None, False) for s, (_, edges) in sorted(self._edges.items())]
        self.edges_only += len(out)
        self._edges.clear()
        self._flow.clear()
        self._done.clear()
        self.trial = trial
        self.trials += 1
        self.newest_t = float("-inf")
        return out

    def add_edges(self, key: Key, msg: Any, now_s: float) -> list[Pair]:
        with self._lock:
            taken, out = self._enter_run(key, msg)
            return out if not taken else out + self._follow_restart(self._add(key, msg, now_s, is_edges=True))

    def add_flow(self, key: Key, msg: Any, now_s: float) -> list[Pair]:
        with self._lock:
            taken, out = self._enter_run(key, msg)
            return out if not taken else out + self._follow_restart(self._add(key, msg, now_s, is_edges=False))

    def _enter_run(self, key: Key, msg: Any) -> tuple[bool, list[Pair]]:
        """A source that says its run (Stamp.run) restarts exactly: a new run starts its trial afresh (even one of
        the same number), a straggler of a retired run is stale. Without a run id the 8-halves rule follows it."""
        stamp = getattr(msg, "stamp", None)
        verdict = self.source_runs.see(int(getattr(stamp, "run", 0) or 0), int(key[0]))
        if verdict == "same":
            return True, []
        if verdict == "stale":
            self.stale_trial += 1
            return False, []
        if verdict == "jump":  # a trial id no source counts to (proto's MAX_TRIAL_JUMP): refused, counted
            self.trial_jumps += 1
            return False, []
        self.restarts += 1
        self._stale_run.clear()
        self.notes.log(logging.INFO, "run", f"the source started a new run: following it from trial {int(key[0])} "
                  f"({self.restarts} restarts so far)")
        return True, self._switch(int(key[0]))

    def _follow_restart(self, out: list[Pair]) -> list[Pair]:
        """After `restart_after` halves in a row of one older trial: take it as current, pair those halves."""
        if len(self._stale_run) < self.restart_after:
            return out
        run, self._stale_run = self._stale_run, []
        self.notes.warning("restart", f"trial went back from {self.trial} to {run[0][1][0]} for {len(run)} halves in a "
                                 f"row: the source restarted; following it")
        self.restarts += 1
        self.stale_trial -= len(run)
        out += self._switch(run[0][1][0])
        for is_edges, key, msg, now_s in run:
            out += self._add(key, msg, now_s, is_edges)
        return out

    def _add(self, key: Key, msg: Any, now_s: float, is_edges: bool) -> list[Pair]:
        trial, seq = int(key[0]), int(key[1])
        mine, other = (self._edges, self._flow) if is_edges else (self._flow, self._edges)
        taken, out = self._enter(trial)
        if not taken:
            if self._stale_run and self._stale_run[0][1][0] != trial:
                self._stale_run.clear()
            self._stale_run.append((is_edges, (trial, seq), msg, now_s))
            return out
        t = getattr(getattr(msg, "stamp", None), "sim_time_s", None)
        if t is not None and t > self.newest_t:
            self.newest_t = t
        if seq in self._done or seq in mine:
            self.duplicates += 1
            return out
        if seq in other:
            _, half = other.pop(seq)
            edges, flow = (msg, half) if is_edges else (half, msg)
            return [*out, self._finish(Pair((trial, seq), edges, flow, True)), *self._expire(now_s)]
        mine[seq] = (now_s, msg)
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
                out.append(self._finish(Pair((self.trial, seq), edges, None, False)))
        for seq in sorted(self._flow):
            t, _ = self._flow[seq]
            if now_s - t >= self.max_wait_s or newest - seq >= self.max_pending:
                del self._flow[seq]
                self.unpaired_flow += 1
        return out
