"""A plain Zenoh + msgpack client that watches the live loop for a while and judges it: prints one JSON line.

Why its own process and only `zenoh` + `msgpack`: it runs "on a host" (`ip netns exec NS python ...`) and
judges the deployment the way an operator's own tool would, by the wire contract (proto/README.md) alone:

    python two_hosts_watch.py --connect tls/10.231.20.1:7447 --certs CERTS --identity operator --seconds 120

It subscribes to robot_sim's eye state (`eyes/state`) and ground truth (`scene/truth`) and the fields'
saccades, and queries every service's info (`info/*`) at the start, every `--every-s` and at the end. Per trial
that began and ended inside the window (its frame 0 and a later trial's frame 0 seen): the first eye movement
(the first frame the eyes are not settled), where it settled (the next settled frame) and that frame's
SceneTruth.gaze_to_ball_deg; the first saccade went to the ball when that is at most `--ball-deg` (5).
Times are wall-clock (time.time()).
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time

import msgpack
import zenoh


def _open(connect: str, certs: str | None, identity: str, deadline: float) -> zenoh.Session:
    cfg = zenoh.Config()
    cfg.insert_json5("mode", json.dumps("client"))
    cfg.insert_json5("connect/endpoints", json.dumps([connect]))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    if certs:  # mutual TLS with a certificate of the deployment's CA (Zenoh's own keys)
        cfg.insert_json5("transport/link/tls", json.dumps({
            "root_ca_certificate": f"{certs}/ca.pem", "enable_mtls": True,
            "connect_certificate": f"{certs}/{identity}.pem", "connect_private_key": f"{certs}/{identity}.key"}))
    while True:
        try:
            return zenoh.open(cfg)
        except Exception:  # zenoh.ZError: the router not up yet
            if time.time() > deadline:
                raise
            time.sleep(0.5)


def _info(session: zenoh.Session, prefix: str) -> dict:
    rows = {}
    for reply in session.get(f"{prefix}/info/*", payload=msgpack.packb({}), timeout=5.0):
        if reply.ok is not None:
            try:
                row = msgpack.unpackb(reply.ok.payload.to_bytes(), raw=False)
            except Exception:
                continue
            if isinstance(row, dict) and "name" in row:
                rows[row["name"]] = row
    return {"t": time.time(), "services": rows}


def judge(trials: dict, ball_deg: float) -> list[dict]:
    """One row per trial seen whole (frame 0 seen, and a later trial begun): frames, eye movements, the first
    movement's landing error, whether the eyes were ever settled on the ball."""
    out = []
    ids = sorted(trials)
    for k in ids:
        t = trials[k]
        if 0 not in t["truth"] or not any(j > k for j in ids):
            continue  # began before the window or still running at its end
        seqs = sorted(set(t["truth"]) & set(t["gaze"]))
        moves, landing, moving = 0, None, False
        on_ball = False
        for s in seqs:
            settled = t["gaze"][s]
            err = t["truth"][s]
            if not settled and not moving:
                moving = True
                moves += 1
            elif settled and moving:
                moving = False
                if landing is None:
                    landing = err
            if settled and err is not None and err <= ball_deg:
                on_ball = True
        out.append({"trial": k, "frames": len(t["truth"]), "saccades_sent": t["saccades"], "eye_movements": moves,
                    "first_landing_deg": landing,
                    "first_to_ball": landing is not None and landing <= ball_deg, "ever_on_ball": on_ball})
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--connect", required=True)
    p.add_argument("--prefix", default="deixis")
    p.add_argument("--certs", default=None)
    p.add_argument("--identity", default="operator")
    p.add_argument("--seconds", type=float, default=120.0)
    p.add_argument("--every-s", type=float, default=15.0)
    p.add_argument("--ball-deg", type=float, default=5.0)
    a = p.parse_args(argv)

    lock = threading.Lock()
    trials: dict[int, dict] = {}
    counts = {"truth": 0, "gaze": 0, "saccade": 0, "bad": 0}

    def trial(k: int) -> dict:
        return trials.setdefault(k, {"truth": {}, "gaze": {}, "saccades": 0})

    def on(kind: str):
        def handle(sample: zenoh.Sample) -> None:
            try:
                msg = msgpack.unpackb(sample.payload.to_bytes(), raw=False)
                st = msg["stamp"]
                k, seq = int(st["trial"]), int(st["seq"])
            except Exception:
                with lock:
                    counts["bad"] += 1
                return
            with lock:
                counts[kind] += 1
                if kind == "truth":
                    trial(k)["truth"][seq] = msg.get("gaze_to_ball_deg")
                elif kind == "gaze":
                    trial(k)["gaze"][seq] = bool(msg.get("settled", True))
                else:
                    trial(k)["saccades"] += 1
        return handle

    session = _open(a.connect, a.certs, a.identity, time.time() + 60)
    try:
        infos = [_info(session, a.prefix)]
        start = time.time()
        for kind, key in (("truth", "scene/truth"), ("gaze", "eyes/state"), ("saccade", "attention/saccade")):
            session.declare_subscriber(f"{a.prefix}/{key}", on(kind))
        while time.time() - start < a.seconds:
            time.sleep(min(a.every_s, max(0.0, a.seconds - (time.time() - start))))
            infos.append(_info(session, a.prefix))
        end = time.time()
    finally:
        session.close()  # before exit: callback subscribers otherwise hang the interpreter at exit
    with lock:
        rows = judge(trials, a.ball_deg)
        out = {"start_t": start, "end_t": end, "counts": dict(counts), "trials": rows, "infos": infos,
               "imported_project": sorted(m for m in sys.modules if m.startswith("deixis"))}
    print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
