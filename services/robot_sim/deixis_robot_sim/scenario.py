"""Scenarios as data: a list of objects, the places pointed at, and a timeline of the person's gesture segments.

Why composed: the paper's three cases, a second gesture to a second object, the cueing task's cues and the
thousands of randomised training gestures are all the same few parts (balls and marks on the table, a place a
finger points at, a hand that rests, reaches, holds, turns, retracts, appears or is away), so a scene is a list of
those parts, as dm_control builds a task from parts, and a new study writes a file, not a field and a branch.
Angles follow proto/'s convention: image-plane angles around the image centre, y up, so the table half of the
image is ]-pi, 0[.

The flat settings users pass (`ball_angle_rad`, `pointed_angle_rad`, `onset_s`, `hold_s`, a cue's kind...) are
mapped onto the composition by `replace` (`KNOBS` lists them), and `pointing` builds one pointing gesture from
them, for the gesture generator.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from . import cue as cueing
from .parts import BACKGROUNDS as BACKGROUNDS  # the gesture generator's families
from .parts import (
    RGB,
    TARGET_KINDS,
    Actor,
    Background,
    Lighting,
    SceneObject,
    Target,
    check_pair,
    check_positive,
    check_table_angle,
)
from .timeline import Segment, names_in, point_segments, resolve, seconds, starts_s

PAPER = ("object", "congruent", "incongruent")
DISTRACTORS = ("none", "sway", "idle_hand")
HAND_SHAPES = ("index", "whole", "bent", "fist")
MAX_BALLS = 2  # the scene's ball bodies (assets/scene.xml): ball, ball2
POINTED = "pointed"  # the name `pointing` and the overrides give the place a finger points at
DEFAULT_TIMES = {"onset_s": 0.1, "transport_s": 0.4, "retract_s": 0.4}  # a gesture's timing where a file has none


def _shipped() -> tuple[str, ...]:
    """The built-in scenarios: every TOML file shipped in assets/, the paper's three first. Found, not listed,
    so that `--help` and the error lines name a new scene file the moment it is shipped."""
    names = {f.name[: -len(".toml")] for f in resources.files("deixis_robot_sim").joinpath("assets").iterdir()
             if f.name.endswith(".toml")}
    return (*(n for n in PAPER if n in names), *sorted(names - set(PAPER)))


BUILTIN = _shipped()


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
        return _gesture([dataclasses.asdict(s) for s in self.timeline])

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
        return _drop_none(dataclasses.asdict(self))

    def replace(self, **changes: Any) -> Scenario:
        """A copy with fields, dotted fields (`actor.handedness`) or the flat settings of `KNOBS` changed."""
        return from_dict(apply(self.to_dict(), changes))


def pointing(*, gesture: str = "point", target: str = "ball", pointed_angle_rad: float | None = None,
             target_distance_px: float = 80.0, toward_camera_rad: float = 0.3, onset_s: float = 0.1,
             transport_s: float = 0.4, hold_s: float | None = None, retract_s: float = 0.4, reach_from: str = "line",
             ball_angle_rad: float = -2 * math.pi / 3, ball_distance_px: float = 80.0, ball_radius_m: float = 0.035,
             ball_rgb: RGB = (0.1, 0.25, 0.9), ball_visible: bool = True, **rest: Any) -> Scenario:
    """One pointing gesture from the flat settings: a ball, the place pointed at (the ball, or a `table` or
    `direction` target at `pointed_angle_rad`), and `timeline.point_segments` timed by onset, transport, hold and
    retract. `rest` takes Scenario's own fields."""
    ball = SceneObject("ball", angle_rad=ball_angle_rad, distance_px=ball_distance_px, radius_m=ball_radius_m,
                       rgb=ball_rgb, visible=ball_visible)
    targets: tuple[Target, ...] = ()
    if target != "ball":
        if pointed_angle_rad is None:
            raise ValueError(f"pointed_angle_rad must lie in ]-pi, 0[ for target {target!r}, got None")
        targets = (Target(POINTED, target, pointed_angle_rad, target_distance_px, toward_camera_rad),)
    times = {"onset_s": onset_s, "transport_s": transport_s, "retract_s": retract_s}
    if hold_s is not None:
        times["hold_s"] = hold_s
    if reach_from not in ("line", "table"):
        raise ValueError(f"reach_from must be one of ('line', 'table'), got {reach_from!r}")
    timeline = point_segments(gesture, "ball" if target == "ball" else POINTED, reach_from, hold_s is not None)
    return Scenario(times=times, objects=(ball,), targets=targets, timeline=timeline, **rest)


# --- the flat settings, mapped onto the composition ---------------------------------------------------------
BALL_KNOBS = {"ball_angle_rad": "angle_rad", "ball_distance_px": "distance_px", "ball_radius_m": "radius_m",
              "ball_rgb": "rgb", "ball_visible": "visible"}
