"""The bus tools' sub-commands, registered through pyproject's `deixis.commands` entry points."""

from __future__ import annotations

from typing import Any

from .join import add_bus_args
from .playback import cmd_record, cmd_replay
from .watch import cmd_echo, cmd_hz, cmd_topics


def register_topics(subparsers: Any) -> None:
    p = subparsers.add_parser("topics", help="the keys live on the bus: type, rate, publisher")
    add_bus_args(p)
    p.add_argument("--seconds", type=float, default=2.0, help="how long to listen")
    p.add_argument("--json", action="store_true", help="one JSON list")
    p.set_defaults(func=cmd_topics)


def register_echo(subparsers: Any) -> None:
    p = subparsers.add_parser("echo", help="decoded messages of a key (a frame as one summary line)")
    p.add_argument("key", help="e.g. attention/saccade, deixis/eyes/state, or a pattern like features/**")
    add_bus_args(p)
    p.add_argument("--count", type=int, default=0, help="stop after N messages (0: until Ctrl-C)")
    p.add_argument("--json", action="store_true", help="one JSON object per line")
    p.add_argument("--timeout-msg-s", type=float, default=10.0, help="give up if nothing arrives this long")
    p.set_defaults(func=cmd_echo)


def register_hz(subparsers: Any) -> None:
    p = subparsers.add_parser("hz", help="rate and jitter of a key")
    p.add_argument("key", help="e.g. camera/left or deixis/fields/activation (one key, not a pattern)")
    add_bus_args(p)
    p.add_argument("--window", type=int, default=100, help="messages the figures are computed over")
    p.add_argument("--every-s", type=float, default=1.0, help="print every this many seconds")
    p.add_argument("--count", type=int, default=0, help="stop after N reports (0: until Ctrl-C)")
    p.add_argument("--json", action="store_true", help="one JSON object per report")
    p.add_argument("--timeout-msg-s", type=float, default=10.0, help="give up if fewer than 2 arrive this long")
    p.set_defaults(func=cmd_hz)


def register_record(subparsers: Any) -> None:
    p = subparsers.add_parser("record", help="every message on the bus (or --keys) into DIR/bus.mcap")
    p.add_argument("--out", required=True, help="folder; the recording is OUT/bus.mcap (MCAP)")
    add_bus_args(p)
    p.add_argument("--keys", default="", help="comma-separated keys or patterns (default: PREFIX/**)")
    p.add_argument("--seconds", type=float, default=0.0, help="stop after this long (0: Ctrl-C)")
    p.add_argument("--count", type=int, default=0, help="stop after N messages")
    p.set_defaults(func=cmd_record)


def register_replay(subparsers: Any) -> None:
    p = subparsers.add_parser("replay", help="publish a recording back: original timing, or --fast (lock-step)")
    p.add_argument("folder", help="a `deixis record` folder or .mcap file")
    add_bus_args(p)
    p.add_argument("--keys", default="", help="only these keys (suffixes), e.g. camera/left,eyes/state")
    p.add_argument("--fast", action="store_true", help="as fast as the fields service acknowledges each frame")
    p.add_argument("--speed", type=float, default=1.0, help="timed replay: this many times the recorded pace")
    p.add_argument("--ack-timeout-s", type=float, default=5.0, help="--fast: go on after this long without an ack")
    p.add_argument("--wait-s", type=float, default=10.0,
                   help="wait up to this long for subscribers before starting (once one key has one, the rest "
                        "get 1 s more)")
    p.set_defaults(func=cmd_replay)
