"""The `deixis` command: router, up, status, service, bench, and the sub-commands services register."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from typing import Any

from . import registry
from .config import BusConfig, ConfigError, flatten
from .logsetup import setup_logging
from .session import BusUnreachable

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


def _cmd_router(args: argparse.Namespace) -> int:
    from .router import serve

    setup_logging(args.log_level, "router")
    return serve(tuple(args.listen.split(",")))


def _cmd_up(args: argparse.Namespace) -> int:
    from .supervisor import up

    setup_logging(args.log_level, "up")
    known = registry.service_names(include_optional=True)
    services = args.services.split(",") if args.services else registry.service_names()
    unknown = [s for s in services if s not in known]
    if unknown:
        sys.stderr.write(f"deixis up: unknown service(s) {', '.join(unknown)}; known: {', '.join(known)}\n")
        return 2
    return up(services, args.listen, not args.no_router, config=args.config)


def _cmd_status(args: argparse.Namespace) -> int:
    from .status import format_rows, status

    try:
        rows = status(
            BusConfig(
                connect=tuple(args.connect.split(",")), connect_timeout_s=args.timeout_s, prefix=args.prefix
            )
        )
    except (BusUnreachable, ConfigError) as e:
        sys.stderr.write(f"deixis status: {e}\n")
        return 3
    print(json.dumps(rows, indent=2) if args.json else format_rows(rows))
    return 0


def _cmd_service(args: argparse.Namespace, rest: list[str]) -> int:
    try:
        cls = registry.load_service(args.name)
    except KeyError as e:
        sys.stderr.write(f"deixis service: {e.args[0]}\n")
        return 2
    return cls.main(rest)


def _cmd_bench(args: argparse.Namespace, rest: list[str]) -> int:
    try:
        fn = registry.load(registry.BENCHES, args.name)
    except KeyError as e:
        sys.stderr.write(f"deixis bench: {e.args[0]}\n")
        return 2
    logging.basicConfig(level=logging.WARNING)
    result: dict[str, Any] = fn(rest)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for k, v in flatten(result).items():
            print(f"{k:<48} {round(v, 4) if isinstance(v, float) else v}")
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="deixis", description="deixis: pointing to attention to saccades, on Zenoh"
    )
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("router", help="run a Zenoh router (the local stand-in for zenohd)")
    r.add_argument("--listen", default=DEFAULT_ENDPOINT, help="endpoints, comma-separated")
    r.add_argument("--log-level", default="INFO")
    r.set_defaults(func=_cmd_router)

    u = sub.add_parser("up", help="start the router and every registered service, each in its own process")
    u.add_argument("--services", default="", help="comma-separated subset (default: all registered)")
    u.add_argument("--listen", default=DEFAULT_ENDPOINT, help="router endpoint the services connect to")
    u.add_argument("--no-router", action="store_true", help="use a router that is already running")
    u.add_argument("--config", default=None, help="TOML file with a table per service")
    u.add_argument("--log-level", default="INFO")
    u.set_defaults(func=_cmd_up)

    s = sub.add_parser("status", help="list the live services (from liveliness)")
    s.add_argument("--connect", default=DEFAULT_ENDPOINT)
    s.add_argument("--prefix", default="deixis")
    s.add_argument("--timeout-s", type=float, default=2.0)
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=_cmd_status)

    sv = sub.add_parser(
        "service", help="run one service in the foreground (NAME --help lists its settings)", add_help=False
    )
    sv.add_argument("name", help=f"one of: {', '.join(registry.service_names(include_optional=True))}")
    sv.set_defaults(func=_cmd_service, passthrough=True)

    b = sub.add_parser("bench", help=f"benchmarks: {', '.join(registry.names(registry.BENCHES))}")
    b.add_argument("name")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.set_defaults(func=_cmd_bench, passthrough=True)

    for name in registry.names(registry.COMMANDS):
        try:
            registry.load(registry.COMMANDS, name)(sub)
        except Exception as e:  # one broken sub-command must not take the whole CLI down
            logging.getLogger("deixis").warning("sub-command %r unavailable: %s: %s", name, type(e).__name__, e)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    p = parser()
    args, rest = p.parse_known_args(argv)
    if getattr(args, "passthrough", False):
        return int(args.func(args, rest) or 0)
    if rest:
        p.error(f"unrecognized arguments: {' '.join(rest)}")
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
