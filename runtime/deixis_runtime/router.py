"""`deixis router`: a Zenoh session in router mode, the local stand-in for zenohd (same topology as compose)."""

from __future__ import annotations

import logging
import signal
import threading

import zenoh

from .config import BusConfig
from .session import zenoh_config

log = logging.getLogger("deixis.router")

DEFAULT_LISTEN = ("tcp/127.0.0.1:7447",)


class Router:
    """A running router; a context manager that closes it."""

    def __init__(self, listen: tuple[str, ...] = DEFAULT_LISTEN, lease_ms: int = 2000) -> None:
        cfg = BusConfig(mode="router", connect=(), listen=listen, lease_ms=lease_ms)
        self.listen = listen
        self.session = zenoh.open(zenoh_config(cfg))

    @property
    def zid(self) -> str:
        return str(self.session.info.zid())

    def close(self) -> None:
        self.session.close()

    def __enter__(self) -> Router:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def serve(listen: tuple[str, ...] = DEFAULT_LISTEN) -> int:
    """Run a router until SIGTERM / SIGINT."""
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    try:
        router = Router(listen)
    except zenoh.ZError as e:
        log.error("cannot start the router on %s: %s", ", ".join(listen), e)
        return 3
    try:
        log.info("router %s listening on %s", router.zid, ", ".join(listen))
        stop.wait()
        return 0
    finally:
        router.close()
