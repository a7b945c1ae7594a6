"""The `deixis` command: router, up, status, service, certs, bench, and the sub-commands services register."""

from __future__ import annotations

import argparse
import importlib.util
import json
import logging
import math
import os
import sys
from pathlib import Path
from typing import Any

from . import registry
from .angles import glue_negative_values
from .certs import OPERATOR, CertsError
from .config import BusConfig, ConfigError, flatten
from .logsetup import setup_logging
from .session import BusUnreachable

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
# The stages that answer robot_sim's frames (what its first trial waits for): named here so that `deixis up`
# imports no service to start; tests/runtime/test_dataflow.py checks them against the declared dataflow.
FRAME_STAGES = ("perception", "features", "gesture_nets", "fields")


def _cmd_router(args: argparse.Namespace) -> int:
    from .launch_options import check_endpoint
    from .router import serve

    setup_logging(args.log_level, "router")
    try:
        listen = tuple(check_endpoint(ep, "--listen") for ep in args.listen.split(","))
    except ConfigError as e:
        sys.stderr.write(f"deixis router: {e}\n")
        return 2
    return serve(listen, args.certs if args.secure else None, args.prefix)


def _cmd_up(args: argparse.Namespace) -> int:
    from .config_check import check_in_child
    from .launch_options import check_endpoint, resolve
    from .supervisor import port_taken, up

    setup_logging(args.log_level, "up")
    # the viewer's ports reach its process as its DEIXIS_VIEWER_* settings (above the config file, below none)
    for flag, var in (("viewer_web_port", "WEB_PORT"), ("viewer_grpc_port", "GRPC_PORT"), ("viewer_bind", "BIND_IP")):
        if getattr(args, flag) is not None:
            os.environ[f"DEIXIS_VIEWER_{var}"] = str(getattr(args, flag))
    known = registry.service_names(include_optional=True)
    services = args.services.split(",") if args.services else registry.service_names()
    unknown = [s for s in services if s not in known]
    if unknown:
        sys.stderr.write(f"deixis up: unknown service(s) {', '.join(unknown)}; known: {', '.join(known)}\n")
        return 2
    try:
        check_endpoint(args.listen, "--listen")
    except ConfigError as e:
        sys.stderr.write(f"deixis up: {e}\n")
        return 2
    if args.config:  # every service's table against its settings, before a router or a service starts
        problem = check_in_child(args.config, services,
                                 ["--bus.connect", args.listen, *(["--bus.secure", "true"] if args.secure else [])])
        if problem:
            sys.stderr.write(f"deixis up: {problem}\n")
            return 2
    try:
        opts = resolve(args.listen, args.secure, args.certs, args.config, services, known, not args.no_router)
    except ConfigError as e:
        sys.stderr.write(f"deixis up: {e}\n")
        return 2
    if not args.no_router and port_taken(opts.endpoint):
        addr = opts.endpoint.split("/", 1)[1]
        sys.stderr.write(
            f"deixis up: {addr} is already taken (a router this did not start?); stop it, pick another "
            f"--listen, or join it with --no-router\n"
        )
        return 2
    delay: dict[str, float] = {}
    if args.spare_delay_s is not None:
        if not (math.isfinite(args.spare_delay_s) and args.spare_delay_s >= 0):
            sys.stderr.write(f"deixis up: --spare-delay-s must be a number >= 0, got {args.spare_delay_s!r}\n")
            return 2
        delay["spare_delay_s"] = args.spare_delay_s
    # robot_sim's first trial waits for the stages started here that answer its frames (its wait_for_stages_s)
    stages = [s for s in FRAME_STAGES if s in services]
    extra = {"robot_sim": ["--stages", ",".join(stages)]} if "robot_sim" in services and stages else {}
    return up(services, opts.endpoint, not args.no_router, extra=extra, config=args.config,
              certs_dir=opts.certs_dir, standby=not args.no_standby, **delay)


def _cmd_status(args: argparse.Namespace) -> int:
    from .status import check, format_rows, status

    try:
        cfg = BusConfig(
            connect=tuple(args.connect.split(",")), connect_timeout_s=args.timeout_s, prefix=args.prefix,
            secure=args.secure, certs_dir=args.certs, identity=args.identity,
        )
    except ValueError as e:
        sys.stderr.write(f"deixis status: --connect: {e}\n")
        return 2
    try:
        if args.check:
            problem = check(cfg, args.check, args.timeout_s)
            if problem:
                sys.stderr.write(f"deixis status: {problem}\n")
                return 1
            print(f"{args.check}: healthy")
            return 0
        rows = status(cfg)
    except (BusUnreachable, ConfigError, CertsError) as e:
        sys.stderr.write(f"deixis status: {e}\n")
        return 3
    print(json.dumps(rows, indent=2) if args.json else format_rows(rows))
    return 0


