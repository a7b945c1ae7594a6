"""Rate-limited logging for per-message failure paths: one line per kind per period, with the count in between.

Why: a failure that happens on every message logs on every message. One 8x6 frame stream with an odd
`ahead_px` made features write a full traceback per frame (3,224 lines in 16 s), which buried everything else
in the log and cost the CPU the stage needed. Every path that can fail once per message (a rejected payload, a
handler or an answer that raises, a dropped stale input) logs through one `RateLimitedLog`: the first of a kind
is logged in full (a traceback included, for an exception), the next ones within `period_s` only counted, and
the next line of that kind says how many were not shown. `flush` logs what is still pending (a service's stop).

The kind of an exception is its type and the place it was raised (file and line of the innermost frame), so
two different bugs in one handler are both seen, while one bug repeated on every frame is logged once a period.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections import defaultdict

PERIOD_S = 5.0


def exception_kind(exc: BaseException) -> str:
    """`Type@file:line` of where `exc` was raised (its innermost traceback frame)."""
    tb = exc.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    where = "" if tb is None else f"@{os.path.basename(tb.tb_frame.f_code.co_filename)}:{tb.tb_lineno}"
    return f"{type(exc).__name__}{where}"


class RateLimitedLog:
    """At most one line per kind per `period_s`, with the count of what was suppressed in between; thread-safe."""

    def __init__(self, logger: logging.Logger, period_s: float = PERIOD_S) -> None:
        self.logger, self.period_s = logger, period_s
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = defaultdict(int)
        self.seen: dict[str, int] = defaultdict(int)  # every occurrence per kind, logged or not
        self._lock = threading.Lock()

    def _admit(self, kind: str) -> int | None:
        """The number suppressed since the last line of `kind` if one may be logged now, else None."""
        now = time.monotonic()
        with self._lock:
            self.seen[kind] += 1
            if now - self._last.get(kind, -1e18) < self.period_s:
                self._suppressed[kind] += 1
                return None
            self._last[kind] = now
            n, self._suppressed[kind] = self._suppressed[kind], 0
        return n

    def _suffix(self, n: int) -> str:
        return f" ({n} more of this kind since its last line)" if n else ""

    def log(self, level: int, kind: str, text: str, exc: BaseException | None = None) -> bool:
        """Log `text` at `level` unless a line of `kind` was logged within the period; True if it was logged.
        With `exc`, the logged line carries its traceback."""
        n = self._admit(kind)
        if n is None:
            return False
        self.logger.log(level, "%s%s", text, self._suffix(n),
                        exc_info=(type(exc), exc, exc.__traceback__) if exc is not None else None)
        return True

    def warning(self, kind: str, text: str) -> bool:
        return self.log(logging.WARNING, kind, text)

    def error(self, kind: str, text: str) -> bool:
        return self.log(logging.ERROR, kind, text)

    def exception(self, where: str, text: str, exc: BaseException) -> bool:
        """An exception on a per-message path: its kind is `where` plus its type and raise site; the first of
        each kind per period is logged with its traceback."""
        return self.log(logging.ERROR, f"{where}:{exception_kind(exc)}", text, exc)

    def flush(self) -> None:
        """Log the count of every kind still suppressed (at a stop: the last burst is not lost from view)."""
        with self._lock:
            pending = {k: n for k, n in self._suppressed.items() if n}
            self._suppressed.clear()
        for kind, n in sorted(pending.items()):
            self.logger.warning("%d more of %s not shown since its last line", n, kind)


_by_logger: dict[str, RateLimitedLog] = {}
_by_logger_lock = threading.Lock()


def limited(logger: logging.Logger) -> RateLimitedLog:
    """The one RateLimitedLog of `logger` (made on first use): code that holds only a logger (a service's
    `self.log`, a core module's `log`) rate-limits through the same counts as the service's bus."""
    with _by_logger_lock:
        rl = _by_logger.get(logger.name)
        if rl is None:
            rl = _by_logger[logger.name] = RateLimitedLog(logger)
        return rl

