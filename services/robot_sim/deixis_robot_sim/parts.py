"""The parts a scene is made of: the person (Actor), the light, the background, objects and targets.

Why apart from scene.py: these are plain checked values, the same whichever way a scene is written (a file,
the gesture generator, an override); scene.py's Scenario composes them with the timeline, and knobs.py maps the
flat settings onto them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

HANDS = ("right", "left")
SLEEVES = ("long", "short")
BACKGROUNDS = ("plain", "checker", "gradient", "noise")
OBJECT_KINDS = ("ball", "mark")
TARGET_KINDS = ("table", "direction")

RGB = tuple[float, float, float]


def check_rgb(name: str, v: Any) -> RGB:
    if len(v) != 3 or not all(isinstance(c, int | float) and 0.0 <= c <= 1.0 for c in v):
        raise ValueError(f"{name} must be three numbers in [0, 1], got {v!r}")
    return (float(v[0]), float(v[1]), float(v[2]))


def check_positive(obj: object, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise ValueError(f"{n} must be a positive finite number, got {v!r}")


def check_table_angle(what: str, a: Any) -> None:
    if not (isinstance(a, int | float) and math.isfinite(a) and -math.pi < a < 0):
        raise ValueError(f"{what} must lie in ]-pi, 0[ (the table), got {a!r}")


def check_pair(name: str, v: Any) -> tuple[float, float]:
    if len(v) != 2 or not all(isinstance(x, int | float) and math.isfinite(x) for x in v):
        raise ValueError(f"{name} must be two finite numbers, got {v!r}")
    return (float(v[0]), float(v[1]))


@dataclass(frozen=True)
class Actor:
    """The person: arm geometry (metres), handedness, colours, where the pointing shoulder sits."""

    actor_id: str = "default"
    handedness: str = "right"
    upper_arm_m: float = 0.29
    forearm_m: float = 0.26
    palm_m: float = 0.09
    finger_m: float = 0.075
    thickness: float = 1.0
    skin_rgb: RGB = (0.87, 0.68, 0.56)
    sleeve_rgb: RGB = (0.75, 0.2, 0.15)
    shirt_rgb: RGB = (0.75, 0.2, 0.15)
    sleeve: str = "long"
    shoulder_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    elbow_swivel_rad: float = 0.0
    wrist_roll_rad: float = 0.0

    def __post_init__(self) -> None:
        if self.handedness not in HANDS:
            raise ValueError(f"handedness must be one of {HANDS}, got {self.handedness!r}")
        if self.sleeve not in SLEEVES:
            raise ValueError(f"sleeve must be one of {SLEEVES}, got {self.sleeve!r}")
        check_positive(self, "upper_arm_m", "forearm_m", "palm_m", "finger_m", "thickness")
        for n in ("skin_rgb", "sleeve_rgb", "shirt_rgb"):
            object.__setattr__(self, n, check_rgb(n, getattr(self, n)))
        object.__setattr__(self, "shoulder_offset_m", tuple(float(x) for x in self.shoulder_offset_m))
        if len(self.shoulder_offset_m) != 3:
            raise ValueError("shoulder_offset_m must be (dx, dy, dz)")


@dataclass(frozen=True)
class Lighting:
    """The key light's direction (azimuth around z, elevation), its intensity, the ambient level, shadows."""

    intensity: float = 1.0
    azimuth_rad: float = 2.6
    elevation_rad: float = 1.1
    ambient: float = 0.35
    shadows: bool = False

    def __post_init__(self) -> None:
        check_positive(self, "intensity")
        if not 0.0 <= self.ambient <= 1.0:
            raise ValueError(f"ambient must be in [0, 1], got {self.ambient!r}")
        if not 0.05 <= self.elevation_rad <= math.pi / 2:
            raise ValueError("elevation_rad must be in [0.05, pi/2] (a light from above)")


