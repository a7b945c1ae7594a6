"""Opening a Zenoh session from a BusConfig: loopback, no multicast, clear errors, bounded retries."""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import zenoh

from .certs import ROUTER, Identity, tls_problem
from .config import BusConfig

log = logging.getLogger("deixis.session")
RETRY = {"period_init_ms": 200, "period_max_ms": 1000, "period_increase_factor": 1.5}


class BusUnreachable(ConnectionError):
    """No router or peer answered at the configured endpoints within the configured time."""


def tls_settings(cfg: BusConfig, identity: str) -> dict[str, object]:
    """Zenoh's `transport/link/tls` block for `identity`: our CA, its own certificate, mutual auth both ways.

    A router presents its certificate to every client and demands one back; a client or peer presents its
    certificate on connect (and on listen, for a peer) and checks the router's name against the CA's signature.
    """
    ident = Identity(Path(cfg.certs_dir), cfg.identity or identity).check()
    tls: dict[str, object] = {"root_ca_certificate": str(ident.ca), "enable_mtls": True}
    if cfg.mode in ("router", "peer"):
        tls.update(listen_certificate=str(ident.cert), listen_private_key=str(ident.key))
    if cfg.mode in ("client", "peer"):
        tls.update(connect_certificate=str(ident.cert), connect_private_key=str(ident.key))
    return tls


def zenoh_config(cfg: BusConfig, identity: str = ROUTER) -> zenoh.Config:
    """The zenoh.Config for `cfg`: mode, endpoints, scouting off unless asked, a short lease, TLS if secure."""
    z = zenoh.Config()
    z.insert_json5("mode", json.dumps(cfg.mode))
    if cfg.connect:
        z.insert_json5("connect/endpoints", json.dumps(list(cfg.endpoints(cfg.connect))))
    if cfg.listen:
        z.insert_json5("listen/endpoints", json.dumps(list(cfg.endpoints(cfg.listen))))
    elif cfg.mode == "router":
        z.insert_json5("listen/endpoints", json.dumps(list(cfg.endpoints(("tcp/127.0.0.1:7447",)))))
    elif cfg.mode == "peer":
        z.insert_json5("listen/endpoints", json.dumps(list(cfg.endpoints(("tcp/127.0.0.1:0",)))))
    z.insert_json5("scouting/multicast/enabled", json.dumps(cfg.multicast))
    z.insert_json5("transport/link/tx/lease", json.dumps(cfg.lease_ms))
    if cfg.mode != "router":
        # Zenoh's default redial after a lost router is 1 s, doubling to 4 s: a restarted router waited up to
        # 4 s for each client. 0.2 s growing to 1 s keeps a router restart within the 5 s recovery goal.
        z.insert_json5("connect/retry", json.dumps(RETRY))
    if cfg.secure:
        z.insert_json5("transport/link/tls", json.dumps(tls_settings(cfg, identity)))
    return z


def open_session(cfg: BusConfig, identity: str = "deixis") -> zenoh.Session:
    """Open a session; a client retries an unreachable router for `connect_timeout_s`, then raises BusUnreachable.

    `identity` names the certificate a secure session presents (unless `cfg.identity` names another).
    """
    deadline = time.monotonic() + cfg.connect_timeout_s
    delay = 0.1
    zcfg = zenoh_config(cfg, identity)
    while True:
        try:
            return zenoh.open(zcfg)
        except zenoh.ZError as e:
            if time.monotonic() + delay > deadline:
                where = ', '.join(cfg.endpoints(cfg.connect)) or '(no endpoint)'
                tls = _tls_reason(cfg, identity) if cfg.secure else None
                if tls:
                    raise BusUnreachable(f"cannot join the Zenoh bus at {where} as {cfg.mode}"
                                         f"{secure_note(cfg, identity)}: {tls}") from None
                raise BusUnreachable(
                    f"cannot reach the Zenoh bus at {where} "
                    f"as {cfg.mode}{secure_note(cfg, identity)} after {cfg.connect_timeout_s:g} s: "
                    f"{_plain(e)}. Is the router running (`deixis router`)?"
                ) from None
            log.info("bus not reachable yet (%s); retrying in %.1f s", e, delay)
            time.sleep(delay)
            delay = min(delay * 2, 1.0)


def _tls_reason(cfg: BusConfig, identity: str) -> str | None:
    """The first TLS endpoint's certificate problem, if that is why no router was joined (certs.tls_problem)."""
    for ep in cfg.endpoints(cfg.connect):
        proto, _, addr = ep.partition("/")
        host, _, port = addr.split("#", 1)[0].rpartition(":")
        if proto == "tls" and host and port.isdigit():
            ident = Identity(Path(cfg.certs_dir), cfg.identity or identity)
            return tls_problem(host.strip("[]"), int(port), ident)
    return None


def secure_note(cfg: BusConfig, identity: str) -> str:
    return f" over TLS as {cfg.identity or identity!r}" if cfg.secure else ""


def _plain(e: Exception) -> str:
    """Zenoh's message without the Rust source location it appends ("... at /root/.cargo/...rs:447.")."""
    text = str(e)
    cut = text.find(" at /")
    return text[:cut].rstrip(" !.") if cut > 0 else text.rstrip(" .")
