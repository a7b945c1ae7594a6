"""Where everything of a trial is placed: the objects, the pointed places and the hand's poses of each segment.

Why computed, not written in the scene file: the scenarios are written in the image ("the ball at -2pi/3, 80 px
from the centre", "the hand at the image centre"), so the placement is computed from the eye camera at its rest
pose and those statements hold by construction, at any resolution and for any actor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .camera import Pinhole, px_at_angle
from .dressing import BENT_RAD, TABLE_Z
from .gesture import HandPose, reachable_shoulder, unit
from .parts import Target
from .scenario import Scenario
from .timeline import Resolved, resolve

TABLE_X, TABLE_HALF_Y = (0.13, 0.93), 0.70  # the table top's extent (assets/scene.xml)
SHOULDER = np.array([1.03, 0.19, 1.17])
UP_DIR = np.array([0.0, 0.0, 1.0])


@dataclass
class Layout:
    """World positions fixed for a trial: every ball and target, the hand's poses of each timeline segment (the
    start and end pose of each; `before`: where the hand waits before the first), the mark and the shoulders.

    `ball`, `target`, `rest` and `hold` name the first of each: the first ball, the place the first gesture
    points at, where it starts and where it holds."""

    balls: list[tuple[str, np.ndarray]]
    places: dict[str, np.ndarray]
    timeline: tuple[Resolved, ...]
    legs: list[tuple[HandPose, HandPose]]
    before: HandPose
    hold: HandPose
    shoulder: np.ndarray
    idle_shoulder: np.ndarray
    idle_hand: HandPose
    mark: np.ndarray | None = None

    @property
    def ball(self) -> np.ndarray:
        return self.balls[0][1]

    @property
    def ball2(self) -> np.ndarray | None:
        return self.balls[1][1] if len(self.balls) > 1 else None

    @property
    def rest(self) -> HandPose:
        return self.before

    @property
    def target(self) -> np.ndarray | None:
        return self.aimed(None)

    def aimed(self, index: int | None) -> np.ndarray | None:
        """The place segment `index` points at (None: the first segment's; a scene with nobody: its first
        target, else its first ball)."""
        if self.timeline:
            at = self.timeline[0 if index is None else index].at
            return self.places[at] if at is not None else None
        return next(iter(self.places.values()), None)


def plan(cam: Pinhole, scn: Scenario, rng: np.random.Generator) -> Layout:
    """Place the objects, the targets and the hand's poses in the rest camera's view (see module docstring)."""
    c, k = cam.centre_px, cam.ref_scale
    balls = [(o.name, _on_table(cam, px_at_angle(c, o.angle_rad, k * o.distance_px), TABLE_Z + o.size_m,
                                f"object {o.name!r} angle_rad / distance_px")) for o in scn.objects if o.kind == "ball"]
    hs = 1.0 if scn.actor.handedness == "right" else -1.0  # the person's right is +y, the image's left
    roll = hs * scn.actor.wrist_roll_rad
    knuckle = cam.pos + scn.hand_depth_m * cam.ray((c[0] + k * scn.hand_px[0], c[1] + k * scn.hand_px[1]))
    places: dict[str, np.ndarray] = {}
    for t in scn.targets:
        places[t.name] = _target(cam, scn, t, knuckle)
    places.update(balls)
    kinds = {t.name: t.kind for t in scn.targets}
    bent = scn.hand_shape == "bent"

    holds: dict[str, HandPose] = {}
    starts: dict[tuple[str, str], HandPose] = {}
    rest_knuckle = _on_table(cam, (c[0] - hs * k * scn.rest_px[0], c[1] + k * scn.rest_px[1]), TABLE_Z + 0.02,
                             "rest_px (the resting hand)")
    table = HandPose.make(rest_knuckle, np.array([-1.0, -0.35 * hs, -0.08]))

    def hold(at: str) -> HandPose:
        if at not in holds:
            aim = places[at] - knuckle
            if kinds.get(at) == "direction" and bent:
                aim = _aim_curled_tip(cam, knuckle, places[at], roll)
            holds[at] = HandPose.make(knuckle, aim, roll)
        return holds[at]

    def start(at: str, pose: str) -> HandPose:
        if pose == "table":
            return table
        if (at, pose) not in starts:
            toward = places[at] if pose == "line" and kinds.get(at) == "direction" and bent else None
            starts[at, pose] = _reach_start(cam, scn, hold(at), roll, scn.part(at).angle_rad, toward,
                                            mirrored=pose == "mirror")
        return starts[at, pose]

    timeline = resolve(scn.timeline, scn.times)
    legs: list[tuple[HandPose, HandPose]] = []
    for r in timeline:
        assert r.at is not None  # Scenario checks that a timeline names a target
        if r.kind == "rest":
            leg = (start(r.at, r.pose),) * 2
        elif r.kind == "reach":
            leg = (start(r.at, r.pose), hold(r.at))
        elif r.kind in ("turn", "retract"):
            was = legs[-1][1] if legs else hold(r.at)
            leg = (was, hold(r.at) if r.kind == "turn" else start(r.at, r.pose))
        else:  # hold, appear, away (the arm out of view)
            leg = (hold(r.at),) * 2
        legs.append(leg)
    first = scn.first_at
    before = legs[0][0] if legs else table
    hold_pose = hold(first) if first is not None else HandPose.make(knuckle, -cam.gaze, roll)

    mark = None
    for o in scn.objects:
        if o.kind == "mark":
            at = o.at or first
            assert at is not None  # Scenario checks it
            held = hold(at)
            px = cam.project(held.knuckle) or c
            depth = float(np.linalg.norm(held.knuckle - cam.pos)) - o.nearer_m
            mark = cam.pos + depth * cam.ray((px[0] + k * o.offset_px[0], px[1] + k * o.offset_px[1]))
    idle_px = (c[0] + hs * k * (scn.rest_px[0] + 20), c[1] + k * (scn.rest_px[1] - 5))
    idle_knuckle = _on_table(cam, idle_px, TABLE_Z + 0.025, "rest_px (the other hand)")
    idle = HandPose.make(idle_knuckle, np.array([-1.0, 0.3 * hs, -0.05]))

    a = scn.actor
    base = SHOULDER * np.array([1, hs, 1]) + np.asarray(a.shoulder_offset_m)
    poses = [p for leg in legs for p in leg] + list(holds.values())  # every pose used, every target held
    wrists = [p.knuckle - a.palm_m * p.direction for p in poses]
    shoulder = reachable_shoulder(base, wrists, a.upper_arm_m, a.forearm_m) if wrists else base
    lean = shoulder - base
    idle_base = SHOULDER * np.array([1, -hs, 1]) + np.asarray(a.shoulder_offset_m) + lean
    idle_wrist = idle.knuckle - (a.palm_m + 0.04) * idle.direction
    idle_shoulder = reachable_shoulder(idle_base, [idle_wrist], a.upper_arm_m, a.forearm_m)
    return Layout(balls, places, timeline, legs, before, hold_pose, shoulder, idle_shoulder, idle, mark)


def _target(cam: Pinhole, scn: Scenario, t: Target, knuckle: np.ndarray) -> np.ndarray:
    """A target's world point: the table point seen at its angle, or where its finger direction meets the table."""
    c, k = cam.centre_px, cam.ref_scale
    if t.kind == "table":
        return _on_table(cam, px_at_angle(c, t.angle_rad, k * t.distance_px), TABLE_Z,
                         f"target {t.name!r} angle_rad / distance_px (the pointed place)")
    th, b = t.angle_rad, t.toward_camera_rad
    in_plane = cam.rot @ np.array([math.cos(th), math.sin(th), 0.0])
    u = math.cos(b) * in_plane + math.sin(b) * unit(cam.pos - knuckle)
    return knuckle + _reach_along(cam, knuckle, u) * u


