"""Test helpers: a real router on a free loopback port, client buses, services run in threads, polling.

Real parts only: `loopback()` opens a real Zenoh router; services under test run their real shells.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

from deixis_proto import Message, Topic

from .bus import Bus
from .config import BusConfig, replace
from .polling import free_port
from .polling import wait_for as _wait_for
from .router import Router
from .service import Service

S = TypeVar("S", bound=Service)
__all__ = ["DEADLINE_SLACK", "Net", "Recorder", "free_port", "loopback", "running", "wait_for"]

# A test's deadline is for a thing to happen at all, not how fast: every wait_for here waits this many times the
# deadline a test names (the seconds it takes on a quiet machine, with margin). At a load of 40 on 2 cores a
# service's start or a router's return took up to ~5x its quiet time; how fast belongs to `deixis bench ...`.
DEADLINE_SLACK = 6.0


def wait_for(pred: Callable[[], Any], timeout_s: float = 5.0, interval_s: float = 0.01, what: str = "") -> Any:
    """polling.wait_for with DEADLINE_SLACK times the deadline: returns as soon as `pred` holds."""
    return _wait_for(pred, timeout_s * DEADLINE_SLACK, interval_s, what)


class Net:
    """A loopback router and the client buses opened on it; closes them all.

    With `certs_dir` (a folder of `deixis certs`), the router is the secured one (TLS, mutual auth, access
    policy) and each bus presents the certificate of its identity (its name unless `identity` says otherwise).
    """

    def __init__(self, prefix: str = "deixis", certs_dir: str | None = None) -> None:
        self.port = free_port()
        self.certs_dir = certs_dir
        scheme = "tls" if certs_dir else "tcp"
        self.endpoint = f"{scheme}/127.0.0.1:{self.port}"
        self.prefix = prefix
        self.router = Router((self.endpoint,), certs_dir=certs_dir, prefix=prefix)
        self.buses: list[Bus] = []

    @property
    def bus_config(self) -> BusConfig:
        secure: dict[str, Any] = {"secure": True, "certs_dir": self.certs_dir} if self.certs_dir else {}
        return BusConfig(mode="client", connect=(self.endpoint,), prefix=self.prefix, connect_timeout_s=5, **secure)

    def bus(self, name: str = "test", identity: str = "") -> Bus:
        cfg = replace(self.bus_config, identity=identity) if identity else self.bus_config
        b = Bus.open(cfg, name)
        self.buses.append(b)
        return b

    def close(self) -> None:
        for b in reversed(self.buses):
            b.close()
        self.router.close()


@contextlib.contextmanager
def loopback(prefix: str = "deixis", certs_dir: str | None = None) -> Iterator[Net]:
    net = Net(prefix, certs_dir)
    try:
        yield net
    finally:
        net.close()


@contextlib.contextmanager
def running(cls: type[S], bus: Bus, config: Any = None, **overrides: Any) -> Iterator[S]:
    """Run a service's real shell in a thread on `bus`, with config overrides; stop it on exit."""
    cfg = config if config is not None else cls.config_cls()
    if overrides:
        cfg = replace(cfg, **overrides)
    svc = cls(cfg, bus)
    svc.start()
    try:
        yield svc
    finally:
        svc.stop()


class Recorder:
    """Collects every decoded message of a topic, for assertions."""

    def __init__(self, bus: Bus, topic: Topic) -> None:
        self.messages: list[Message] = []
        self._lock = threading.Lock()
        bus.subscribe(topic, self._on)

    def _on(self, msg: Message) -> None:
        with self._lock:
            self.messages.append(msg)

    def wait(self, n: int = 1, timeout_s: float = 5.0) -> list[Message]:
        wait_for(lambda: len(self.messages) >= n, timeout_s, what=f"{n} messages")
        with self._lock:
            return list(self.messages)
