"""How a bus tool joins a router: `--connect`, `--prefix`, and the secured profile as the `operator` identity
(`deixis replay` as the `replay` identity, which may publish what robot_sim publishes and nothing else).

Why one helper: every tool must fail the same clear way when the router is not there (exit 3, one line), and
a raw subscriber must be undeclared before the session closes, or the process hangs at exit (Zenoh callbacks).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import sys
from collections.abc import Callable, Iterator
from typing import Any

import zenoh

from deixis_proto import current_key

from ..bus import Bus
from ..certs import OPERATOR, REPLAY, CertsError
from ..config import BusConfig, ConfigError
from ..session import BusUnreachable

DEFAULT_CONNECT = "tcp/127.0.0.1:7447"


def add_bus_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--connect", default=DEFAULT_CONNECT, help="router endpoint(s), comma-separated")
    p.add_argument("--prefix", default="deixis", help="key prefix of every topic")
    p.add_argument("--secure", action="store_true", default=None,
                   help="TLS with mutual auth, as the operator identity (also DEIXIS_BUS_SECURE)")
    p.add_argument("--certs", default=None, help="folder of `deixis certs` (with --secure)")
    p.add_argument("--timeout-s", type=float, default=3.0, help="how long to wait for the router")


def bus_config(args: argparse.Namespace, tool: str = "") -> BusConfig:
    extra: dict[str, Any] = {}
    if args.secure is not None:
        extra["secure"] = args.secure
    if args.certs is not None:
        extra["certs_dir"] = args.certs
    cfg = BusConfig(connect=tuple(args.connect.split(",")), prefix=args.prefix, connect_timeout_s=args.timeout_s,
                    **extra)
    if cfg.secure and not cfg.identity:
        cfg = dataclasses.replace(cfg, identity=REPLAY if tool == "replay" else OPERATOR)
    return cfg


@contextlib.contextmanager
def joined(args: argparse.Namespace, tool: str) -> Iterator[Bus]:
    """A bus for `tool`, or SystemExit with one line (3: router unreachable, 2: bad settings)."""
    try:
        cfg = bus_config(args, tool)
        bus = Bus.open(cfg, tool)
    except (ValueError, ConfigError, CertsError) as e:
        sys.stderr.write(f"deixis {tool}: {e}\n")
        raise SystemExit(2) from None
    except BusUnreachable as e:
        sys.stderr.write(f"deixis {tool}: {e}\n")
        raise SystemExit(3) from None
    try:
        yield bus
    finally:
        bus.close()


@contextlib.contextmanager
def raw_subscriber(bus: Bus, key_expr: str, on_sample: Callable[[zenoh.Sample], None]) -> Iterator[None]:
    """Every sample on `key_expr`, undecoded, to `on_sample` (on a Zenoh thread); undeclared on exit."""
    sub = bus.session.declare_subscriber(key_expr, on_sample)
    try:
        yield
    finally:
        sub.undeclare()


def key_expr(prefix: str, key: str) -> str:
    """A user's key: `camera/left`, `deixis/camera/left` and `features/**` all work; a deprecated key
    (`camera/left`, proto's `Topic.alias`) means its new one, said in one line on stderr."""
    key = key.strip("/")
    full = key if key == prefix or key.startswith(prefix + "/") else f"{prefix}/{key}"
    new = current_key(full)
    if new != full:
        sys.stderr.write(f"deixis: {full} is deprecated, now {new}\n")
    return new
