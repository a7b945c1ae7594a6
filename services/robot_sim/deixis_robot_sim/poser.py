"""Posing the scene: the mocap bodies of the torso and both arms for a hand pose, and the objects in view, at
each time of a trial.

Why apart from the layout: the layout is fixed for a trial, posing runs every frame (the hand moves along its
planned path, distractors sway, objects appear and vanish), and it is the only code that writes the person's
and the objects' bodies into MjData.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from .dressing import BALL_BODIES, MARK_BODY
from .gesture import HandPose, elbow, hand_frame, segment_frame
from .layout import Layout
from .parts import SceneObject
from .scenario import Scenario
from .timeline import shown

HIDDEN = np.array([0.0, 0.0, -5.0])
PERSON = ("torso", "point_upper", "point_fore", "point_hand", "idle_upper", "idle_fore", "idle_hand")
POINTING_ARM = ("point_upper", "point_fore", "point_hand")


class Poser:
    """Writes the person's mocap bodies for a hand pose; hides the person when nobody is in the scene."""

    def __init__(self, model: mujoco.MjModel, scn: Scenario) -> None:
        self.model, self.scn = model, scn
        self.mocap = {n: int(model.body(n).mocapid[0]) for n in (*PERSON, "ball", "ball2", "clutter0", "clutter1",
                                                                  "clutter2", "fixmark")}
        self.side = 1.0 if scn.actor.handedness == "right" else -1.0

    def put(self, data: mujoco.MjData, body: str, pos: np.ndarray, rot: np.ndarray | None = None) -> None:
        i = self.mocap[body]
        data.mocap_pos[i] = pos
        if rot is not None:
            mujoco.mju_mat2Quat(data.mocap_quat[i], np.ascontiguousarray(rot).reshape(9))

    def static(self, data: mujoco.MjData, layout: Layout, clutter: list[np.ndarray], rng: np.random.Generator) -> None:
        for i in range(3):
            pos = clutter[i] if i < len(clutter) else HIDDEN
            yaw = rng.uniform(-math.pi, math.pi)
            self.put(data, f"clutter{i}", pos, np.array([[math.cos(yaw), -math.sin(yaw), 0],
                                                         [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]]))
        if not self.scn.timeline:  # nobody there
            for b in PERSON:
                self.put(data, b, HIDDEN)

    def objects(self, data: mujoco.MjData, layout: Layout, t_s: float) -> None:
        """Each object where the layout put it while it is in view (its `visible`, `appear` and `vanish`), else
        out of the scene; the ball bodies no object uses stay out."""
        scn = self.scn
        placed = dict(layout.balls)
        balls = [o for o in scn.objects if o.kind == "ball"]
        for i, body in enumerate(BALL_BODIES):
            o = balls[i] if i < len(balls) else None
            self.put(data, body, placed[o.name] if o is not None and self._shown(o, t_s) else HIDDEN)
        mark = next((o for o in scn.objects if o.kind == "mark"), None)
        self.put(data, MARK_BODY, layout.mark if mark is not None and layout.mark is not None
                 and self._shown(mark, t_s) else HIDDEN)

    def _shown(self, o: SceneObject, t_s: float) -> bool:
        vanish = None if o.vanish is None else self.scn.time_s(o.vanish)
        return o.visible and shown(t_s, self.scn.time_s(o.appear), vanish)

    def person(self, data: mujoco.MjData, layout: Layout, pose: HandPose | None, t_s: float) -> None:
        """Torso and both arms at time `t_s`: the pointing hand at `pose` (None: the arm out of view, an `away`
        segment), plus any distractor motion.

        `sway`: the torso and both shoulders sway sideways; `idle_hand`: the other hand slides on the table.
        Both are sinusoids of `distractor_amp_m` at `distractor_hz`, so they never stop while the gesture holds.
        """
        if not self.scn.timeline:
            return
        wave = self.scn.distractor_amp_m * math.sin(2.0 * math.pi * self.scn.distractor_hz * t_s)
        sway = np.array([0.0, wave, 0.0]) if self.scn.distractor == "sway" else np.zeros(3)
        idle = layout.idle_hand
        if self.scn.distractor == "idle_hand":
            back = 0.5 * self.scn.distractor_amp_m * math.sin(4.0 * math.pi * self.scn.distractor_hz * t_s)
            idle = HandPose(idle.knuckle + np.array([back, wave, 0.0]), idle.direction, idle.back)
        mid = 0.5 * (layout.shoulder + layout.idle_shoulder) + sway
        self.put(data, "torso", mid + np.array([0.0, 0.0, -0.2]), np.eye(3))
        self._arm(data, "idle", layout.idle_shoulder + sway, idle, self.scn.actor.palm_m + 0.04, -self.side)
        if pose is not None:
            self._arm(data, "point", layout.shoulder + sway, pose, self.scn.actor.palm_m, self.side)
        else:
            for b in POINTING_ARM:
                self.put(data, b, HIDDEN)

    def _arm(self, data: mujoco.MjData, arm: str, shoulder: np.ndarray, pose: HandPose, palm_m: float,
             side: float) -> None:
        a = self.scn.actor
        wrist, rot = hand_frame(pose, palm_m)
        e = elbow(shoulder, wrist, a.upper_arm_m, a.forearm_m, a.elbow_swivel_rad, side, pose.direction)
        self.put(data, f"{arm}_upper", *segment_frame(shoulder, e))
        self.put(data, f"{arm}_fore", *segment_frame(e, wrist))
        self.put(data, f"{arm}_hand", wrist, rot)
