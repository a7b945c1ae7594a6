"""The fault drills: what is done to a running system from outside, and what is measured of its recovery.

Why apart from the probe: each drill is one fault (a SIGKILL, a frozen consumer, a flood of bad payloads, a
long run) and one figure against the recovery goals (liveliness back within 3 s of a crash, the pipeline within
5 s of a router restart, every rejection counted, RSS growth under 5 %). Like the probe, it imports nothing of
deixis: bad payloads are built from the contract's conventions and from real payloads captured off the bus.
"""

from __future__ import annotations

import math
import os
import random
import signal
import threading
import time
from typing import Any

import msgpack

from deixis_lab.faults.probe import OUTPUTS, PREFIX, Probe, System, poll, tree_rss_kb

# Every key a service subscribes to, and who is expected to count a bad payload on it: the drills judge from
# outside, so they name these apart; tests/runtime/test_dataflow.py checks each against the declared dataflow.
SUBSCRIBED = {
    "camera/left": ("perception", "features", "viewer"),
    "objects": ("fields", "viewer"),
    "features/edges": ("gesture_nets", "viewer"),
    "features/flow": ("gesture_nets", "viewer"),
    "pointing": ("fields", "viewer"),
    "attention/saccade": ("robot_sim", "viewer"),
    "attention/ack": ("robot_sim",),
    "eyes/state": ("viewer", "fields"),
    "scene/truth": ("viewer",),
    "fields/activation": ("viewer",),
}
# Which output shows that a restarted service answers again.
ANSWERS = {"robot_sim": "camera/left", "perception": "objects",
           "features": "features/edges", "gesture_nets": "pointing", "fields": "fields/activation"}


def _recovered(probe: Probe, name: str, old_pid: int) -> bool:
    if name not in probe.alive():
        return False
    info = probe.infos().get(name, {})
    return bool(info.get("pid")) and info["pid"] != old_pid


def kill_service(system: System, probe: Probe, name: str, timeout_s: float = 30.0) -> dict[str, Any]:
    """SIGKILL one service; seconds until its liveliness token is back from a new process, until its ready token
    is (it says it answers: liveliness is not readiness), and until its output flows again."""
    pid = system.children()[name]
    t0 = time.monotonic()
    os.kill(pid, signal.SIGKILL)
    poll(lambda: name not in probe.alive(), 5.0, 0.02)
    back = poll(lambda: _recovered(probe, name, pid), timeout_s, 0.05)
    alive_s = time.monotonic() - t0 if back else None
    ready_s = None
    if back and poll(lambda: name in probe.ready(), timeout_s, 0.05):
        ready_s = time.monotonic() - t0
    answer_s = None
    if back and name in ANSWERS and poll(lambda: probe.fresh_since(t0, (ANSWERS[name],)), timeout_s, 0.05):
        answer_s = time.monotonic() - t0
    return {"service": name, "liveliness_s": _r(alive_s), "ready_s": _r(ready_s), "answers_s": _r(answer_s)}


def kill_router(system: System, probe: Probe, names: set[str], timeout_s: float = 40.0) -> dict[str, Any]:
    """SIGKILL the router; seconds until every service is alive again, ready again, and every output flows."""
    pid = system.children()["router"]
    t0 = time.monotonic()
    os.kill(pid, signal.SIGKILL)
    poll(lambda: not probe.alive(), 5.0, 0.02)  # the probe has seen the loss: what comes now is new
    t_lost = time.monotonic()
    back = poll(lambda: names <= probe.alive(), timeout_s, 0.05)
    alive_s = time.monotonic() - t0 if back else None
    ready_s = time.monotonic() - t0 if back and poll(lambda: names <= probe.ready(), timeout_s, 0.05) else None
    flows = poll(lambda: probe.fresh_since(t_lost, OUTPUTS), timeout_s, 0.05)
    pipeline_s = time.monotonic() - t0 if flows else None
    return {"liveliness_s": _r(alive_s), "ready_s": _r(ready_s), "pipeline_s": _r(pipeline_s),
            "restarts_logged": system.log_count("exited with")}


def stop_cont(system: System, probe: Probe, name: str, pause_s: float = 2.0, timeout_s: float = 20.0
              ) -> dict[str, Any]:
    """SIGSTOP a consumer for `pause_s`, SIGCONT it; whether it is the same process, and when it answers again."""
    pid = system.children()[name]
    os.kill(pid, signal.SIGSTOP)
    threading.Event().wait(pause_s)  # the fault itself lasts pause_s
    t0 = time.monotonic()
    os.kill(pid, signal.SIGCONT)
    answered = poll(lambda: probe.fresh_since(t0, (ANSWERS[name],)), timeout_s, 0.05)
    return {"service": name, "paused_s": pause_s, "answers_s": _r(time.monotonic() - t0 if answered else None),
            "same_process": system.children().get(name) == pid}


