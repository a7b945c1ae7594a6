"""Scenarios as data: what the scene holds and how the person moves, read from TOML and overridable.

Why data: the paper's three cases (object only, congruent, incongruent pointing), a user's variant and the
thousands of randomised gestures of the training set are all the same few numbers (where the ball is, where
the finger points, when the hand moves, who the actor is, the light and the background), so they are files
and dataclasses, not code paths. Angles follow proto/'s convention: image-plane angles around the image
centre, y up, so the table half of the image is ]-pi, 0[.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from . import cue as cueing
from .cue import Cue

GESTURES = ("none", "rest", "point")
TARGETS = ("ball", "table", "direction")
HANDS = ("right", "left")
SLEEVES = ("long", "short")
BACKGROUNDS = ("plain", "checker", "gradient", "noise")
PAPER = ("object", "congruent", "incongruent")


def _shipped() -> tuple[str, ...]:
    """The built-in scenarios: every TOML file shipped in assets/, the paper's three first. Found, not listed,
    so that `--help` and the error lines name a new scene file the moment it is shipped."""
    names = {f.name[: -len(".toml")] for f in resources.files("deixis_robot_sim").joinpath("assets").iterdir()
             if f.name.endswith(".toml")}
    return (*(n for n in PAPER if n in names), *sorted(names - set(PAPER)))


BUILTIN = _shipped()
DISTRACTORS = ("none", "sway", "idle_hand")
HAND_SHAPES = ("index", "whole", "bent")
REACH_FROM = ("line", "table")
SWITCH_FROM = ("hold", "line")

RGB = tuple[float, float, float]


def _rgb(name: str, v: Any) -> RGB:
    if len(v) != 3 or not all(isinstance(c, int | float) and 0.0 <= c <= 1.0 for c in v):
        raise ValueError(f"{name} must be three numbers in [0, 1], got {v!r}")
    return (float(v[0]), float(v[1]), float(v[2]))


def _positive(obj: object, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise ValueError(f"{n} must be a positive finite number, got {v!r}")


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
        _positive(self, "upper_arm_m", "forearm_m", "palm_m", "finger_m", "thickness")
        for n in ("skin_rgb", "sleeve_rgb", "shirt_rgb"):
            object.__setattr__(self, n, _rgb(n, getattr(self, n)))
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
        _positive(self, "intensity")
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
        object.__setattr__(self, "wall_rgb", _rgb("wall_rgb", self.wall_rgb))
        object.__setattr__(self, "table_rgb", _rgb("table_rgb", self.table_rgb))
        if not 0 <= self.clutter <= 3:
            raise ValueError(f"clutter must be 0..3 objects, got {self.clutter!r}")


@dataclass(frozen=True)
class Scenario:
    """One trial's scene and gesture. Times in seconds from the trial's start (frame 0 is t = 0).

    Distances in pixels (`*_px`) are reference pixels of a 240-px-high image (the paper's 320x240); they scale
    with the rendered height, so one scenario is the same scene at any resolution.

    gesture: `none` (nobody there: the ball only), `rest` (the hand lies on the table all along: a negative
    example), `point` (rest until `onset_s`, minimum-jerk transport for `transport_s`, hold for `hold_s`
    (None: to the end), then retract for `retract_s`).
    target: `ball` (point at the ball), `table` (at the table point seen at `pointed_angle_rad`,
    `target_distance_px` from the image centre), `direction` (a finger direction that projects to
    `pointed_angle_rad`, tipped `toward_camera_rad` out of the image plane; the target is where it meets the
    table). distractor: motion that is not the gesture (`sway` of the torso, the other hand sliding:
    `idle_hand`), a sinusoid of `distractor_amp_m` at `distractor_hz`. hand_shape: `index` (extended index
    finger), `whole` (all fingers extended), `bent` (the index tip curled 15 degrees; with a
    `direction` target the hand is aimed so that the line from the curled tip to the target is the pointed angle).
    object2_angle_rad: a second ball on the table at that image angle, `object2_distance_px` from the centre, of
    colour `object2_rgb` (None: no second object). switch_s: with a second object, the time at which the held
    hand turns from its first target to the second object, then holds to the end (None: one gesture); how it
    gets there is `switch_from`: `hold` (the hand turns where it is, a minimum-jerk move of `transport_s`) or
    `line` (the person points anew: the hand pulls back in `switch_retract_s` to the start of a natural reach
    along the line to the second object, as `reach_from = "line"` places it, then reaches out along that line in
    `transport_s`, so the motion carries the new direction as the first reach's does).
    reach_from: where a pointing hand starts. `line` (a natural reach): retracted back along the pointing line,
    the knuckle `reach_px[0]` reference px behind its hold place in the image (against the pointed direction),
    `reach_px[1]` across it (counter-clockwise positive), `reach_depth_m` farther from the camera (towards the
    person), the finger pitched down; the reach then extends along the pointing direction, so the hand's motion
    carries it. `table`: the hand lies on the table at `rest_px` (left of the centre for a right hand). A `rest`
    gesture (and the other hand) always lies on the table at `rest_px`.
    cue: the pointing-cueing task (cue.py): None for every other scenario; a Cue (kind, SOA) makes the hand
    appear at `onset_s` and make that cue, the ball hidden until `onset_s + soa_s`, a fixation mark at the hand.
    """

    name: str = "custom"
    seed: int = 0
    duration_s: float = 2.0
    ball_angle_rad: float = -2 * math.pi / 3
    ball_distance_px: float = 80.0
    ball_radius_m: float = 0.035
    ball_rgb: RGB = (0.1, 0.25, 0.9)
    ball_visible: bool = True
    object2_angle_rad: float | None = None
    object2_distance_px: float = 80.0
    object2_radius_m: float = 0.035
    object2_rgb: RGB = (0.15, 0.7, 0.2)
    switch_s: float | None = None
    switch_from: str = "hold"
    switch_retract_s: float = 0.2
    gesture: str = "point"
    target: str = "ball"
    pointed_angle_rad: float | None = None
    target_distance_px: float = 80.0
    toward_camera_rad: float = 0.3
    onset_s: float = 0.1
    transport_s: float = 0.4
    hold_s: float | None = None
    retract_s: float = 0.4
    hand_px: tuple[float, float] = (0.0, 0.0)
    hand_depth_m: float = 0.55
    rest_px: tuple[float, float] = (95.0, 40.0)
    reach_from: str = "line"
    reach_px: tuple[float, float] = (75.0, 0.0)
    reach_depth_m: float = 0.08
    camera_noise_sigma: float = 0.0
    camera_jitter_rad: float = 0.0
    hand_shape: str = "index"
    distractor: str = "none"
    distractor_amp_m: float = 0.04
    distractor_hz: float = 0.8
    actor: Actor = field(default_factory=Actor)
    lighting: Lighting = field(default_factory=Lighting)
    background: Background = field(default_factory=Background)
    cue: Cue | None = None

    def __post_init__(self) -> None:
        if self.gesture not in GESTURES:
            raise ValueError(f"gesture must be one of {GESTURES}, got {self.gesture!r}")
        if self.target not in TARGETS:
            raise ValueError(f"target must be one of {TARGETS}, got {self.target!r}")
        if not -math.pi < self.ball_angle_rad < 0:
            raise ValueError(f"ball_angle_rad must lie in ]-pi, 0[ (the table), got {self.ball_angle_rad!r}")
        if self.target != "ball":
            a = self.pointed_angle_rad
            if a is None or not (math.isfinite(a) and -math.pi < a < 0):
                raise ValueError(f"pointed_angle_rad must lie in ]-pi, 0[ for target {self.target!r}, got {a!r}")
        _positive(self, "duration_s", "ball_distance_px", "ball_radius_m", "target_distance_px",
                  "transport_s", "retract_s", "hand_depth_m")
        if self.onset_s < 0 or self.camera_noise_sigma < 0 or self.camera_jitter_rad < 0:
            raise ValueError("onset_s, camera_noise_sigma and camera_jitter_rad must be >= 0")
        if self.hand_shape not in HAND_SHAPES:
            raise ValueError(f"hand_shape must be one of {HAND_SHAPES}, got {self.hand_shape!r}")
        if self.distractor not in DISTRACTORS:
            raise ValueError(f"distractor must be one of {DISTRACTORS}, got {self.distractor!r}")
        if not (0 <= self.distractor_amp_m <= 0.15 and 0 <= self.distractor_hz <= 5):
            raise ValueError("distractor_amp_m must be in [0, 0.15] m and distractor_hz in [0, 5]")
        if self.reach_from not in REACH_FROM:
            raise ValueError(f"reach_from must be one of {REACH_FROM}, got {self.reach_from!r}")
        if not 0 <= self.reach_depth_m <= 0.3:
            raise ValueError(f"reach_depth_m must be in [0, 0.3] m, got {self.reach_depth_m!r}")
        if len(self.reach_px) != 2 or not all(math.isfinite(float(x)) for x in self.reach_px):
            raise ValueError(f"reach_px must be two finite numbers, got {self.reach_px!r}")
        if self.hold_s is not None and self.hold_s < 0:
            raise ValueError("hold_s must be >= 0 or None (hold to the end)")
        object.__setattr__(self, "ball_rgb", _rgb("ball_rgb", self.ball_rgb))
        object.__setattr__(self, "object2_rgb", _rgb("object2_rgb", self.object2_rgb))
        self._check_second_object()
        if self.cue is not None:
            cueing.check(self)
        object.__setattr__(self, "hand_px", tuple(float(x) for x in self.hand_px))
        object.__setattr__(self, "rest_px", tuple(float(x) for x in self.rest_px))
        object.__setattr__(self, "reach_px", tuple(float(x) for x in self.reach_px))

    def _check_second_object(self) -> None:
        a = self.object2_angle_rad
        if a is not None and not (math.isfinite(a) and -math.pi < a < 0):
            raise ValueError(f"object2_angle_rad must lie in ]-pi, 0[ (the table) or be unset, got {a!r}")
        _positive(self, "object2_distance_px", "object2_radius_m")
        if self.switch_from not in SWITCH_FROM:
            raise ValueError(f"switch_from must be one of {SWITCH_FROM}, got {self.switch_from!r}")
        _positive(self, "switch_retract_s")
        if self.switch_s is not None:
            if a is None or self.gesture != "point":
                raise ValueError("switch_s needs a pointing gesture and a second object (object2_angle_rad)")
            if self.hold_s is not None:
                raise ValueError("switch_s and hold_s exclude each other (after the switch the hand holds to the end)")
            if not (math.isfinite(self.switch_s) and self.switch_s >= self.onset_s + self.transport_s):
                raise ValueError(f"switch_s must come after the first reach ends "
                                 f"({self.onset_s + self.transport_s:g} s), got {self.switch_s!r}")

    @property
    def switch_move_s(self) -> float:
        """How long the hand moves at the switch: the turn, or the pull-back and the new reach."""
        return self.transport_s + (self.switch_retract_s if self.switch_from == "line" else 0.0)

    @property
    def shape(self) -> str:
        """The hand shape drawn: hand_shape, or `fist` (no finger extended) for a `motion` cue, a hand that moves
        with no finger pointing (a fist is no scenario's hand_shape: it is that cue's)."""
        return "fist" if self.cue is not None and self.cue.kind == "motion" else self.hand_shape

    @property
    def aims_at(self) -> float | None:
        """The image angle the gesture points at by construction, None when nobody points."""
        if self.gesture != "point":
            return None
        return self.ball_angle_rad if self.target == "ball" else self.pointed_angle_rad

    def to_dict(self) -> dict[str, Any]:
        """Plain data (TOML-ready apart from None values, which are dropped)."""
        return _drop_none(dataclasses.asdict(self))

    def replace(self, **changes: Any) -> Scenario:
        """A copy with top-level or dotted (`actor.handedness`) fields changed."""
        return from_dict(_merge(self.to_dict(), changes))


def _drop_none(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (_drop_none(v) if isinstance(v, dict) else v) for k, v in d.items() if v is not None}


def _merge(base: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    for key, value in changes.items():
        head, _, rest = key.partition(".")
        if rest:
            out[head] = _merge(out.get(head, {}), {rest: value})
        elif isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _build(cls: type, data: dict[str, Any], where: str) -> Any:
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; valid keys are {sorted(names)}")
    kwargs = {k: (tuple(v) if isinstance(v, list) else v) for k, v in data.items()}
    return cls(**kwargs)


def from_dict(data: dict[str, Any]) -> Scenario:
    """A Scenario from plain data (nested tables `actor`, `lighting`, `background`); unknown keys fail."""
    data = dict(data)
    parts = {}
    for key, cls in (("actor", Actor), ("lighting", Lighting), ("background", Background), ("cue", Cue)):
        sub = data.pop(key, None if cls is Cue else {})
        if sub is None:
            continue
        if not isinstance(sub, dict):
            raise ValueError(f"{key} must be a table")
        parts[key] = _build(cls, sub, key)
    return _build(Scenario, {**data, **parts}, "scenario")


def load_scenario(name_or_path: str | Path = "congruent", **overrides: Any) -> Scenario:
    """A built-in scenario by name (object, congruent, incongruent) or a TOML file, with overrides applied.

    Overrides are keyword fields, dotted for nested ones via a dict: `load_scenario("congruent", seed=3,
    **{"actor.handedness": "left"})`; a value of None leaves the file's value.
    """
    text = str(name_or_path)
    if text in BUILTIN:
        raw = resources.files("deixis_robot_sim").joinpath(f"assets/{text}.toml").read_text()
        where = f"built-in scenario {text!r}"
    else:
        path = Path(text)
        if not path.is_file():
            raise ValueError(f"scenario {text!r} is neither a built-in {BUILTIN} nor a TOML file")
        raw, where = path.read_text(), str(path)
    try:
        data = tomllib.loads(raw)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{where}: not valid TOML: {e}") from None
    changes = {k: v for k, v in overrides.items() if v is not None}
    try:
        return from_dict(_merge(data, changes))
    except (TypeError, ValueError) as e:
        raise ValueError(f"{where}: {e}") from None
