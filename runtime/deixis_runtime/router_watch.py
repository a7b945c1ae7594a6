"""A watch on a client's link to its router, so that losing the bus and getting it back are in the log.

Why: a Zenoh client reconnects by itself, silently; without a line in each service's log nobody can tell a
service that stalled from one whose router went away, nor how long the bus was gone. Polling the session's
router list (a cheap local call) from a daemon thread avoids a Zenoh callback thread, which would have to be
undeclared before exit (the exit hang of platform-notes §1.7).
"""

from __future__ import annotations

import logging
import threading
import time

import zenoh


class RouterWatch:
    """Logs `router lost` when a client has no router any more, `router reconnected` when it has one again."""

    def __init__(self, session: zenoh.Session, logger: logging.Logger, period_s: float = 0.25) -> None:
        self.session, self.log, self.period_s = session, logger, period_s
        self.losses = 0
        self.reconnects = 0
        self.connected = bool(self._routers())
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="deixis-router-watch", daemon=True)

    def _routers(self) -> list[str]:
        try:
            return [str(z) for z in self.session.info.routers_zid()]
        except Exception:  # the session is closing
            return []

    def start(self) -> RouterWatch:
        self._thread.start()
        return self

    def _run(self) -> None:
        lost_at = 0.0
        while not self._stop.wait(self.period_s):
            routers = self._routers()
            if self._stop.is_set():
                return
            if self.connected and not routers:
                self.connected, lost_at = False, time.monotonic()
                self.losses += 1
                self.log.warning("router lost: no link to the bus; reconnecting")
            elif not self.connected and routers:
                self.connected = True
                self.reconnects += 1
                gone = f" after {time.monotonic() - lost_at:.1f} s" if lost_at else ""
                self.log.info("router reconnected%s (router %s)", gone, routers[0])

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(2 * self.period_s + 1.0)
