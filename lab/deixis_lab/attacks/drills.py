"""The attacks an outside tester ran against a live system, as drills: forged stamps, crash payloads, the
viewer's ports, and `kill -9` of the supervisor.

Why drills and not only tests: each attack found a hole once (a stamp that stalled the fields for good, payloads
that crashed the viewer, a data port any client could read, orphans holding the port), and the tests that
closed them run the services in-process or one at a time. These rerun each attack as it was run, on a whole
`deixis up`, from a plain Zenoh + msgpack client (like the fault drills, this imports nothing of deixis), and report
what the tester measured, so `deixis bench attacks` puts each figure beside the one found before.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from typing import Any

import msgpack

from deixis_lab.faults.probe import PREFIX, Probe, System, poll, rss_kb

CAMERA = "camera/left"
ANSWER = "fields/activation"  # what fields publishes for each frame it integrates


def capture(probe: Probe, key: str, timeout_s: float = 30.0) -> dict[str, Any]:
    """One real message of `key`, decoded as a plain map (the template every forged payload starts from)."""
    got: list[bytes] = []
    sub = probe.session.declare_subscriber(f"{PREFIX}/{key}", lambda s: got.append(s.payload.to_bytes()))
    try:
        if not poll(lambda: got, timeout_s, 0.05):
            raise TimeoutError(f"no {key} message within {timeout_s:g} s")
    finally:
        sub.undeclare()
    return dict(msgpack.unpackb(got[0]))


def arrivals(probe: Probe, key: str, seconds: float) -> int:
    """How many messages of `key` arrive in the next `seconds`."""
    n = [0]
    sub = probe.session.declare_subscriber(f"{PREFIX}/{key}", lambda _s: n.__setitem__(0, n[0] + 1))
    try:
        threading.Event().wait(seconds)
    finally:
        sub.undeclare()
    return n[0]


def forged_stamp(probe: Probe) -> dict[str, Any]:
    """One camera frame stamped trial 2**62, seq 0, run 0 on the plain bus; fields' answers before and after.
    Found before: fields' answers went from 97 in 5 s to 0 in the 15 s after, and stayed there."""
    frame = capture(probe, CAMERA)
    frame["stamp"] = {**frame["stamp"], "trial": 2**62, "seq": 0, "run": 0}
    before = arrivals(probe, ANSWER, 5.0)
    probe.put(CAMERA, msgpack.packb(frame))
    after = arrivals(probe, ANSWER, 15.0)
    return {"answers_5s_before": before, "answers_15s_after": after, "held": after > 0}


def crash_payloads(system: System, probe: Probe) -> dict[str, Any]:
    """The payloads that crashed or flooded a service once: seq 2**64 - 1 on every key seen, a saccade at 1e308
    rad, an 8x6 frame with its ahead point far outside it, an object list of 100,000 entries. Which processes
    died, how many traceback lines the system logged, the viewer's memory before and after."""
    frame = capture(probe, CAMERA)
    version = frame.get("v", 3)
    pids = system.children()
    viewer_kb = rss_kb(pids["viewer"]) if "viewer" in pids else None
    mark = len(system.lines)
    sent: dict[str, int] = {}

    def put(kind: str, key: str, payload: dict[str, Any]) -> None:
        with contextlib.suppress(Exception):
            probe.put(key, msgpack.packb(payload))
            sent[kind] = sent.get(kind, 0) + 1
        threading.Event().wait(0.03)

    templates = {CAMERA: frame}
    for full, raw in list(probe.samples.items()):
        with contextlib.suppress(Exception):
            decoded = msgpack.unpackb(raw)
            if isinstance(decoded, dict) and isinstance(decoded.get("stamp"), dict):
                templates[full.removeprefix(PREFIX + "/")] = decoded
    for key, msg in templates.items():
        put("seq_max", key, {**msg, "stamp": {**msg["stamp"], "seq": 2**64 - 1}})
    stamp = frame["stamp"]
    put("saccade_1e308", "attention/saccade", {"v": version, "stamp": stamp, "angle_rad": 1e308, "onset_step": 1})
    small = {**frame, "width": 8, "height": 6, "data": bytes(8 * 6 * 3), "ahead_px": [300.0, 200.0]}
    for _ in range(50):
        put("frame_8x6_far_ahead", CAMERA, small)
    one = {"angle_rad": -2.0, "px": [100.0, 100.0], "area_px": 50.0, "distance_px": 80.0}
    put("objects_100k", "objects", {"v": version, "stamp": stamp, "objects": [one] * 100_000})
    threading.Event().wait(3.0)
    after = system.children()
    new_lines = system.lines[mark:]
    return {"sent": sent,
            "died": sorted(n for n, p in pids.items() if after.get(n) != p),
            "traceback_lines": sum("Traceback" in ln for ln in new_lines),
            "log_lines": len(new_lines),
            "viewer_rss_mb_before": None if viewer_kb is None else round(viewer_kb / 1024, 1),
            "viewer_rss_mb_after": (round(rss_kb(after["viewer"]) / 1024, 1) if "viewer" in after else None)}


