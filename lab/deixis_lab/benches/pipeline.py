"""`deixis bench pipeline`: the whole pipeline in real time at 30 fps, every service its own process.

Measures, per camera frame, the time from the frame reaching the bus to the pointing estimate for that frame
reaching it (both seen by this process, so one clock), and counts frames that never got an estimate (dropped)
and frames each stage answered. robot_sim runs the congruent scenario, looping.
"""

from __future__ import annotations

import argparse
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from deixis_experiment.launcher import ProcessLauncher, wait_live
from deixis_experiment.runner import STAGES
from deixis_proto import CAMERA, EDGES, FLOW, OBJECTS, POINTING, Topic
from deixis_runtime import Bus, BusConfig, Router
from deixis_runtime.polling import free_port


class Clock:
    """Arrival times per topic and frame, keyed by stamp.key, (trial, seq), so looping trials do not collide."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.t: dict[str, dict[tuple[int, int], float]] = {}

    def on(self, topic: str) -> Callable[[Any], None]:
        self.t[topic] = {}

        def record(msg: Any) -> None:
            now = time.perf_counter()
            with self.lock:
                self.t[topic].setdefault(msg.stamp.key, now)

        return record


def bench(argv: list[str]) -> dict[str, Any]:
    ap = argparse.ArgumentParser(prog="deixis bench pipeline")
    ap.add_argument("--seconds", type=float, default=20.0, help="measured wall time")
    ap.add_argument("--warmup-s", type=float, default=3.0, help="wall time run before the measurement starts")
    ap.add_argument("--fps", type=float, default=30.0, help="robot_sim's frame rate (real time)")
    a = ap.parse_args(argv)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = Router((endpoint,))
    logs = Path(tempfile.mkdtemp(prefix="deixis-bench-"))
    launcher = ProcessLauncher(endpoint, logs)
    bus = Bus.open(BusConfig(connect=(endpoint,)), "bench")
    clock = Clock()
    try:
        topics: tuple[Topic[Any], ...] = (CAMERA, OBJECTS, EDGES, FLOW, POINTING)
        for topic in topics:
            bus.subscribe(topic, clock.on(topic.suffix))
        for name in (*STAGES, "fields"):
            launcher.start(name, {})
        wait_live(bus, [*STAGES, "fields"], 90, launcher)
        launcher.start("robot_sim", {"clock": "realtime", "frame_rate_hz": a.fps, "scenario": "congruent", "trials": 0})
        wait_live(bus, ["robot_sim"], 60, launcher)
        time.sleep(a.warmup_s)
        with clock.lock:
            start_keys = set(clock.t[CAMERA.suffix])
        time.sleep(a.seconds)
        time.sleep(0.5)  # let the last frames' answers arrive
        with clock.lock:
            t = {k: dict(v) for k, v in clock.t.items()}
    finally:
        launcher.stop_all()
        bus.close()
        router.close()
    cam = {k: v for k, v in t[CAMERA.suffix].items() if k not in start_keys}
    last = max(cam.values()) - 0.5 if cam else 0
    frames = {k: v for k, v in cam.items() if v <= last}
    lat = np.array([t[POINTING.suffix][k] - v for k, v in frames.items() if k in t[POINTING.suffix]]) * 1e3
    answered = {name: sum(k in t[name] for k in frames) for name in (OBJECTS.suffix, EDGES.suffix, FLOW.suffix,
                                                                       POINTING.suffix)}
    span = (max(frames.values()) - min(frames.values())) if len(frames) > 1 else float("nan")
    return {
        "frames": len(frames),
        "camera_fps": (len(frames) - 1) / span if span == span and span > 0 else None,
        "frame_to_pointing_ms_p50": float(np.percentile(lat, 50)) if lat.size else None,
        "frame_to_pointing_ms_p99": float(np.percentile(lat, 99)) if lat.size else None,
        "frame_to_pointing_ms_max": float(lat.max()) if lat.size else None,
        "dropped_frames": len(frames) - lat.size,
        "answered": answered,
        "goals": "p50 <= 15 ms, p99 <= 40 ms, 0 dropped",
        "logs": str(logs),
    }