def _cmd_params(args: argparse.Namespace) -> int:
    from deixis_proto import params_key

    from .bus import Bus
    from .params_service import params_request, parse_value

    changes = {}
    for item in args.set:
        name, eq, value = item.partition("=")
        if not eq or not name:
            sys.stderr.write(f"deixis params: {item!r} is not NAME=VALUE\n")
            return 2
        changes[name] = parse_value(value)
    try:
        cfg = BusConfig(connect=tuple(args.connect.split(",")), connect_timeout_s=args.timeout_s,
                        prefix=args.prefix, secure=args.secure, certs_dir=args.certs, identity=args.identity)
        with Bus.open(cfg, "params") as bus:
            replies = bus.query(params_key(args.service, args.prefix), params_request(changes), args.timeout_s)
    except ValueError as e:
        sys.stderr.write(f"deixis params: --connect: {e}\n")
        return 2
    except (BusUnreachable, ConfigError, CertsError) as e:
        sys.stderr.write(f"deixis params: {e}\n")
        return 3
    if not replies:
        sys.stderr.write(f"deixis params: no service {args.service!r} answered (is it running?)\n")
        return 3
    print(json.dumps(replies[0], indent=2))
    return 1 if replies[0].get("error") else 0


def _cmd_certs(args: argparse.Namespace) -> int:
    from .access import describe
    from .certs import make_certs

    names = registry.service_names(include_optional=True) + [n for n in args.identities.split(",") if n]
    if args.policy:
        print("\n".join(describe(names)))
        return 0
    try:
        hosts = None if args.router_hosts is None else [h for h in args.router_hosts.split(",") if h]
        written = make_certs(args.out, names, hosts, args.force,
                             owner=args.owner, operator_owner=args.operator_owner)
    except (CertsError, OSError) as e:
        sys.stderr.write(f"deixis certs: {e}\n")
        return 2
    kept = "" if written else " (all already there, the router's for the same names; --force makes new ones)"
    print(f"{args.out}: CA and certificates for router, operator, {', '.join(names)}{kept}")
    return 0


def _cmd_service(args: argparse.Namespace, rest: list[str]) -> int:
    if args.name is None or args.name.startswith("-"):  # `deixis service --help`: which services there are
        asked = args.name in ("-h", "--help") or any(a in ("-h", "--help") for a in rest)
        text = ("usage: deixis service NAME [--help | SETTINGS...]\nservices: "
                + ", ".join(registry.service_names(include_optional=True))
                + "\n`deixis service NAME --help` lists a service's settings\n")
        (sys.stdout if asked else sys.stderr).write(text)
        return 0 if asked else 2
    from .standby import FLAG, wait_for_go

    spare = FLAG in rest
    rest = [a for a in rest if a != FLAG]
    try:
        cls = registry.load_service(args.name)
    except KeyError as e:
        sys.stderr.write(f"deixis service: {e.args[0]}\n")
        return 2
    if spare:  # a warm spare of `deixis up`, imports done: what it can warm beforehand, then run once told to
        try:
            cls.prewarm()
        except Exception as e:  # the promoted service warms up on its own anyway
            logging.getLogger(f"deixis.{args.name}").debug("prewarm failed: %r", e)
        if not wait_for_go():
            return 0
    return cls.main(rest)


# where the lab is not installed (a container carries only the product), what a missing bench is
_LAB_HINT = " (most benches are the lab's, not installed here: pip install -e ./lab from a checkout)"


