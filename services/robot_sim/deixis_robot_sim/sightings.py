"""The objects perception saw in robot_sim's recent frames, kept by stamp, for motor control to aim at.

Why a store keyed by (trial, seq): a saccade command is decided on one frame, and the object it means must be
looked up in that frame's Objects, not in whatever arrived last (a later frame may come from another eye pose,
another trial's frame is another scene). Perception's answers come on their own subscription, so in lock-step
the answer to frame N may, rarely, land after the fields' ack of frame N: `for_command` can wait a little for it
(only when perception has been heard in the command's trial, so a run without perception never waits).
No bus here: the shell feeds it, the tests drive it directly.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Sequence

from deixis_proto import DetectedObject, Stamp

KEPT_FRAMES = 16  # a command refers to a recent frame; older answers are of no use


class Sightings:
    """The newest `kept` frames' objects by stamp key; thread-safe (fed from a Zenoh thread)."""

    def __init__(self, kept: int = KEPT_FRAMES) -> None:
        self.kept = kept
        self._by_key: OrderedDict[tuple[int, int], list[DetectedObject]] = OrderedDict()
        self._cond = threading.Condition()
        self._last_trial = -1  # the newest trial perception was heard in

    def put(self, stamp: Stamp, objects: Sequence[DetectedObject]) -> None:
        with self._cond:
            self._by_key[stamp.key] = list(objects)
            self._by_key.move_to_end(stamp.key)
            while len(self._by_key) > self.kept:
                self._by_key.popitem(last=False)
            self._last_trial = max(self._last_trial, stamp.trial)
            self._cond.notify_all()

    def for_command(self, stamp: Stamp, shown: tuple[int, int], wait_s: float = 0.0) -> list[DetectedObject]:
        """The objects of the command's frame `stamp`; else the newest of its trial not later than the frame
        `shown` (trial, seq); else [] (motor control falls back to the semicircle). `wait_s` > 0 waits that long
        for the command's own frame when perception has been heard in its trial."""
        with self._cond:
            if wait_s > 0 and self._last_trial == stamp.trial:
                self._cond.wait_for(lambda: stamp.key in self._by_key, wait_s)
            if stamp.key in self._by_key:
                return list(self._by_key[stamp.key])
            for (trial, seq), objs in reversed(self._by_key.items()):
                if trial == shown[0] and seq <= shown[1]:
                    return list(objs)
        return []

    def __len__(self) -> int:
        with self._cond:
            return len(self._by_key)
