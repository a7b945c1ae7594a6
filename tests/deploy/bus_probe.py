"""A plain Zenoh client that watches a running deixis from outside: counts what crosses the bus, prints JSON.

Why its own process and only `zenoh` + `msgpack`: the compose tier judges the containers the way a user's own
tool would, by the wire contract (proto/README.md) alone. Nothing of the project is imported, and the script
says so in its output (`imported_project`), so a test can hold it to that.

    python bus_probe.py --connect tcp/127.0.0.1:7447 --timeout-s 180 --want frames,pointing,saccades
    python bus_probe.py --connect tls/127.0.0.1:7447 --certs certs --identity operator   # the secured profile

It retries opening the session until the router answers (it may be started before `docker compose up`), then
stops as soon as every wanted stream has been seen (`--min-saccades` of them for saccades; pointing counts
only estimates with a gesture and an angle) and `--min-s` have passed, or at the deadline. Times are
wall-clock (time.time()).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading
import time

import msgpack
import zenoh

STREAMS = {
    "frames": "camera/left",
    "pointing": "pointing",
    "saccades": "attention/saccade",
}


def _open(connect: str, deadline: float, certs: str | None, identity: str) -> zenoh.Session | None:
    cfg = zenoh.Config()
    cfg.insert_json5("mode", json.dumps("client"))
    cfg.insert_json5("connect/endpoints", json.dumps([connect]))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    if certs:  # mutual TLS with a certificate of the deployment's CA (Zenoh's own keys, nothing of deixis)
        cfg.insert_json5("transport/link/tls", json.dumps({
            "root_ca_certificate": f"{certs}/ca.pem", "enable_mtls": True,
            "connect_certificate": f"{certs}/{identity}.pem", "connect_private_key": f"{certs}/{identity}.key"}))
    while time.time() < deadline:
        try:
            return zenoh.open(cfg)
        except Exception:  # zenoh.ZError: no router yet, or (secured) its certificates not made yet
            time.sleep(0.5)  # retry until the deadline
    return None


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--connect", required=True)
    p.add_argument("--prefix", default="deixis")
    p.add_argument("--timeout-s", type=float, default=180.0)
    p.add_argument("--want", default="frames,pointing,saccades")
    p.add_argument("--min-saccades", type=int, default=1)
    p.add_argument("--min-s", type=float, default=0.0, help="listen at least this long after connecting")
    p.add_argument("--certs", default=None, help="folder with ca.pem and IDENTITY.pem/.key: connect over mTLS")
    p.add_argument("--identity", default="operator")
    args = p.parse_args(argv)
    wanted = [w for w in args.want.split(",") if w]
    start = time.time()
    deadline = start + args.timeout_s

    lock = threading.Lock()
    done = threading.Event()
    seen = {name: {"count": 0, "first_t": None, "last_t": None} for name in STREAMS}
    gestures = {"count": 0, "first_t": None}
    saccades: list[dict] = []
    bad: list[str] = []

    def enough() -> bool:
        if connected_t is None or time.time() - connected_t < args.min_s:
            return False
        for w in wanted:
            if w == "pointing" and gestures["count"] == 0:
                return False
            if w == "saccades" and len(saccades) < args.min_saccades:
                return False
            if seen[w]["count"] == 0:
                return False
        return True

    def on(name: str):
        def handle(sample: zenoh.Sample) -> None:
            now = time.time()
            try:
                msg = msgpack.unpackb(sample.payload.to_bytes(), raw=False)
            except Exception as e:  # a payload a plain msgpack decoder cannot read breaks the contract
                with lock:
                    bad.append(f"{name}: {e}")
                return
            with lock:
                s = seen[name]
                s["count"] += 1
                s["first_t"] = s["first_t"] or now
                s["last_t"] = now
                if name == "pointing" and msg.get("gesture") and msg.get("edge_angle_rad") is not None:
                    gestures["count"] += 1
                    gestures["first_t"] = gestures["first_t"] or now
                if name == "saccades":
                    angle = msg.get("angle_rad")
                    if not (isinstance(angle, float) and math.isfinite(angle) and -math.pi < angle < 0):
                        bad.append(f"saccade angle {angle!r}")
                    saccades.append({"t": now, "angle_rad": angle, "onset_step": msg.get("onset_step"),
                                     "trial": (msg.get("stamp") or {}).get("trial")})
                if enough():
                    done.set()
        return handle

    connected_t = None
    session = _open(args.connect, deadline, args.certs, args.identity)
    if session is not None:
        connected_t = time.time()
        try:
            for name, key in STREAMS.items():
                session.declare_subscriber(f"{args.prefix}/{key}", on(name))
            done.wait(max(0.0, deadline - time.time()))
        finally:
            session.close()  # before exit: callback subscribers otherwise hang the interpreter at exit
    with lock:
        out = {
            "start_t": start, "connected_t": connected_t, "complete": enough(), "streams": seen,
            "gestures": gestures, "saccades": saccades, "bad": bad[:20],
            "imported_project": sorted(m for m in sys.modules if m.startswith("deixis")),
        }
    print(json.dumps(out))
    return 0 if out["complete"] else 1


if __name__ == "__main__":
    sys.exit(main())