def _cmd_bench(args: argparse.Namespace, rest: list[str]) -> int:
    if args.name is None:
        if args.bench_help:
            print(args.bench_parser.format_help(), end="")
            return 0
        sys.stderr.write(f"deixis bench: which bench? one of {', '.join(registry.names(registry.BENCHES))}\n")
        return 2
    try:
        fn = registry.load(registry.BENCHES, args.name)
    except KeyError as e:
        hint = _LAB_HINT if importlib.util.find_spec("deixis_lab") is None else ""
        sys.stderr.write(f"deixis bench: {e.args[0]}{hint}\n")
        return 2
    if args.bench_help:  # the bench's own parser prints its options and exits
        try:
            fn(["--help"])
        except SystemExit as e:
            return int(e.code or 0)
        return 0
    logging.basicConfig(level=logging.WARNING)
    try:
        result: dict[str, Any] = fn(rest)
    except (ValueError, ConfigError) as e:  # a bad option of the bench (e.g. --set with an unknown key)
        sys.stderr.write(f"deixis bench {args.name}: {e}\n")
        return 2
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for k, v in flatten(result).items():
            print(f"{k:<48} {round(v, 4) if isinstance(v, float) else v}")
    return 0


BUILTIN = ("router", "up", "status", "params", "certs", "service", "bench")
LONG_RUNNING = ("router", "service")  # processes that end with exit_now once their session is closed


def _join_args(p: argparse.ArgumentParser, answers: str) -> None:
    """How a one-shot command joins a running system: router, prefix, patience, and who it is on a secured bus."""
    p.add_argument("--connect", default=DEFAULT_ENDPOINT,
                   help=f"router endpoint(s), comma-separated (default {DEFAULT_ENDPOINT})")
    p.add_argument("--prefix", default="deixis", help="key prefix of the running system (default deixis)")
    p.add_argument("--timeout-s", type=float, default=2.0,
                   help=f"how long to wait for the router and {answers} (default 2)")
    p.add_argument("--secure", action="store_true", help="over TLS, as the operator identity by default")
    p.add_argument("--certs", default="certs", help="folder of `deixis certs`")
    p.add_argument("--identity", default=OPERATOR, help="certificate identity to present")


def parser(with_plugins: bool = True) -> argparse.ArgumentParser:
    """The whole CLI; `with_plugins=False` leaves out the sub-commands that services register (they import torch
    and rerun: seconds of start-up that `deixis router` and `deixis service` must not pay on every restart)."""
    p = argparse.ArgumentParser(
        prog="deixis", description="deixis: pointing to attention to saccades, on Zenoh"
    )
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("router", help="run a Zenoh router (the local stand-in for zenohd)")
    r.add_argument("--listen", default=DEFAULT_ENDPOINT, help="endpoints, comma-separated")
    r.add_argument("--secure", action="store_true", help="TLS only, mutual auth, the access policy")
    r.add_argument("--certs", default="certs", help="folder of `deixis certs` (with --secure)")
    r.add_argument("--prefix", default="deixis", help="key prefix the access policy guards")
    r.add_argument("--log-level", default="INFO", help="DEBUG, INFO, WARNING or ERROR (default INFO)")
    r.set_defaults(func=_cmd_router)

    u = sub.add_parser("up", help="start the router and every registered service, each in its own process")
    u.add_argument("--services", default="", help="comma-separated subset (default: all registered)")
    u.add_argument("--listen", default=DEFAULT_ENDPOINT, help="router endpoint the services connect to")
    u.add_argument("--no-router", action="store_true", help="use a router that is already running")
    u.add_argument("--config", default=None, help="TOML file with a table per service")
    u.add_argument("--secure", action="store_true",
                   help="TLS with mutual auth and access control (also `secure = true` in the file's [bus])")
    u.add_argument("--certs", default=None,
                   help="certs folder (default: [bus] certs_dir, else certs/; made if missing)")
    u.add_argument("--viewer-web-port", type=int, default=None, help="the viewer's page port (default 9090)")
    u.add_argument("--viewer-grpc-port", type=int, default=None, help="the viewer's data port (default 9876)")
    u.add_argument("--viewer-bind", default=None,
                   help="address the viewer's data port and page bind (default 127.0.0.1; 0.0.0.0: every interface); "
                        "also [viewer] in --config; the viewer logs the URL it serves")
    u.add_argument("--no-standby", action="store_true",
                   help="no warm spare per service (a crashed service then restarts from scratch)")
    u.add_argument("--spare-delay-s", type=float, default=None, metavar="S",
                   help="make each warm spare this long after its service starts or is promoted (default 10: "
                        "later than the start, not to slow it)")
    u.add_argument("--log-level", default="INFO", help="DEBUG, INFO, WARNING or ERROR (default INFO)")
    u.set_defaults(func=_cmd_up)

    s = sub.add_parser("status", help="list the live services (from liveliness)")
    _join_args(s, "the answers")
    s.add_argument("--json", action="store_true", help="print one JSON list, a row per live service")
    s.add_argument("--check", metavar="NAME", default=None,
                   help="exit 0 if service NAME is live and answers its info query, else 1 with the reason "
                        "(3: no router); a container's healthcheck, as NAME's own identity")
    s.set_defaults(func=_cmd_status)

    pa = sub.add_parser("params", help="read a running service's parameters, or set its live ones")
    pa.add_argument("service", help="the running service to ask, e.g. fields")
    pa.add_argument("set", nargs="*", metavar="NAME=VALUE", help="live parameters to set, all at once")
    _join_args(pa, "the answer")
    pa.set_defaults(func=_cmd_params)

    c = sub.add_parser("certs", help="make a CA and a certificate per service identity and the operator")
    c.add_argument("--out", default="certs", help="folder to write (kept out of git)")
    c.add_argument("--router-hosts", default=None,
                   help="names and addresses clients dial to reach the router, comma-separated; the router's "
                        "certificate is made anew when they differ from those it carries (default: keep it; "
                        "localhost,127.0.0.1 for a new one)")
    c.add_argument("--identities", default="",
                   help="extra identities beside every registered service and the operator, comma-separated")
    c.add_argument("--force", action="store_true", help="a new CA and new certificates for all")
    c.add_argument("--owner", metavar="UID:GID", default=None,
                   help="owner of every identity's key but the operator's (compose: the containers' user)")
    c.add_argument("--operator-owner", metavar="UID:GID", default=None,
                   help="owner of the operator's key, so the host's user runs `deixis status --secure` "
                        "without sudo (default: --owner, else unchanged)")
    c.add_argument("--policy", action="store_true", help="print the access policy the router enforces")
    c.set_defaults(func=_cmd_certs)

    sv = sub.add_parser(
        "service", help="run one service in the foreground (NAME --help lists its settings)", add_help=False
    )
    sv.add_argument("name", nargs="?", help=f"one of: {', '.join(registry.service_names(include_optional=True))}")
    sv.set_defaults(func=_cmd_service, passthrough=True)

    benches = ", ".join(registry.names(registry.BENCHES))
    b = sub.add_parser("bench", help=f"benchmarks: {benches}", add_help=False,  # NAME --help: the bench's own
                       description="Run one benchmark and print its figures.")
    b.add_argument("name", nargs="?", metavar="NAME",
                   help=f"the bench: one of {benches} (`deixis bench NAME --help` lists its options)")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument("-h", "--help", action="store_true", dest="bench_help",
                   help="this help; with NAME, that bench's options")
    b.set_defaults(func=_cmd_bench, passthrough=True, bench_parser=b)

    if with_plugins:
        registry.register_all(registry.COMMANDS, sub)
    return p


