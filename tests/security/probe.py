"""A client run "on a host" (`ip netns exec NS python probe.py ...`): one question, one JSON line on stdout.

Why a separate process: a network namespace belongs to a process, and the test process stays in the host's.
The probes are what a user or an intruder would run: join with or without a certificate, ask the services how
they are (as the operator), or try to move the eyes and change the fields' parameters as someone else.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import zenoh


def _config(endpoint: str, tls: dict | None) -> zenoh.Config:
    c = zenoh.Config()
    c.insert_json5("mode", json.dumps("client"))
    c.insert_json5("connect/endpoints", json.dumps([endpoint]))
    c.insert_json5("scouting/multicast/enabled", "false")
    if tls is not None:
        c.insert_json5("transport/link/tls", json.dumps(tls))
    return c


def join(args: argparse.Namespace) -> dict:
    """Try to join the bus; report whether a session opened (and reached a router)."""
    tls = None
    if args.endpoint.startswith("tls/"):
        tls = {"root_ca_certificate": args.ca}
        if args.cert:
            tls.update(enable_mtls=True, connect_certificate=args.cert, connect_private_key=args.key)
    try:
        s = zenoh.open(_config(args.endpoint, tls))
    except zenoh.ZError as e:
        return {"joined": False, "error": str(e).split(" at /")[0]}
    routers = [str(z) for z in s.info.routers_zid()]
    s.close()
    return {"joined": bool(routers), "routers": routers}


def _bus(args: argparse.Namespace):
    from deixis_runtime import Bus, BusConfig

    cfg = BusConfig(connect=(args.endpoint,), secure=True, certs_dir=args.certs, identity=args.identity,
                    connect_timeout_s=5)
    return Bus.open(cfg, args.identity)


def info(args: argparse.Namespace) -> dict:
    """Every service's info (counters included) by one wildcard query, and a read of the fields' params."""
    from deixis_runtime import BusUnreachable

    try:
        bus = _bus(args)
    except BusUnreachable as e:
        return {"services": {}, "params_replies": 0, "error": str(e)}
    with bus:
        rows = {r["name"]: r for r in bus.query(f"{bus.prefix}/info/*", timeout_s=3.0) if "name" in r}
        params = bus.query(f"{bus.prefix}/fields/params", {}, timeout_s=3.0) if args.params else []
        return {"services": rows, "params_replies": len(params)}


def intrude(args: argparse.Namespace) -> dict:
    """As an authenticated identity that is not fields: command a saccade, and try to set a fields parameter."""
    from deixis_proto import SACCADE, SaccadeCommand, Stamp, encode

    with _bus(args) as bus:
        key = bus.key(SACCADE)
        pub = bus.session.declare_publisher(key)
        for seq in range(args.n):
            pub.put(encode(SaccadeCommand(stamp=Stamp(seq, seq / 30), angle_rad=-0.5, onset_step=1)))
            time.sleep(0.02)
        replies = bus.query(f"{bus.prefix}/fields/params", {"set": {"tau_u": 1.0}}, timeout_s=2.0)
        pub.undeclare()
        return {"sent": args.n, "params_replies": len(replies)}


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="probe")
    p.add_argument("what", choices=["join", "info", "intrude"])
    p.add_argument("--endpoint", required=True)
    p.add_argument("--ca", default="")
    p.add_argument("--cert", default="")
    p.add_argument("--key", default="")
    p.add_argument("--certs", default="")
    p.add_argument("--identity", default="operator")
    p.add_argument("--params", action="store_true")
    p.add_argument("-n", type=int, default=5)
    args = p.parse_args(argv)
    if args.certs and not args.ca:
        args.ca = str(Path(args.certs) / "ca.pem")
    out = {"join": join, "info": info, "intrude": intrude}[args.what](args)
    print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
