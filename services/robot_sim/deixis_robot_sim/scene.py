"""The Scenario type: one trial's scene as a list of objects, the places pointed at, and a timeline of the
person's gesture segments, checked as it is built, and built from plain data (`from_dict`).

Why composed: the paper's three cases, a second gesture to a second object, the cueing task's cues and the
thousands of randomised training gestures are all the same few parts (balls and marks on the table, a place a
finger points at, a hand that rests, reaches, holds, turns, retracts, appears or is away), so a scene is a list of
those parts, as dm_control builds a task from parts, and a new study writes a file, not a field and a branch.
Angles follow proto/'s convention: image-plane angles around the image centre, y up, so the table half of the
image is ]-pi, 0[. The flat settings (`ball_angle_rad`, `hold_s`...) are knobs.py's; the files, scenario.py's.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from . import cue as cueing
from .knobs import DEFAULT_TIMES, apply, drop_none, gesture_of
from .parts import Actor, Background, Lighting, SceneObject, Target, check_pair, check_positive
from .timeline import Segment, resolve, seconds, starts_s

DISTRACTORS = ("none", "sway", "idle_hand")
HAND_SHAPES = ("index", "whole", "bent", "fist")
MAX_BALLS = 2  # the scene's ball bodies (assets/scene.xml): ball, ball2


@dataclass(frozen=True)
class Scenario:
    """One trial's scene: objects, targets, the person's timeline and how it all looks. Times in seconds from
    the trial's start (frame 0 is t = 0); `times` names the ones the timeline's segments refer to.

    Distances in pixels (`*_px`) are reference pixels of a 240-px-high image (the paper's 320x240); they scale
    with the rendered height, so one scenario is the same scene at any resolution.

    The hand: its index knuckle holds at `hand_px` from the image centre, `hand_depth_m` along the ray. A
    natural reach (pose `line`) starts retracted back along the pointing line, the knuckle `reach_px[0]`
    reference px behind its hold place in the image, `reach_px[1]` across it (counter-clockwise positive),
    `reach_depth_m` farther from the camera, the finger pitched down; pose `table`: lying on the table at
    `rest_px` (left of the centre for a right hand), where the other hand lies too. hand_shape: `index`, `whole`
    (all fingers extended), `bent` (the index tip curled 15 degrees; aimed at a `direction` target so that the
    line from the curled tip to the target is the pointed angle), `fist` (no finger: the motion cue's).
    distractor: motion that is not the gesture (`sway` of the torso, the other hand sliding: `idle_hand`), a
    sinusoid of `distractor_amp_m` at `distractor_hz`. An empty timeline: nobody is there.
    """

    name: str = "custom"
    seed: int = 0
    duration_s: float = 2.0
    times: Mapping[str, float] = field(default_factory=dict, hash=False)
    objects: tuple[SceneObject, ...] = (SceneObject("ball"),)
    targets: tuple[Target, ...] = ()
    timeline: tuple[Segment, ...] = ()
    hand_px: tuple[float, float] = (0.0, 0.0)
    hand_depth_m: float = 0.55
    rest_px: tuple[float, float] = (95.0, 40.0)
    reach_px: tuple[float, float] = (75.0, 0.0)
    reach_depth_m: float = 0.08
    hand_shape: str = "index"
    camera_noise_sigma: float = 0.0
    camera_jitter_rad: float = 0.0
    distractor: str = "none"
    distractor_amp_m: float = 0.04
    distractor_hz: float = 0.8
    actor: Actor = field(default_factory=Actor)
    lighting: Lighting = field(default_factory=Lighting)
    background: Background = field(default_factory=Background)

    def __post_init__(self) -> None:
        check_positive(self, "duration_s", "hand_depth_m")
        times = dict(self.times)
        for k, v in times.items():
            if not (k.isidentifier() and isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ValueError(f"times: {k} must be a name with a number of seconds >= 0, got {v!r}")
        object.__setattr__(self, "times", {k: float(v) for k, v in times.items()})
        if self.camera_noise_sigma < 0 or self.camera_jitter_rad < 0:
            raise ValueError("camera_noise_sigma and camera_jitter_rad must be >= 0")
        if self.hand_shape not in HAND_SHAPES:
            raise ValueError(f"hand_shape must be one of {HAND_SHAPES}, got {self.hand_shape!r}")
        if self.distractor not in DISTRACTORS:
            raise ValueError(f"distractor must be one of {DISTRACTORS}, got {self.distractor!r}")
        if not (0 <= self.distractor_amp_m <= 0.15 and 0 <= self.distractor_hz <= 5):
            raise ValueError("distractor_amp_m must be in [0, 0.15] m and distractor_hz in [0, 5]")
        if not 0 <= self.reach_depth_m <= 0.3:
            raise ValueError(f"reach_depth_m must be in [0, 0.3] m, got {self.reach_depth_m!r}")
        for n in ("hand_px", "rest_px", "reach_px"):
            object.__setattr__(self, n, check_pair(n, getattr(self, n)))
        self._check_parts()

    def _check_parts(self) -> None:
        names = [o.name for o in self.objects] + [t.name for t in self.targets]
        if len(set(names)) != len(names):
            raise ValueError(f"object and target names must be unique, got {names}")
        balls = sum(o.kind == "ball" for o in self.objects)
        if not 1 <= balls <= MAX_BALLS or sum(o.kind == "mark" for o in self.objects) > 1:
            raise ValueError(f"a scene holds one or {MAX_BALLS} balls (the first is SceneTruth's) and at most one mark")
        aims = {o.name for o in self.objects if o.kind == "ball"} | {t.name for t in self.targets}
        for i, s in enumerate(self.timeline):
            if s.at is not None and s.at not in aims:
                raise ValueError(f"timeline[{i}] ({s.kind}) points at {s.at!r}, which is no ball or target "
                                 f"({sorted(aims)})")
        if self.timeline and self.timeline[0].at is None and not any(s.at for s in self.timeline):
            raise ValueError("a timeline needs a target: name one with `at` (a ball or a target)")
        resolve(self.timeline, self.times)
        for o in self.objects:
            for what, v in (("appear", o.appear), ("vanish", o.vanish)):
                if v is not None:
                    seconds(v, self.times, f"object {o.name!r} {what}")
            if o.kind == "mark" and (o.at or self.first_at) not in aims:
                raise ValueError(f"mark {o.name!r} sits at the hand on a target: give `at` (a ball or a target)")

    # --- the composition read back ---------------------------------------------------------------------
    @property
    def first_at(self) -> str | None:
        """The first target the timeline names (None: nobody points)."""
        return next((s.at for s in self.timeline if s.at is not None), None)

    def part(self, name: str) -> SceneObject | Target:
        """An object or a target by name."""
        parts: tuple[SceneObject | Target, ...] = (*self.objects, *self.targets)
        for p in parts:
            if p.name == name:
                return p
        raise KeyError(name)

    def time_s(self, value: float | str) -> float:
        """A time of this scenario in seconds (a number or a sum of its named times)."""
        return seconds(value, self.times, "time")

    # --- the flat view the generator, the scene variation and the studies read --------------------------
    @property
    def ball(self) -> SceneObject:
        return next(o for o in self.objects if o.kind == "ball")

    @property
    def ball_angle_rad(self) -> float:
        return self.ball.angle_rad

    @property
    def ball_distance_px(self) -> float:
        return self.ball.distance_px

    @property
    def ball_visible(self) -> bool:
        return self.ball.visible

    @property
    def gesture(self) -> str:
        """`none` (nobody), `rest` (a hand that never points) or `point`."""
        return gesture_of([dataclasses.asdict(s) for s in self.timeline])

    @property
    def target(self) -> str:
        """What the first target is: `ball` (an object) or a target's kind (`table`, `direction`)."""
        at = self.first_at
        part = self.part(at) if at is not None else None
        return part.kind if isinstance(part, Target) else "ball"

    @property
    def pointed_angle_rad(self) -> float | None:
        """The first target's angle when it is no object."""
        at = self.first_at
        part = self.part(at) if at is not None else None
        return part.angle_rad if isinstance(part, Target) else None

    @property
    def aims_at(self) -> float | None:
        """The image angle the first gesture points at by construction, None when nobody points."""
        if self.gesture != "point":
            return None
        at = self.first_at
        assert at is not None
        return self.part(at).angle_rad

    @property
    def shape(self) -> str:
        return self.hand_shape

    def _time(self, name: str) -> float:
        return self.times.get(name, DEFAULT_TIMES.get(name, 0.0))

    @property
    def onset_s(self) -> float:
        return self._time("onset_s")

    @property
    def transport_s(self) -> float:
        return self._time("transport_s")

    @property
    def hold_s(self) -> float | None:
        return self.times.get("hold_s")

    @property
    def switch_s(self) -> float | None:
        return self.times.get("switch_s")

    @property
    def switch_move_s(self) -> float:
        """From `switch_s` to the start of the last hold: how long the hand moves to its second target."""
        assert self.switch_s is not None
        starts = starts_s(resolve(self.timeline, self.times))
        last = max((i for i, s in enumerate(self.timeline) if s.kind == "hold"), default=None)
        start = starts[last] if last is not None else None
        return (start if start is not None else self.switch_s) - self.switch_s

    @property
    def cue(self) -> cueing.Cue | None:
        """The cue a cueing scenario's timeline makes (one with the named time `soa_s`); None elsewhere."""
        if "soa_s" not in self.times:
            return None
        return cueing.describe(self.timeline, self.hand_shape, self.times["soa_s"])

    def to_dict(self) -> dict[str, Any]:
        """Plain data, TOML-ready (None values are dropped)."""
        return drop_none(dataclasses.asdict(self))

    def replace(self, **changes: Any) -> Scenario:
        """A copy with fields, dotted fields (`actor.handedness`) or the flat settings of `KNOBS` changed."""
        return from_dict(apply(self.to_dict(), changes))


def _build(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, dict):
        raise ValueError(f"{where} must be a table, got {data!r}")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"{where}: unknown key {unknown[0]!r}; valid keys are {', '.join(sorted(names))}")
    kwargs = {k: (tuple(v) if isinstance(v, list) else v) for k, v in data.items()}
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{where}: {e}") from None


TABLES: dict[str, type] = {"actor": Actor, "lighting": Lighting, "background": Background}
LISTS: dict[str, type] = {"objects": SceneObject, "targets": Target, "timeline": Segment}


def from_dict(data: Mapping[str, Any]) -> Scenario:
    """A Scenario from plain data (tables actor, lighting, background, times; arrays of tables objects, targets,
    timeline); an unknown key, table or segment kind fails, naming it."""
    data = dict(data)
    parts: dict[str, Any] = {}
    for key, cls in TABLES.items():
        if key in data:
            parts[key] = _build(cls, data.pop(key), key)
    for key, cls in LISTS.items():
        if key in data:
            items = data.pop(key)
            if not isinstance(items, list | tuple):
                raise ValueError(f"{key} must be an array of tables ([[{key}]])")
            parts[key] = tuple(_build(cls, x, f"{key}[{i}]") for i, x in enumerate(items))
    if "times" in data and not isinstance(data["times"], dict):
        raise ValueError("times must be a table of named seconds")
    return _build(Scenario, {**data, **parts}, "scenario")
