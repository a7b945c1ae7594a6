"""Per-entity rate limits in sim time, so a recording and a live view thin out the same way.

Why sim time and not the wall clock: a lock-step experiment runs faster than real time, and its recording should
hold as many pictures per trial as a live run does. A new trial (or time running backwards) always passes.
"""

from __future__ import annotations


class Throttle:
    """`due(what, trial, t, rate_hz)`: True at most `rate_hz` times per second of `t`, per `what`."""

    def __init__(self) -> None:
        self._last: dict[str, tuple[int, float]] = {}

    def due(self, what: str, trial: int, t: float, rate_hz: float) -> bool:
        last = self._last.get(what)
        if last is not None and last[0] == trial and last[1] <= t < last[1] + 1.0 / rate_hz:
            return False
        self._last[what] = (trial, t)
        return True