def _aim_curled_tip(cam: Pinhole, knuckle: np.ndarray, target: np.ndarray, roll_rad: float) -> np.ndarray:
    """The finger direction that puts a `bent` hand's curled tip on the drawn image line through the target.

    The knuckle and the target lie in the plane through the eye that projects to the drawn line; a bent tip
    curls off the finger's line (towards the palm), out of that plane. Tilting the finger out of the plane by
    asin(tan(bend) * back . normal) brings the tip back into it, so the line from the tip to the target is the
    drawn direction. The back of the hand moves a little with the tilt: a few passes settle it.
    """
    normal = unit(np.cross(knuckle - cam.pos, target - cam.pos))
    along = unit(target - knuckle)
    tilt = 0.0
    for _ in range(8):
        d = math.cos(tilt) * along + math.sin(tilt) * normal
        back = HandPose.make(knuckle, d, roll_rad).back
        tilt = math.asin(max(-1.0, min(1.0, math.tan(BENT_RAD) * float(np.dot(back, normal)))))
    return math.cos(tilt) * along + math.sin(tilt) * normal


def _reach_start(cam: Pinhole, scn: Scenario, hold: HandPose, roll_rad: float, angle_rad: float,
                 toward: np.ndarray | None = None, mirrored: bool = False) -> HandPose:
    """The start of a natural reach: the hand retracted back along the pointing line (pose `line`, Scenario).

    The line is the finger's image direction at hold (the pointed direction; the target's `angle_rad` if the
    finger points into the camera), so the knuckle's straight 3-D path projects to a straight image path along it.
    `toward`: a point the line runs to instead of along the finger (the target, for a bent hand whose finger is
    tilted off the drawn line so that its curled tip is on it). `mirrored`: the line mirrored about the image's
    vertical (the `against` cue: the hand travels towards the other side while its finger, unpitched, keeps
    pointing where it points at hold).
    """
    k = cam.ref_scale
    ahead = toward if toward is not None else hold.knuckle + 0.05 * hold.direction
    kp, tp = cam.project(hold.knuckle), cam.project(ahead)
    u = np.array([tp[0] - kp[0], tp[1] - kp[1]]) if kp is not None and tp is not None else np.zeros(2)
    if float(np.linalg.norm(u)) < 1e-3:
        u = np.array([math.cos(angle_rad), -math.sin(angle_rad)])
    u = u / float(np.linalg.norm(u))
    if mirrored:
        u = np.array([-u[0], u[1]])
    across = np.array([u[1], -u[0]])  # u turned 90 degrees counter-clockwise on the screen (y down)
    along_px, across_px = scn.reach_px
    px = np.asarray(kp) - k * along_px * u + k * across_px * across
    depth = float(np.linalg.norm(hold.knuckle - cam.pos)) + scn.reach_depth_m
    knuckle = cam.pos + depth * cam.ray((float(px[0]), float(px[1])))
    return HandPose.make(knuckle, hold.direction if mirrored else unit(hold.direction - 0.7 * UP_DIR), roll_rad)