@dataclass(frozen=True)
class Background:
    """The wall's and table's look and the clutter on the table; `family` names the wall texture."""

    family: str = "plain"
    wall_rgb: RGB = (0.8, 0.78, 0.72)
    table_rgb: RGB = (0.62, 0.45, 0.3)
    clutter: int = 0

    def __post_init__(self) -> None:
        if self.family not in BACKGROUNDS:
            raise ValueError(f"background family must be one of {BACKGROUNDS}, got {self.family!r}")
        object.__setattr__(self, "wall_rgb", check_rgb("wall_rgb", self.wall_rgb))
        object.__setattr__(self, "table_rgb", check_rgb("table_rgb", self.table_rgb))
        if not 0 <= self.clutter <= 3:
            raise ValueError(f"clutter must be 0..3 objects, got {self.clutter!r}")


@dataclass(frozen=True)
class SceneObject:
    """A thing in view. `ball`: a ball on the table at `angle_rad`, `distance_px` reference px from the image
    centre; `mark`: a small mark floating `offset_px` (y down) from where the hand holds on target `at`,
    `nearer_m` nearer the eyes than the hand (the cueing task's fixation mark). In view from `appear` until
    `vanish` (seconds or a sum of named times; None: to the end), and only if `visible`."""

    name: str
    kind: str = "ball"
    angle_rad: float = -2 * math.pi / 3
    distance_px: float = 80.0
    radius_m: float | None = None  # None: 0.035 m for a ball, 0.007 m for a mark
    rgb: RGB | None = None  # None: blue for a ball, green for a mark
    visible: bool = True
    appear: float | str = 0.0
    vanish: float | str | None = None
    at: str | None = None
    offset_px: tuple[float, float] = (0.0, -8.0)
    nearer_m: float = 0.04

    def __post_init__(self) -> None:
        if self.kind not in OBJECT_KINDS:
            raise ValueError(f"object {self.name!r}: kind must be one of {OBJECT_KINDS}, got {self.kind!r}")
        ball = self.kind == "ball"
        if ball:
            check_table_angle(f"object {self.name!r} angle_rad", self.angle_rad)
        radius = self.radius_m if self.radius_m is not None else (0.035 if ball else 0.007)
        object.__setattr__(self, "radius_m", float(radius))
        object.__setattr__(self, "rgb", check_rgb(f"object {self.name!r} rgb",
                                             self.rgb or ((0.1, 0.25, 0.9) if ball else (0.15, 0.7, 0.2))))
        check_positive(self, "distance_px", "radius_m")
        if not ball and not (0.002 <= radius <= 0.03 and 0.0 <= self.nearer_m <= 0.2):
            raise ValueError(f"mark {self.name!r}: radius_m must be in [0.002, 0.03] m and nearer_m in [0, 0.2] m")
        object.__setattr__(self, "offset_px", check_pair(f"object {self.name!r} offset_px", self.offset_px))

    @property
    def size_m(self) -> float:
        """Its radius in metres (the kind's default filled in)."""
        assert self.radius_m is not None
        return self.radius_m

    @property
    def colour(self) -> RGB:
        """Its colour (the kind's default filled in)."""
        assert self.rgb is not None
        return self.rgb


@dataclass(frozen=True)
class Target:
    """A place a finger points at that is no object: `table`, the table point seen at `angle_rad`,
    `distance_px` from the image centre; `direction`, a finger direction that projects to `angle_rad`, tipped
    `toward_camera_rad` out of the image plane (the target is where it meets the table)."""

    name: str
    kind: str = "table"
    angle_rad: float = -math.pi / 6
    distance_px: float = 80.0
    toward_camera_rad: float = 0.3

    def __post_init__(self) -> None:
        if self.kind not in TARGET_KINDS:
            raise ValueError(f"target {self.name!r}: kind must be one of {TARGET_KINDS}, got {self.kind!r}")
        check_table_angle(f"target {self.name!r} angle_rad (the pointed angle)", self.angle_rad)
        check_positive(self, "distance_px")