def prepare_outputs(args: argparse.Namespace) -> str | None:
    """Make the folders that `--out` (a folder) and `--plot` (a file) will write into, before any work runs;
    the one-line reason when one cannot be made (a run must not end in a traceback after its trials)."""
    for attr, is_folder in (("out", True), ("plot", False)):
        value = getattr(args, attr, None)
        if not isinstance(value, str) or not value:
            continue
        folder = Path(value) if is_folder else Path(value).parent
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            return f"--{attr} {value}: cannot make the folder {folder}: {e.strerror or e}"
    return None


def main(argv: list[str] | None = None) -> int:
    """Run one command. Run as the program (argv None), `router` and `service` end through exit_now."""
    as_program = argv is None
    if as_program:  # started by `deixis up` (or another parent that marked us): die with it, even on its SIGKILL
        from .lifeline import tie_to_parent

        tie_to_parent()
    argv = glue_negative_values(list(sys.argv[1:] if argv is None else argv))  # `--ball-angle -2pi/3`
    p = parser(with_plugins=not argv or argv[0] not in BUILTIN)
    args, rest = p.parse_known_args(argv)
    problem = prepare_outputs(args)
    if problem:
        sys.stderr.write(f"deixis {args.command}: {problem}\n")
        return 2
    if getattr(args, "passthrough", False):
        rc = int(args.func(args, rest) or 0)
    else:
        if rest:
            p.error(f"unrecognized arguments: {' '.join(rest)}")
        rc = int(args.func(args) or 0)
    if as_program and args.command in LONG_RUNNING:
        from .process_exit import exit_now

        exit_now(rc)
    return rc


if __name__ == "__main__":
    sys.exit(main())
