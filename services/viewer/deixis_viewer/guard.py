"""What the viewer will draw: times and angles it can put on a timeline or a picture; the rest is dropped, counted.

Why: the contract bounds what a stage needs (a finite angle, a count >= 0), not what Rerun can take. A stamp with
`seq = 2**64 - 1` is a valid count but not an int64, Rerun's sequence type, and the viewer died on it; a saccade
at `angle_rad = 1e308` is finite, but its sample column overflowed to infinity; both restarted the viewer ten
times in a fuzz. The viewer checks each message before it draws anything: a time out of int64 or an angle
beyond `ANGLE_LIMIT` drops the message (shown nowhere, counted by reason in the viewer's info); an activation
beyond `ACTIVATION_LIMIT` is clamped to it (counted), since its picture only spans the colour map's range anyway.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Any

import numpy as np

from deixis_proto import (
    CameraFrame,
    EyeState,
    FieldActivation,
    Message,
    Objects,
    PointingEstimate,
    SaccadeCommand,
    SceneTruth,
)

INT64_MAX = 2**63 - 1  # Rerun's sequence timelines are int64
# Angles the viewer draws (saccades, gaze, objects, a field's x range) are image angles in ]-pi, pi] or joint
# angles of a few radians; a field's x range may be any model coordinate, so the bound is wide: well past any
# real angle, and small enough that every sum and product the drawing makes with it stays finite.
ANGLE_LIMIT = 1e3
ACTIVATION_LIMIT = 1e6  # past the colour map's range (scene.U_RANGE) by far; a sum of samples stays finite


def _time_ok(value: int | None) -> bool:
    return value is None or 0 <= value <= INT64_MAX


def _angle_ok(value: float | None) -> bool:
    return value is None or (math.isfinite(value) and abs(value) <= ANGLE_LIMIT)


class Guard:
    """Checks each message before the viewer draws it; `counts` (reason -> messages) is in the viewer's info."""

    def __init__(self) -> None:
        self.dropped: Counter[str] = Counter()
        self.clamped = 0

    def info(self) -> dict[str, Any]:
        return {"dropped_out_of_range": dict(self.dropped), "clamped_activations": self.clamped}

    def reason(self, msg: Message | CameraFrame) -> str | None:
        """Why `msg` cannot be drawn (a short reason naming the field), or None."""
        stamp = getattr(msg, "stamp", None)
        if stamp is not None:
            for name in ("seq", "trial"):
                if not _time_ok(getattr(stamp, name)):
                    return f"stamp.{name}"
        if isinstance(msg, FieldActivation):
            if not _time_ok(msg.step):
                return "step"
            if not (_angle_ok(msg.x_min_rad) and _angle_ok(msg.x_max_rad)):
                return "x_range"
        elif isinstance(msg, SaccadeCommand):
            if not _time_ok(msg.onset_step):
                return "onset_step"
            if not _angle_ok(msg.angle_rad):
                return "angle_rad"
        elif isinstance(msg, EyeState):
            if not (_angle_ok(msg.pan_rad) and _angle_ok(msg.tilt_rad) and _angle_ok(msg.fixation_angle_rad)):
                return "gaze_angle"
        elif isinstance(msg, SceneTruth):
            if not (_angle_ok(msg.ball_angle_rad) and _angle_ok(msg.pointed_angle_rad)):
                return "truth_angle"
        elif isinstance(msg, PointingEstimate | Objects):
            pass  # their angles are bounded by the contract itself (Angle: [-pi, pi])
        return None

    def admit(self, msg: Message | CameraFrame) -> bool:
        """True if `msg` can be drawn; else counted under its reason."""
        why = self.reason(msg)
        if why is not None:
            self.dropped[why] += 1
            return False
        return True

    def activations(self, values: list[float]) -> list[float] | np.ndarray:
        """A field's activations, clamped to +-ACTIVATION_LIMIT (counted) if any lie beyond it."""
        a = np.asarray(values, dtype=np.float64)
        if a.size and float(np.abs(a).max()) > ACTIVATION_LIMIT:
            self.clamped += 1
            return np.clip(a, -ACTIVATION_LIMIT, ACTIVATION_LIMIT)
        return values