def _listening(port: int) -> list[str]:
    """The local addresses of the TCP sockets listening on `port` (/proc/net/tcp and tcp6, state 0A)."""
    out = []
    for table, v6 in (("/proc/net/tcp", False), ("/proc/net/tcp6", True)):
        try:
            rows = open(table).read().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            local, state = row.split()[1], row.split()[3]
            addr, hexport = local.split(":")
            if state != "0A" or int(hexport, 16) != port:
                continue
            if v6:
                out.append("::" if set(addr) == {"0"} else ("::1" if addr.endswith("01000000") else addr))
            else:
                out.append(".".join(str(b) for b in reversed(bytes.fromhex(addr))))
    return out


def viewer_doors(probe: Probe) -> dict[str, Any]:
    """Where the viewer's data (gRPC) and page ports listen. Found before: the page on 0.0.0.0, and the data
    port re-serving the secured bus to anyone who asked (16.9 MB of camera, gaze and truth in 10 s)."""
    info = probe.infos().get("viewer") or {}
    out: dict[str, Any] = {}
    for name, url in (("data", info.get("url")), ("page", info.get("web_url"))):
        if not url:
            out[name] = None
            continue
        port = int(str(url).split("://", 1)[1].split("/", 1)[0].rsplit(":", 1)[1])
        out[name] = {"port": port, "listening_on": sorted(set(_listening(port)))}
    out["loopback_only"] = all(v is None or set(v["listening_on"]) <= {"127.0.0.1", "::1"}
                               for k, v in out.items() if k in ("data", "page"))
    return out


def _alive(pid: int) -> bool:
    try:
        return open(f"/proc/{pid}/stat").read().rpartition(")")[2].split()[0] != "Z"
    except OSError:
        return False


def supervisor_sigkill(services: tuple[str, ...]) -> dict[str, Any]:
    """`kill -9` of `deixis up` itself: what is left running after 20 s, and whether its port is free. Found
    before: the router and six services ran on under PID 1, holding the port."""
    system = System(services)
    try:
        if not poll(lambda: len(system._proc_children(spares=True)) >= len(services) + 1, 120.0, 0.3):
            raise TimeoutError("the system did not start its children within 120 s")
        poll(lambda: len(system._proc_children(spares=True)) >= 2 * len(services) + 1, 60.0, 0.3)
        kids = set(system._proc_children(spares=True).values())
        os.kill(system.proc.pid, signal.SIGKILL)
        system.proc.wait(10)
        t0 = time.monotonic()
        gone = poll(lambda: not any(_alive(k) for k in kids), 20.0, 0.2)
        return {"children": len(kids), "left_running": sorted(k for k in kids if _alive(k)),
                "gone_s": round(time.monotonic() - t0, 2) if gone else None,
                "port_free": poll(lambda: not _port_taken(system.port), 20.0, 0.2) is True}
    finally:
        if system.proc.poll() is None:
            system.proc.kill()


def _port_taken(port: int) -> bool:
    return bool(_listening(port))
