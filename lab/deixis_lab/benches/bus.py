"""`deixis bench bus`: what the runtime costs over raw Zenoh, for a 320x240 rgb8 frame and a small message.

Three processes' worth of topology in two: a router (in this process; it routes on Zenoh's own threads), a
pinger here and an echo in a child process, both clients of the router. Latency is half the round trip
ping -> echo -> pong; throughput is what a decoding subscriber here receives per second while the child
publishes as fast as it can. Raw and runtime runs alternate, repeated, and medians are reported, so the
machine's drift does not favour either. The raw path packs a msgpack dict and the echo re-puts the bytes;
the runtime path is what a service does: a typed, validated decode and a typed put. `--secure` adds a third
path, the runtime over the secured profile (a second router with TLS, mutual auth and a deny-by-default
access policy, its own echo), to measure what TLS and the ACL cost.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import tempfile
import threading
import time
from collections.abc import Callable
from typing import Any

import msgpack
import numpy as np
import zenoh

from deixis_proto import CameraFrame, Stamp, StepAck, Topic
from deixis_runtime.bus import Bus
from deixis_runtime.certs import make_certs
from deixis_runtime.config import BusConfig
from deixis_runtime.polling import free_port
from deixis_runtime.router import Router

W, H = 320, 240
KINDS = ("frame", "small")
TOPICS = {
    (kind, d): Topic(f"bench/{kind}/{d}", CameraFrame if kind == "frame" else StepAck, "bench")
    for kind in KINDS
    for d in ("ping", "pong")
}


def _typed(kind: str, seq: int) -> Any:
    stamp = Stamp(seq, seq / 30)
    if kind == "frame":
        return CameraFrame(stamp=stamp, width=W, height=H, encoding="rgb8", data=memoryview(_FRAME))
    return StepAck(stamp=stamp, service="bench", model_step=seq)


def _raw(kind: str, seq: int) -> bytes:
    if kind == "frame":
        return msgpack.packb({"seq": seq, "t": seq / 30, "shape": [H, W, 3], "dtype": "u1", "data": _FRAME})
    return msgpack.packb({"seq": seq, "t": seq / 30, "service": "bench", "model_step": seq})


def _raw_decode(kind: str, payload: bytes) -> int:
    d = msgpack.unpackb(payload)
    if kind == "frame":
        np.frombuffer(d["data"], np.uint8).reshape(d["shape"])
    return d["seq"]


_FRAME = np.random.default_rng(0).integers(0, 255, (H, W, 3), np.uint8).tobytes()


BENCH_IDENTITY = "bench"


def _bus_config(endpoint: str, certs_dir: str | None) -> BusConfig:
    if certs_dir is None:
        return BusConfig(connect=(endpoint,))
    return BusConfig(connect=(endpoint,), secure=True, certs_dir=certs_dir, identity=BENCH_IDENTITY)


def _echo(endpoint: str, conn, certs_dir: str | None = None) -> None:
    bus = Bus.open(_bus_config(endpoint, certs_dir), "bench-echo")
    try:
        pubs = {k: bus.publisher(TOPICS[(k, "pong")]) for k in KINDS}
        raw_pubs = {k: bus.session.declare_publisher(f"deixis/bench/raw/{k}/pong") for k in KINDS}
        def echo(raw_pub: zenoh.Publisher) -> Callable[[zenoh.Sample], None]:
            return lambda s: raw_pub.put(s.payload.to_bytes())

        for k in KINDS:
            bus.subscribe(TOPICS[(k, "ping")], pubs[k].put)
            bus.session.declare_subscriber(f"deixis/bench/raw/{k}/ping", echo(raw_pubs[k]))
        conn.send("ready")
        while True:
            cmd = conn.recv()
            if cmd[0] == "quit":
                break
            _, path, kind, n = cmd
            if path == "raw":
                for i in range(n):
                    raw_pubs[kind].put(_raw(kind, i))
            else:
                for i in range(n):
                    pubs[kind].put(_typed(kind, i))
            conn.send("sent")
    finally:
        bus.close()


def _latency(bus: Bus, path: str, kind: str, n: int, warmup: int) -> list[float]:
    got = threading.Event()
    if path == "raw":
        pub = bus.session.declare_publisher(f"deixis/bench/raw/{kind}/ping")
        def on_pong(s: zenoh.Sample) -> None:
            _raw_decode(kind, s.payload.to_bytes())
            got.set()

        sub = bus.session.declare_subscriber(f"deixis/bench/raw/{kind}/pong", on_pong)
        send = lambda i: pub.put(_raw(kind, i))  # noqa: E731
    else:
        typed = bus.publisher(TOPICS[(kind, "ping")])
        sub = bus.subscribe(TOPICS[(kind, "pong")], lambda _m: got.set())
        send = lambda i: typed.put(_typed(kind, i))  # noqa: E731
    time.sleep(0.3)  # let the declarations reach the router before the first ping
    out = []
    for i in range(n + warmup):
        got.clear()
        t0 = time.perf_counter()
        send(i)
        if not got.wait(2.0):
            continue
        if i >= warmup:
            out.append((time.perf_counter() - t0) / 2)
    sub.undeclare()
    return out


def _throughput(bus: Bus, conn, path: str, kind: str, n: int) -> dict[str, float]:
    stamps: list[float] = []
    if path == "raw":
        def on_pong(s: zenoh.Sample) -> None:
            _raw_decode(kind, s.payload.to_bytes())
            stamps.append(time.perf_counter())

        sub = bus.session.declare_subscriber(f"deixis/bench/raw/{kind}/pong", on_pong)
    else:
        sub = bus.subscribe(TOPICS[(kind, "pong")], lambda _m: stamps.append(time.perf_counter()))
    time.sleep(0.3)
    stamps.clear()
    conn.send(("burst", path, kind, n))
    conn.recv()
    deadline = time.monotonic() + 10
    while len(stamps) < n and time.monotonic() < deadline:
        time.sleep(0.01)
    sub.undeclare()
    span = stamps[-1] - stamps[0] if len(stamps) > 1 else float("nan")
    return {"msgs_per_s": (len(stamps) - 1) / span if span > 0 else 0.0, "received": len(stamps), "sent": n}


def bench(argv: list[str]) -> dict[str, Any]:
    ap = argparse.ArgumentParser(prog="deixis bench bus")
    ap.add_argument("--round-trips", type=int, default=500,
                    help="ping-pong round trips per latency figure (latency: half of one)")
    ap.add_argument("--burst-small", type=int, default=20000,
                    help="small messages the echo publishes per throughput figure")
    ap.add_argument("--burst-frames", type=int, default=1000,
                    help="320x240 rgb8 frames the echo publishes per throughput figure")
    ap.add_argument("--repeats", type=int, default=3, help="interleaved repetitions; medians are reported")
    ap.add_argument("--secure", action="store_true", help="also the runtime over TLS + access control")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        return _run(a, tmp)


def _run(a: argparse.Namespace, tmp: str) -> dict[str, Any]:
    endpoints = {"raw": f"tcp/127.0.0.1:{free_port()}"}
    endpoints["runtime"] = endpoints["raw"]
    routers = [Router((endpoints["raw"],))]
    certs: dict[str, str | None] = {"raw": None, "runtime": None}
    if a.secure:
        make_certs(tmp, [BENCH_IDENTITY])
        endpoints["tls"], certs["tls"] = f"tls/127.0.0.1:{free_port()}", tmp
        grants = {BENCH_IDENTITY: {"put": ["deixis/bench/**"], "declare_subscriber": ["deixis/bench/**"]}}
        routers.append(Router((endpoints["tls"],), certs_dir=tmp, identities=[], grants=grants))
    ctx = mp.get_context("spawn")
    conns, procs = {}, []
    for path in ("runtime", "tls") if a.secure else ("runtime",):
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_echo, args=(endpoints[path], child, certs[path]), daemon=True)
        proc.start()
        conns[path], conns["raw" if path == "runtime" else path] = parent, parent
        procs.append((parent, proc))
    paths = list(conns)
    result: dict[str, Any] = {"frame_bytes": len(_raw("frame", 0)), "small_bytes": len(_raw("small", 0))}
    try:
        for parent, _ in procs:
            parent.recv()
        for kind in KINDS:
            runs: dict[str, list[dict[str, float]]] = {p: [] for p in paths}
            for rep in range(a.repeats):  # interleaved, the order alternating, so drift hits every path alike
                for path in paths if rep % 2 == 0 else paths[::-1]:
                    bus = Bus.open(_bus_config(endpoints[path], certs[path]), f"bench-{path}")
                    try:
                        typed = "raw" if path == "raw" else "runtime"
                        lat = np.array(_latency(bus, typed, kind, a.round_trips, 50)) * 1e6
                        burst = a.burst_frames if kind == "frame" else a.burst_small
                        thr = _throughput(bus, conns[path], typed, kind, burst)
                    finally:
                        bus.close()
                    runs[path].append({"latency_p50_us": float(np.percentile(lat, 50)),
                                       "latency_p99_us": float(np.percentile(lat, 99)),
                                       "throughput_msgs_per_s": thr["msgs_per_s"],
                                       "lost": thr["sent"] - thr["received"]})
            entry: dict[str, Any] = {
                path: {k: float(np.median([r[k] for r in rs])) for k in rs[0]} for path, rs in runs.items()
            }
            entry["ratio_latency_p50"] = entry["runtime"]["latency_p50_us"] / entry["raw"]["latency_p50_us"]
            entry["ratio_latency_p99"] = entry["runtime"]["latency_p99_us"] / entry["raw"]["latency_p99_us"]
            entry["ratio_throughput"] = entry["raw"]["throughput_msgs_per_s"] / max(
                entry["runtime"]["throughput_msgs_per_s"], 1e-9)
            if "tls" in entry:  # what the secured profile costs over the plain runtime
                entry["tls_ratio_latency_p50"] = entry["tls"]["latency_p50_us"] / entry["runtime"]["latency_p50_us"]
                entry["tls_ratio_throughput"] = entry["runtime"]["throughput_msgs_per_s"] / max(
                    entry["tls"]["throughput_msgs_per_s"], 1e-9)
            result[kind] = entry
        result["repeats"] = a.repeats
        result["goal"] = "runtime costs at most 1.3x raw Zenoh (ratios: latency runtime/raw, throughput raw/runtime)"
    finally:
        for parent, proc in procs:
            parent.send(("quit",))
            proc.join(5)
        for router in routers:
            router.close()
    return result
