"""The flat settings users pass (`ball_angle_rad`, `pointed_angle_rad`, `onset_s`, `hold_s`, a cue's kind...),
mapped onto a scenario's composition (its objects, targets and timeline) as plain data.

Why apart from the Scenario type: the mapping works on the plain data a scenario file holds, before anything is
built from it, so a file's settings, a command line's overrides and `Scenario.replace` go through one function,
`apply`, and the type itself knows nothing of the flat names (`KNOBS` lists them).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from . import cue as cueing
from .parts import TARGET_KINDS, check_table_angle
from .timeline import Segment, names_in, point_segments

POINTED = "pointed"  # the name `pointing` and the overrides give the place a finger points at
DEFAULT_TIMES = {"onset_s": 0.1, "transport_s": 0.4, "retract_s": 0.4}  # a gesture's timing where a file has none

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
        elif gesture != gesture_of(timeline):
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


def gesture_of(timeline: list[dict[str, Any]]) -> str:
    """`none` (no segment: nobody there), `rest` (the hand only rests) or `point` (anything else)."""
    if not timeline:
        return "none"
    return "rest" if all(s.get("kind") == "rest" for s in timeline) else "point"


def _first_ball(objects: list[dict[str, Any]]) -> str:
    return next(o["name"] for o in objects if o.get("kind", "ball") == "ball")


def _plain(s: Segment) -> dict[str, Any]:
    return drop_none(dataclasses.asdict(s))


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


def drop_none(d: Any) -> Any:
    """Plain data without its None values: what a TOML file can hold (it has no null)."""
    if isinstance(d, dict):
        return {k: drop_none(v) for k, v in d.items() if v is not None}
    if isinstance(d, list | tuple) and d and all(isinstance(x, dict) for x in d):
        return [drop_none(x) for x in d]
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
