"""The person's pointing gesture: its phase on the timeline, hand poses and their blend, and an analytic arm solve.

Why analytic and kinematic: the gesture must be exactly repeatable and must end with the index finger on the
line to its target (the ground truth of the training set and the congruent/incongruent cases depends on it),
and nothing in the scene pushes the arm. So the hand's pose is planned (from pose to pose along the segments
of timeline.py, on a minimum-jerk profile, Flash & Hogan's smooth reach), the wrist follows from the hand, and a
two-link solve with an elbow swivel places the elbow; MuJoCo only draws the segments (mocap bodies) where this
module puts them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .scenario import Scenario
from .timeline import min_jerk as min_jerk  # the profile's home is timeline.py; the arm's callers find it here
from .timeline import phase, resolve

UP = np.array([0.0, 0.0, 1.0])


def phase_at(scn: Scenario, t_s: float) -> tuple[str, float]:
    """The gesture phase at time `t_s` and the current segment's blend from its start pose (0) to its end (1)."""
    _, name, s = phase(resolve(scn.timeline, scn.times), t_s)
    return name, s


def unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    if n < 1e-12:
        raise ValueError("zero-length direction")
    return v / n


@dataclass(frozen=True)
class HandPose:
    """Where the index knuckle is, where the index finger points, and where the back of the hand faces."""

    knuckle: np.ndarray
    direction: np.ndarray
    back: np.ndarray

    @staticmethod
    def make(knuckle: np.ndarray, direction: np.ndarray, roll_rad: float = 0.0) -> HandPose:
        """A hand with its back as close to up as the direction allows, then rolled about the finger."""
        d = unit(np.asarray(direction, dtype=float))
        ref = UP if abs(float(np.dot(d, UP))) < 0.95 else np.array([1.0, 0.0, 0.0])
        back = unit(ref - np.dot(ref, d) * d)
        side = np.cross(back, d)
        back = math.cos(roll_rad) * back + math.sin(roll_rad) * side
        return HandPose(np.asarray(knuckle, dtype=float), d, back)


def blend(a: HandPose, b: HandPose, s: float) -> HandPose:
    """Interpolate two hand poses: the knuckle linearly, the finger and the back of the hand by slerp."""
    if s <= 0.0:
        return a
    if s >= 1.0:
        return b
    knuckle = (1.0 - s) * a.knuckle + s * b.knuckle
    direction = _slerp(a.direction, b.direction, s)
    back = _slerp(a.back, b.back, s)
    back = unit(back - np.dot(back, direction) * direction)
    return HandPose(knuckle, direction, back)


def _slerp(u: np.ndarray, v: np.ndarray, s: float) -> np.ndarray:
    c = max(-1.0, min(1.0, float(np.dot(u, v))))
    omega = math.acos(c)
    if omega < 1e-6:
        return unit((1.0 - s) * u + s * v)
    so = math.sin(omega)
    return unit((math.sin((1.0 - s) * omega) * u + math.sin(s * omega) * v) / so)


def elbow(shoulder: np.ndarray, wrist: np.ndarray, upper_m: float, fore_m: float, swivel_rad: float,
          side: float, hand_dir: np.ndarray | None = None) -> np.ndarray:
    """The elbow of a two-link arm from shoulder to wrist, turned by `swivel_rad` from its rest choice.

    The rest choice: with `hand_dir`, the elbow on its circle that lines the forearm up best with the hand
    (people point with a nearly straight wrist), kept within 80 degrees of hanging down and out; without,
    hanging down and out. `side` is +1 for a shoulder on the person's right (+y), -1 on the left. Out of
    reach, the arm straightens towards the wrist (the hand then leads the arm by the missing distance).
    """
    axis = wrist - shoulder
    d = float(np.linalg.norm(axis))
    n = axis / d
    lo, hi = abs(upper_m - fore_m) + 1e-4, upper_m + fore_m - 1e-4
    dc = min(hi, max(lo, d))
    a = (upper_m**2 - fore_m**2 + dc**2) / (2.0 * dc)
    r = math.sqrt(max(0.0, upper_m**2 - a**2))
    ref = np.array([0.0, 0.6 * side, -1.0])
    e1 = ref - np.dot(ref, n) * n
    e1 = unit(e1) if np.linalg.norm(e1) > 1e-6 else unit(np.cross(n, UP))
    e2 = np.cross(n, e1)
    phi = swivel_rad * side
    if hand_dir is not None:
        best = math.atan2(-float(np.dot(hand_dir, e2)), -float(np.dot(hand_dir, e1)))
        phi += max(-1.4, min(1.4, best))
    return shoulder + a * n + r * (math.cos(phi) * e1 + math.sin(phi) * e2)


def reachable_shoulder(shoulder: np.ndarray, wrists: list[np.ndarray], upper_m: float, fore_m: float,
                       slack: float = 0.95) -> np.ndarray:
    """Move the shoulder (the person leans) along the line to the farthest wrist until every wrist is reached."""
    reach = slack * (upper_m + fore_m)
    s = np.asarray(shoulder, dtype=float).copy()
    for _ in range(4):
        far = max(wrists, key=lambda w: float(np.linalg.norm(w - s)))
        d = float(np.linalg.norm(far - s))
        if d <= reach:
            break
        s = s + (d - reach) * (far - s) / d
    return s


def segment_frame(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Midpoint and rotation (local z from a to b) of a limb segment's body."""
    z = unit(b - a)
    ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = unit(np.cross(ref, z))
    y = np.cross(z, x)
    return 0.5 * (a + b), np.column_stack([x, y, z])


def hand_frame(pose: HandPose, palm_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The hand body's origin (the wrist) and rotation (x along the finger, z out of the back of the hand)."""
    x = pose.direction
    z = pose.back
    y = np.cross(z, x)
    return pose.knuckle - palm_m * x, np.column_stack([x, y, z])