TARGET_KNOBS = {"pointed_angle_rad": "angle_rad", "target_distance_px": "distance_px",
                "toward_camera_rad": "toward_camera_rad"}
TIME_KNOBS = ("onset_s", "transport_s", "retract_s", "switch_s", "switch_retract_s")
KNOBS = (*BALL_KNOBS, *TARGET_KNOBS, *TIME_KNOBS, "hold_s", "gesture", "target", "cue.kind", "cue.soa_s")


def apply(data: dict[str, Any], changes: Mapping[str, Any]) -> dict[str, Any]:
    """Scenario data with `changes` applied: Scenario's fields (dotted into its tables) as they are, and the
    flat settings of KNOBS mapped onto the composition:

    * `ball_*`: the first ball's fields; `pointed_angle_rad`, `target_distance_px`, `toward_camera_rad`: the
      first target's (the place the first gesture points at, when it is no object);
    * `gesture`: `point` gives a scene with nobody in it one pointing gesture at its first target (the default
      timing where its times have none); `none` empties the timeline;
    * `target`: `table` / `direction` makes the first gesture point at such a target (named `pointed`, at
      `pointed_angle_rad`) instead of an object, `ball` at the ball;
    * the times (`onset_s`, `transport_s`, ... and every name in the scenario's `times`) set that named time;
      `hold_s` also ends the last hold that lasts to the end: hold_s, then back over `retract_s` and rest
      (`hold_s` None: the hold that lasted `hold_s` lasts to the end, and what followed it goes);
    * `cue.kind`: a cueing scenario's timeline becomes that cue's (cue.py); `cue.soa_s` sets its `soa_s`.
    """
    out = _merge(data, {k: v for k, v in changes.items() if k not in KNOBS and k not in data.get("times", {})})
    knobs = {k: v for k, v in changes.items() if k in KNOBS or k in data.get("times", {})}
    times = dict(out.get("times", {}))
    timeline = [dict(s) for s in out.get("timeline", [])]
    objects = [dict(o) for o in out.get("objects", [{"name": "ball"}])]
    targets = [dict(t) for t in out.get("targets", [])]
    if knobs.get("gesture") is not None:
        gesture = knobs["gesture"]
        if gesture == "none":
            timeline = []
        elif gesture != _gesture(timeline):
            at = next((s["at"] for s in timeline if s.get("at")), None) or _first_ball(objects)
            for k, v in DEFAULT_TIMES.items():
                times.setdefault(k, v)
            timeline = [_plain(s) for s in point_segments(gesture, at)]
    if knobs.get("target") is not None:
        timeline, targets = _retarget(knobs["target"], timeline, objects, targets, knobs)
    for key in ("ball_angle_rad", "pointed_angle_rad"):
        if knobs.get(key) is not None:
            check_table_angle(key, knobs[key])
    for key, name in BALL_KNOBS.items():
        if key in knobs:
            ball = next((o for o in objects if o.get("kind", "ball") == "ball"), None)
            if ball is None:
                raise ValueError(f"{key}: the scenario has no ball")
            ball[name] = knobs[key]
    for key, name in TARGET_KNOBS.items():
        if key in knobs:
            first = next((s.get("at") for s in timeline if s.get("at")), None)
            spot = next((t for t in targets if t["name"] == first), None)
            if spot is None:
                raise ValueError(f"{key}: the first gesture points at an object {first!r}, not at a place "
                                 f"(set target = 'table' or 'direction' too)")
            spot[name] = knobs[key]
    for key, value in knobs.items():
        if key != "hold_s" and (key in TIME_KNOBS or key in times):
            times[key] = value
            if key not in DEFAULT_TIMES and key not in _uses(timeline, objects):
                raise ValueError(f"{key}: no segment or object of this scenario uses it (its times: "
                                 f"{', '.join(sorted(_uses(timeline, objects))) or 'none'})")
    if "hold_s" in knobs:
        if knobs["hold_s"] is None:
            times.pop("hold_s", None)
            timeline = _open_hold(timeline)
        else:
            times["hold_s"] = knobs["hold_s"]
            timeline = _end_hold(timeline, times)
    if knobs.get("cue.soa_s") is not None:
        _need_cue(times, "cue.soa_s")
        times["soa_s"] = knobs["cue.soa_s"]
    if knobs.get("cue.kind") is not None:
        _need_cue(times, "cue.kind")
        at = next((s["at"] for s in timeline if s.get("at")), cueing.CUED)
        timeline = [_plain(s) for s in cueing.segments(knobs["cue.kind"], at)]
        shape = out.get("hand_shape", "index")
        out["hand_shape"] = "fist" if knobs["cue.kind"] == "motion" else ("index" if shape == "fist" else shape)
    out.update(times=times, timeline=timeline, objects=objects, targets=targets)
    return out