def _bad_payloads(real: bytes | None, rng: random.Random) -> list[tuple[str, bytes]]:
    """Payloads no decoder may accept: random bytes, truncation, wrong types, NaN/inf, a future version."""
    base: dict[str, Any] = {"v": 3, "stamp": {"seq": 1, "sim_time_s": 0.0, "trial": 0}}
    if real is not None:
        try:
            decoded = msgpack.unpackb(real)
            base = decoded if isinstance(decoded, dict) else base
        except Exception:
            pass
    raw = real or msgpack.packb(base)
    out = [("random", bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 64))) + b"\xc1"),
           ("truncated", raw[: max(1, len(raw) // 2)] if len(raw) > 2 else b"\x85"),
           ("not_a_map", msgpack.packb([1, 2, 3])),
           ("wrong_type", msgpack.packb({**base, "stamp": "yesterday"})),
           ("nan", msgpack.packb({**base, "stamp": {**base.get("stamp", {}), "sim_time_s": math.nan}})),
           ("inf", msgpack.packb({**base, "stamp": {**base.get("stamp", {}), "sim_time_s": math.inf}})),
           ("future_version", msgpack.packb({**base, "v": 99})),
           ("no_version", msgpack.packb({k: v for k, v in base.items() if k != "v"}))]
    return out


def _counts(probe: Probe) -> dict[tuple[str, str], tuple[int, int]]:
    """(service, key) -> (rejected, skipped)."""
    out = {}
    for name, info in probe.infos().items():
        for key, c in (info.get("counters") or {}).items():
            out[(name, key)] = (c.get("rejected", 0), c.get("skipped", 0))
    return out


def fuzz(system: System, probe: Probe, gap_s: float = 0.03, seed: int = 0) -> dict[str, Any]:
    """Every kind of bad payload on every subscribed key; per (key, subscriber) what was counted, and whether any
    process died (its pid changed)."""
    rng = random.Random(seed)
    pids = system.children()
    before = _counts(probe)
    sent: dict[str, int] = {}
    for key in SUBSCRIBED:
        for _kind, payload in _bad_payloads(probe.samples.get(f"{PREFIX}/{key}"), rng):
            probe.put(key, payload)
            sent[key] = sent.get(key, 0) + 1
            threading.Event().wait(gap_s)  # paced, so that newest-only consumers decode (not skip) each one

    def counted() -> dict[str, dict[str, int]]:
        after = _counts(probe)
        table: dict[str, dict[str, int]] = {}
        for key, subs in SUBSCRIBED.items():
            full = f"{PREFIX}/{key}"
            for svc in subs:
                if (svc, full) not in after:
                    continue  # not subscribed in this configuration (e.g. acks outside lock-step)
                r0, s0 = before.get((svc, full), (0, 0))
                r1, s1 = after[(svc, full)]
                table.setdefault(key, {})[svc] = (r1 - r0) + (s1 - s0)
        return table

    def complete() -> dict[str, dict[str, int]] | None:
        t = counted()
        return t if t and all(n >= sent[k] for k, subs in t.items() for n in subs.values()) else None

    table = poll(complete, 10.0, 0.25) or counted()
    missing = {k: {s: n for s, n in subs.items() if n < sent[k]} for k, subs in table.items()}
    return {"sent_per_key": sent, "counted": table, "short": {k: v for k, v in missing.items() if v},
            "died": sorted(n for n, p in pids.items() if system.children().get(n) != p)}


def soak(system: System, seconds: float, period_s: float = 5.0, warmup_s: float | None = None) -> dict[str, Any]:
    """RSS of every process (with its own children) over `seconds`: growth from the end of the warm-up (a tenth,
    at least 10 s) to the end, in % of the warm-up figure."""
    warmup_s = min(seconds / 2, max(10.0, seconds / 10)) if warmup_s is None else warmup_s
    t0 = time.monotonic()
    first: dict[str, int] = {}
    samples: dict[str, list[int]] = {}
    tick = threading.Event()
    while True:
        now = time.monotonic() - t0
        for name, pid in system.children().items():
            kb = tree_rss_kb(pid)  # with its own children (the viewer's Rerun server)
            samples.setdefault(name, []).append(kb)
            if now >= warmup_s and name not in first:
                first[name] = kb
        if now >= seconds:
            break
        tick.wait(min(period_s, max(0.0, seconds - now)))
    rows = {}
    for name, series in samples.items():
        start = first.get(name) or series[0]
        rows[name] = {"rss_start_mb": round(start / 1024, 1), "rss_end_mb": round(series[-1] / 1024, 1),
                      "rss_max_mb": round(max(series) / 1024, 1),
                      "growth_pct": round(100.0 * (series[-1] - start) / start, 2) if start else None}
    return {"seconds": round(seconds, 1), "warmup_s": round(warmup_s, 1), "processes": rows}


def _r(x: float | None) -> float | None:
    return None if x is None else round(x, 3)
