"""`deixis router`: a Zenoh session in router mode, the local stand-in for zenohd (same topology as compose).

Secured (`certs_dir` given), it listens over TLS only, admits only clients with a certificate of our CA
(mutual TLS), and enforces the access policy of access.py by each link's certificate common name.
"""

from __future__ import annotations

import json
import logging
import signal
import threading
from collections.abc import Iterable

import zenoh

from .access import access_control
from .certs import ROUTER, CertsError
from .config import BusConfig
from .session import _plain, zenoh_config

log = logging.getLogger("deixis.router")

DEFAULT_LISTEN = ("tcp/127.0.0.1:7447",)

# What the router admits while sessions open (Zenoh's transport/unicast keys), set here rather than left to
# Zenoh's defaults (10 s, 100, 1000, 1) so that they are a decision: a session that has not finished opening
# within 5 s gives its place back (a fleet's open takes milliseconds, seconds at a load of 40), at most 100 open
# at once, at most 256 sessions (a fleet with its spares and tools is ~20) and one link each. What they do not
# reach: Zenoh 1.10's TLS listener gives every TCP connection 10 s to finish its handshake (a constant, not a
# setting) and pauses its accept loop 100 ms after each one that fails, so N idle connections lock new sessions
# out for about N x 0.1 s once they time out (docs/results/flood.md: measured, and the host's firewall rule that
# bounds N per address).
ACCEPT_LIMITS = {"accept_timeout": 5000, "accept_pending": 100, "max_sessions": 256, "max_links": 1}


def router_config(
    listen: tuple[str, ...], lease_ms: int = 2000, certs_dir: str | None = None, prefix: str = "deixis",
    identities: Iterable[str] | None = None, grants: dict[str, dict[str, list[str]]] | None = None,
) -> zenoh.Config:
    """The router's zenoh.Config; with `certs_dir`, TLS listen endpoints, mutual auth and the access policy."""
    cfg = BusConfig(mode="router", connect=(), listen=listen, lease_ms=lease_ms, secure=certs_dir is not None,
                    certs_dir=certs_dir or "certs", identity=ROUTER)
    z = zenoh_config(cfg, ROUTER)
    for key, value in ACCEPT_LIMITS.items():
        z.insert_json5(f"transport/unicast/{key}", json.dumps(value))
    if certs_dir is not None:
        if identities is None:
            from .registry import service_names

            identities = service_names(include_optional=True)
        z.insert_json5("access_control", json.dumps(access_control(identities, prefix, grants)))
    return z


class Router:
    """A running router; a context manager that closes it."""

    def __init__(
        self, listen: tuple[str, ...] = DEFAULT_LISTEN, lease_ms: int = 2000, certs_dir: str | None = None,
        prefix: str = "deixis", identities: Iterable[str] | None = None,
        grants: dict[str, dict[str, list[str]]] | None = None,
    ) -> None:
        self.listen = listen
        self.secure = certs_dir is not None
        self.session = zenoh.open(router_config(listen, lease_ms, certs_dir, prefix, identities, grants))

    @property
    def zid(self) -> str:
        return str(self.session.info.zid())

    def close(self) -> None:
        self.session.close()

    def __enter__(self) -> Router:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def serve(listen: tuple[str, ...] = DEFAULT_LISTEN, certs_dir: str | None = None, prefix: str = "deixis") -> int:
    """Run a router until SIGTERM / SIGINT; 3 if it cannot listen, 2 if its certificates are missing."""
    stop = threading.Event()

    def on_signal(*_: object) -> None:
        stop.set()

    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, on_signal)
    try:
        router = Router(listen, certs_dir=certs_dir, prefix=prefix)
    except CertsError as e:
        log.error("%s", e)
        return 2
    except zenoh.ZError as e:
        log.error("cannot start the router on %s: %s", ", ".join(listen), _plain(e))
        return 3
    for sig in (signal.SIGTERM, signal.SIGINT):  # again: opening the session may have taken SIGINT over
        signal.signal(sig, on_signal)
    try:
        how = " over TLS with mutual auth and access control" if router.secure else ""
        log.info("router %s listening on %s%s", router.zid, ", ".join(listen), how)
        stop.wait()
        return 0
    finally:
        router.close()