def _need_cue(times: Mapping[str, Any], key: str) -> None:
    if "soa_s" not in times:
        raise ValueError(f"{key} needs a cueing scenario (one whose times name soa_s; the built-in `cueing`)")


def _gesture(timeline: list[dict[str, Any]]) -> str:
    """`none` (no segment: nobody there), `rest` (the hand only rests) or `point` (anything else)."""
    if not timeline:
        return "none"
    return "rest" if all(s.get("kind") == "rest" for s in timeline) else "point"


def _first_ball(objects: list[dict[str, Any]]) -> str:
    return next(o["name"] for o in objects if o.get("kind", "ball") == "ball")


def _plain(s: Segment) -> dict[str, Any]:
    return _drop_none(dataclasses.asdict(s))


Rows = list[dict[str, Any]]


def _retarget(kind: str, timeline: Rows, objects: Rows, targets: Rows, knobs: Mapping[str, Any]) -> tuple[Rows, Rows]:
    """The first gesture pointed at `kind`: the ball, or a table / direction place (see `apply`)."""
    first = next((s.get("at") for s in timeline if s.get("at")), None)
    if first is None:
        raise ValueError("target: nobody points in this scenario (set gesture = 'point' too)")
    spot = next((t for t in targets if t["name"] == first), None)
    if kind == "ball":
        new = _first_ball(objects)
    elif kind not in TARGET_KINDS:
        raise ValueError(f"target must be one of ('ball', 'table', 'direction'), got {kind!r}")
    elif spot is not None:
        spot["kind"] = kind
        return timeline, targets
    else:
        if knobs.get("pointed_angle_rad") is None:
            raise ValueError(f"pointed_angle_rad must lie in ]-pi, 0[ for target {kind!r}, got None")
        new = POINTED
        targets = [t for t in targets if t["name"] != POINTED] + [{"name": POINTED, "kind": kind,
                                                                    "angle_rad": knobs["pointed_angle_rad"]}]
    segs = []
    for i, s in enumerate(timeline):  # the first gesture: the segments up to the first that names another target
        if s.get("at") not in (None, first):
            segs += timeline[i:]
            break
        segs.append({**s, "at": new} if s.get("at") == first else s)
    return segs, targets


def _uses(timeline: Rows, objects: Rows) -> set[str]:
    """The named times a timeline's segments and the objects' appear / vanish use."""
    exprs = [s.get(k) for s in timeline for k in ("start", "duration")]
    exprs += [o.get(k) for o in objects for k in ("appear", "vanish")]
    return set().union(*(names_in(e) for e in exprs))


def _end_hold(timeline: list[dict[str, Any]], times: dict[str, Any]) -> list[dict[str, Any]]:
    """The last hold that lasts to the end held for `hold_s`, then back to where its reach started."""
    if "hold_s" in _uses(timeline, []):
        return timeline
    last = max((i for i, s in enumerate(timeline) if s.get("kind") == "hold"), default=None)
    if last is None or "duration" in timeline[last] or last != len(timeline) - 1:
        raise ValueError("hold_s needs a timeline that ends in a hold lasting to the end")
    times.setdefault("retract_s", DEFAULT_TIMES["retract_s"])
    hold = timeline[last]
    reach: dict[str, Any] = next((s for s in reversed(timeline[:last]) if s.get("kind") == "reach"), {})
    pose = reach.get("pose", "line")
    return [*timeline[:last], {**hold, "duration": "hold_s"},
            {"kind": "retract", "at": hold.get("at"), "duration": "retract_s", "pose": pose},
            {"kind": "rest", "at": hold.get("at"), "pose": pose}]


def _open_hold(timeline: Rows) -> Rows:
    """The hold that lasted `hold_s` held to the end instead (the segments after it go)."""
    for i, s in enumerate(timeline):
        if s.get("kind") == "hold" and s.get("duration") == "hold_s":
            return [*timeline[:i], {k: v for k, v in s.items() if k != "duration"}]
    return timeline


def _drop_none(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None}
    if isinstance(d, list | tuple) and d and all(isinstance(x, dict) for x in d):
        return [_drop_none(x) for x in d]
    return d


def _merge(base: dict[str, Any], changes: Mapping[str, Any]) -> dict[str, Any]:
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


def load_scenario(name_or_path: str | Path = "congruent", **overrides: Any) -> Scenario:
    """A built-in scenario by name (BUILTIN) or a TOML file, with overrides applied (see `apply`).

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
        return from_dict(apply(data, changes))
    except (TypeError, ValueError) as e:
        raise ValueError(f"{where}: {e}") from None