def _on_table(cam: Pinhole, px: tuple[float, float], z: float, what: str) -> np.ndarray:
    """The table point seen at `px` (at height `z`), or a ValueError naming the setting that misses the table."""
    try:
        p = cam.hit_plane_z(px, z)
    except ValueError:
        p = None
    if p is None or not (TABLE_X[0] <= p[0] <= TABLE_X[1] and abs(p[1]) <= TABLE_HALF_Y):
        raise ValueError(f"{what} puts it at pixel ({px[0]:.0f}, {px[1]:.0f}), which does not show the table top")
    return p


def _reach_along(cam: Pinhole, knuckle: np.ndarray, u: np.ndarray, min_depth_m: float = 0.2) -> float:
    """How far along the finger line the target lies: the table, unless that is behind (or at) the camera.

    A finger tipped towards the camera at a shallow image angle meets the table plane behind the eye, where
    the target has no image; then the target is the point of the line still `min_depth_m` in front of the
    camera, which projects onto the same image line, so the pointed angle is unchanged.
    """
    s_table = (TABLE_Z - knuckle[2]) / u[2] if u[2] < -1e-3 else math.inf
    depth_k = float(np.dot(knuckle - cam.pos, cam.gaze))
    closing = float(np.dot(u, cam.gaze))
    s_depth = (min_depth_m - depth_k) / closing if closing < -1e-6 else math.inf
    s = min(s_table, s_depth)
    return s if math.isfinite(s) and s > 0.02 else 0.5


def clutter_positions(cam: Pinhole, scn: Scenario, layout: Layout, rng: np.random.Generator) -> list[np.ndarray]:
    """Up to three table objects in view, clear of the ball and the target."""
    out: list[np.ndarray] = []
    keep_clear = list(layout.places.values())
    for _ in range(200):
        if len(out) >= scn.background.clutter:
            break
        px = px_at_angle(cam.centre_px, rng.uniform(-math.pi + 0.15, -0.15),
                         cam.ref_scale * rng.uniform(60.0, 115.0))
        p = cam.hit_plane_z(px, TABLE_Z + 0.03)
        if all(np.linalg.norm((p - q)[:2]) > 0.1 for q in keep_clear + out):
            out.append(p)
    return out
