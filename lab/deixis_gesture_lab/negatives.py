"""Negative clips with the eyes turned away: after a saccade, and with the ball fixated in the fovea.

Why: the nets were trained with the eyes at rest, the pointing hand near the fovea's centre. In the closed
loop the robot's eyes move: after its saccade the person's hand sits off the centre (the motor control puts
the target on an 80-px semicircle), and in the `object` scenario the ball lands in the fovea. Read as
features, an off-centre arm or a foveated ball looked like pointing to the edge net ("gesture" after the
saccade in 10/10 object trials, before these clips), so a pointing field fed from it drives the next saccade to
a place where nothing is. These clips teach silence there: a saccade, through the real Simulation's motor control
(`command_saccade`), to an angle drawn over ]-pi, 0[, the frames kept once the eyes have landed, labelled "no
gesture" whatever the person does (points and holds, rests, or is absent). `ball` clips put the ball on the
semicircle at the saccade's angle, so the eyes land on it (nobody, or the hand at rest).

Every draw comes from the clip's own seed; the person comes from `deixis_gesture_lab.randomize` as for every
other clip, so the eye-turned frames share the actors, lighting and backgrounds of the pointing frames.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .frames import VIEW_CODE, Frames
from .recorder import Recorder

EYE_KINDS = ("saccade", "ball")
SACCADE_PX = 80.0  # robot_sim's MotorConfig.semicircle_radius_px: where a saccade puts its target
ANGLE_MARGIN_RAD = 0.1  # saccade angles drawn from ]-pi + margin, -margin[
SETTLE_MAX_S = 0.4  # keep frames from the first settled frame, or from this long after the command
AFTER_S = 0.9  # the clip goes on this long after the saccade


@dataclasses.dataclass(frozen=True)
class EyePlan:
    """One eye-turned clip: the scene, when the saccade is commanded, to which angle, and the view code."""

    scenario: Any
    saccade_s: float
    angle_rad: float
    view: int


def plan_eye_clip(rng: np.random.Generator, actor: Any, family: str, kind: str, spread: float = 1.0) -> EyePlan:
    """Draw the person, the saccade's angle and time for a `saccade` or `ball` clip.

    A pointing person is caught in the hold (the saccade comes 0-0.3 s after the reach ends, and the hold
    lasts to the end of the clip), as when the robot looks at the ball the person points at.
    """
    from deixis_gesture_lab.randomize import sample_gesture

    if kind not in EYE_KINDS:
        raise ValueError(f"kind must be one of {EYE_KINDS}, got {kind!r}")
    person = str(rng.choice(["point", "point", "rest", "none"] if kind == "saccade" else ["rest", "none"]))
    scn = sample_gesture(rng, actor, family, kind=person, spread=spread)
    angle = float(rng.uniform(-math.pi + ANGLE_MARGIN_RAD, -ANGLE_MARGIN_RAD))
    if person == "point":
        t_s = scn.onset_s + scn.transport_s + float(rng.uniform(0.0, 0.3))
    else:
        t_s = float(rng.uniform(0.1, 0.4))
    changes: dict[str, Any] = {"duration_s": round(t_s + AFTER_S, 4), "hold_s": None}
    if kind == "ball":
        changes |= {"ball_visible": True, "ball_angle_rad": round(angle, 4), "ball_distance_px": SACCADE_PX}
    return EyePlan(scn.replace(**changes), t_s, angle, VIEW_CODE[kind])


def render_eye_clip(plan: EyePlan, clip: Any, cfg: Any, rng: np.random.Generator, family: int) -> Frames:
    """Render the clip up to the saccade, command it, and keep `cfg.negative_frames` frames after landing.

    Up to the saccade the clip is only stepped; from the command on every frame is rendered until the eyes
    have settled (the first kept frame's flow is the real one from the last moving frame, as the live loop
    sees it); each later kept frame is rendered right after its previous frame, so its flow is real too.
    """
    from deixis_robot_sim.simulation import Simulation

    sim = Simulation(plan.scenario, width=cfg.width, height=cfg.height)
    rec = Recorder()
    dt = 1.0 / cfg.fps
    try:
        n = max(1, math.ceil(plan.saccade_s / dt))
        sim.advance(n * dt)
        rec.see(sim, n, keep=False)
        result = sim.command_saccade(plan.angle_rad)
        if not result.accepted:
            raise RuntimeError(f"clip {clip}: saccade to {plan.angle_rad:.3f} rad refused ({result.reason})")
        now = n
        while True:
            sim.advance(dt)
            now += 1
            if sim.eye_state()["settled"] or (now - n) * dt >= SETTLE_MAX_S:
                break
            rec.see(sim, now, keep=False)
        rec.see(sim, now, keep=True, view=plan.view, label=False)
        last = int(plan.scenario.duration_s / dt) - 1
        later = np.arange(now + 2, last + 1)
        extra = min(max(0, cfg.negative_frames - 1), len(later))
        for k in sorted(int(k) for k in rng.choice(later, size=extra, replace=False)):
            if k - 1 > now:
                sim.advance((k - 1 - now) * dt)
                now = k - 1
                rec.see(sim, now, keep=False)
            sim.advance(dt)
            now = k
            rec.see(sim, now, keep=True, view=plan.view, label=False)
    finally:
        sim.close()
    return rec.frames(clip.actor, clip.gesture, family)
