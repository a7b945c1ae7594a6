"""Opening a Zenoh session from a BusConfig: loopback, no multicast, clear errors, bounded retries."""

from __future__ import annotations

import json
import logging
import time

import zenoh

from .config import BusConfig

log = logging.getLogger("deixis.session")


class BusUnreachable(ConnectionError):
    """No router or peer answered at the configured endpoints within the configured time."""


def zenoh_config(cfg: BusConfig) -> zenoh.Config:
    """The zenoh.Config for `cfg`: mode, endpoints, scouting off unless asked, a short lease."""
    z = zenoh.Config()
    z.insert_json5("mode", json.dumps(cfg.mode))
    if cfg.connect:
        z.insert_json5("connect/endpoints", json.dumps(list(cfg.connect)))
    if cfg.listen:
        z.insert_json5("listen/endpoints", json.dumps(list(cfg.listen)))
    elif cfg.mode == "router":
        z.insert_json5("listen/endpoints", json.dumps(["tcp/127.0.0.1:7447"]))
    elif cfg.mode == "peer":
        z.insert_json5("listen/endpoints", json.dumps(["tcp/127.0.0.1:0"]))
    z.insert_json5("scouting/multicast/enabled", json.dumps(cfg.multicast))
    z.insert_json5("transport/link/tx/lease", json.dumps(cfg.lease_ms))
    return z


def open_session(cfg: BusConfig) -> zenoh.Session:
    """Open a session; a client retries an unreachable router for `connect_timeout_s`, then raises BusUnreachable."""
    deadline = time.monotonic() + cfg.connect_timeout_s
    delay = 0.1
    while True:
        try:
            return zenoh.open(zenoh_config(cfg))
        except zenoh.ZError as e:
            if time.monotonic() + delay > deadline:
                raise BusUnreachable(
                    f"cannot reach the Zenoh bus at {', '.join(cfg.connect) or '(no endpoint)'} as {cfg.mode} "
                    f"after {cfg.connect_timeout_s:g} s: {e}. Is the router running (`deixis router`)?"
                ) from None
            log.info("bus not reachable yet (%s); retrying in %.1f s", e, delay)
            time.sleep(delay)
            delay = min(delay * 2, 1.0)
