"""A client run "on a host" (`ip netns exec NS python probe.py ...`): one question, one JSON line on stdout.

Why a separate process: a network namespace belongs to a process, and the test process stays in the host's.
The probes are what a user or an intruder would run: join with or without a certificate, ask the services how
they are (as the operator), or try to move the eyes and change the fields' parameters as someone else.
"""

from __future__ import annotations

import argparse
import json
import sys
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


def _join(endpoint: str, ca: str, cert: str = "", key: str = "") -> dict:
    tls = None
    if endpoint.startswith("tls/"):
        tls = {"root_ca_certificate": ca}
        if cert:
            tls.update(enable_mtls=True, connect_certificate=cert, connect_private_key=key)
    try:
        s = zenoh.open(_config(endpoint, tls))
    except zenoh.ZError as e:
        return {"joined": False, "error": str(e).split(" at /")[0]}
    routers = [str(z) for z in s.info.routers_zid()]
    s.close()
    return {"joined": bool(routers), "routers": routers}


def join(args: argparse.Namespace) -> dict:
    """Try to join the bus as nobody, over plain TCP, with another CA's certificate, and (the control) as
    `--identity` with ours; report whether each session opened and reached a router."""
    ca, other = args.ca, Path(args.other_certs)
    plain = "tcp/" + args.endpoint.split("/", 1)[1]
    return {
        "no certificate": _join(args.endpoint, ca),
        "plain tcp": _join(plain, ca),
        "another CA's certificate": _join(args.endpoint, ca, str(other / "fields.pem"), str(other / "fields.key")),
        "our certificate": _join(args.endpoint, ca, f"{args.certs}/{args.identity}.pem",
                                 f"{args.certs}/{args.identity}.key"),
    }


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
    """As each authenticated identity in `--identity` (a,b,...): command saccades, try to set a fields parameter."""
    from deixis_proto import SACCADE, SaccadeCommand, Stamp, encode

    out = {}
    for who in args.identity.split(","):
        args.identity = who
        with _bus(args) as bus:
            pub = bus.session.declare_publisher(bus.key(SACCADE))
            for seq in range(args.n):
                pub.put(encode(SaccadeCommand(stamp=Stamp(seq, seq / 30), angle_rad=-0.5, onset_step=1)))
            replies = bus.query(f"{bus.prefix}/fields/params", {"set": {"tau_u": 1.0}}, timeout_s=2.0)
            pub.undeclare()
            out[who] = {"sent": args.n, "params_replies": len(replies)}
    return out


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="probe")
    p.add_argument("what", choices=["join", "info", "intrude"])
    p.add_argument("--endpoint", required=True)
    p.add_argument("--ca", default="")
    p.add_argument("--other-certs", default="", help="a folder of certificates of another CA")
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
