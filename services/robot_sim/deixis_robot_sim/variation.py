"""Scene variation per trial: the same scenario, a slightly different person, camera and ball each trial.

Why: without it every trial of a scenario renders the very same frames, so a pipeline sample's spread is the
fields' noise alone and says nothing about how the front end copes with the scene it is meant to read. With
`vary_scene` > 0 trial k of a run draws its variation from `default_rng([seed, k, STREAM])`: reproducible for a
seed and trial, different between trials, and independent of the fields' noise (`default_rng([seed, k])`) and of
the simulation's own streams (`[seed + k, 1..3]`), so switching it on changes the scene and nothing else.

What varies, at level 1 (a level in ]0, 1] scales every half-width; 0 is off), each draw uniform:
* camera: sensor noise sigma 1-3 of 255 (the gesture generator's, randomize.sample_gesture);
* the person's arm as randomize.sample_actor / sample_gesture vary it: segment lengths and thickness x0.85-1.15,
  the shoulder +-(0.15, 0.12, 0.07) m (actor plus gesture offsets), elbow swivel +-0.4 rad, wrist roll
  +-0.5 rad, the hand's hold place +-15 px (HOLD_PX) and depth +-0.06 m (0.5-0.62 m about 0.56), the reach's
  start 75 px -30/+15 behind (45-90 px), +-12 px across, its depth +-0.065 m (0.02-0.15 m);
* the person's timing, centred on the scenario's so that a scenario stays itself (the generator's own ranges,
  0-0.3 s onset and 0.4-1.5 s transport, would make the paper's quick reach a slow one and shift the sample's
  centre by construction): onset within +-0.15 s of the scenario's (the width of the generator's range),
  floored at 0 (so a scenario whose reach starts at 0 keeps half its trials there); transport x0.42-1.58 (the
  generator's 0.4-1.5 s about its middle, 0.95 s);
* the ball: its place moved by up to 4 reference px along and across the line from the image centre.
The pointed place of a `table` / `direction` target, the handedness, colours and background stay the scenario's.
A cueing scenario keeps its timing and ball (its cue sets them); a two-object scenario's first reach is kept
short enough to end before its switch.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .scenario import Scenario

STREAM = 2018_28  # the scene-variation stream id: fixed, so trial k's scene is the same in every run of a seed
NOISE_SIGMA = (1.0, 3.0)
SEGMENT_SCALE = 0.15
THICKNESS_SCALE = 0.15
SHOULDER_M = (0.15, 0.12, 0.07)
SWIVEL_RAD = 0.4
ROLL_RAD = 0.5
HAND_PX = 15.0
HAND_DEPTH_M = 0.06
REACH_BACK_PX = (-30.0, 15.0)
REACH_ACROSS_PX = 12.0
REACH_DEPTH_M = 0.065
ONSET_S = 0.15
TRANSPORT_SCALE = (0.4 / 0.95, 1.5 / 0.95)
BALL_PX = 4.0


def rng_for(seed: int, trial: int) -> np.random.Generator:
    """Trial `trial`'s scene-variation stream of a run seeded `seed`: `default_rng([seed, trial, STREAM])`."""
    return np.random.default_rng([int(seed), int(trial), STREAM])


def vary(scenario: Scenario, seed: int, trial: int, level: float = 1.0) -> Scenario:
    """The scenario as trial `trial` of a run seeded `seed` shows it, varied at `level` (0: unchanged).

    Every draw is made whatever the scenario holds (a fixed order), so the same trial gets the same camera
    noise and ball whether or not a person is in the scene."""
    if not (isinstance(level, int | float) and math.isfinite(level) and 0.0 <= level <= 1.0):
        raise ValueError(f"vary_scene level must be in [0, 1], got {level!r}")
    if level == 0:
        return scenario
    rng = rng_for(seed, trial)

    def u(n: int | None = None) -> np.ndarray:
        """Symmetric draws in [-1, 1], scaled below (an array even for one, so every use reads alike)."""
        return np.atleast_1d(rng.uniform(-1.0, 1.0, n))

    noise = float(rng.uniform(*NOISE_SIGMA))
    seg = 1.0 + level * SEGMENT_SCALE * u(4)
    thick = 1.0 + level * THICKNESS_SCALE * float(u()[0])
    shoulder = level * np.asarray(SHOULDER_M) * u(3)
    swivel, roll = level * SWIVEL_RAD * float(u()[0]), level * ROLL_RAD * float(u()[0])
    hand = level * HAND_PX * u(2)
    depth = level * HAND_DEPTH_M * float(u()[0])
    back = level * float(rng.uniform(*REACH_BACK_PX))
    across = level * REACH_ACROSS_PX * float(u()[0])
    reach_depth = level * REACH_DEPTH_M * float(u()[0])
    onset = level * ONSET_S * float(u()[0])
    lo, hi = TRANSPORT_SCALE
    transport = 1.0 + level * (float(rng.uniform(lo, hi)) - 1.0)
    along, side = (level * BALL_PX * float(x) for x in u(2))

    a = scenario.actor
    changes: dict[str, Any] = {
        "camera_noise_sigma": round(level * noise, 3),
        "actor.upper_arm_m": round(a.upper_arm_m * seg[0], 4),
        "actor.forearm_m": round(a.forearm_m * seg[1], 4),
        "actor.palm_m": round(a.palm_m * seg[2], 4),
        "actor.finger_m": round(a.finger_m * seg[3], 4),
        "actor.thickness": round(a.thickness * thick, 4),
        "actor.shoulder_offset_m": [round(o + float(d), 4) for o, d in zip(a.shoulder_offset_m, shoulder, strict=True)],
        "actor.elbow_swivel_rad": round(a.elbow_swivel_rad + float(swivel), 4),
        "actor.wrist_roll_rad": round(a.wrist_roll_rad + float(roll), 4),
        "hand_px": [round(h + float(d), 2) for h, d in zip(scenario.hand_px, hand, strict=True)],
        "hand_depth_m": round(scenario.hand_depth_m + float(depth), 4),
        "reach_px": [round(scenario.reach_px[0] + back, 2), round(scenario.reach_px[1] + float(across), 2)],
        "reach_depth_m": round(min(0.3, max(0.0, scenario.reach_depth_m + float(reach_depth))), 4),
    }
    if scenario.cue is None:
        start = max(0.0, scenario.onset_s + float(onset))
        move = scenario.transport_s * transport
        if scenario.switch_s is not None:
            start = min(start, scenario.switch_s - 0.05)
            move = min(move, scenario.switch_s - start)
        changes.update(onset_s=round(start, 4), transport_s=round(move, 4))
        d = scenario.ball_distance_px
        changes["ball_distance_px"] = round(d + float(along), 3)
        angle = scenario.ball_angle_rad + float(side) / d
        changes["ball_angle_rad"] = round(min(-1e-3, max(-math.pi + 1e-3, angle)), 6)
    return scenario.replace(**changes)


def summary(base: Scenario, varied: Scenario) -> dict[str, float]:
    """The numbers a trial's log line gives: what was drawn, relative to the scenario where it is a shift."""
    return {"noise_sigma": varied.camera_noise_sigma,
            "onset_s": varied.onset_s - base.onset_s,
            "transport_x": varied.transport_s / base.transport_s,
            "ball_px": math.hypot(varied.ball_distance_px - base.ball_distance_px,
                                  base.ball_distance_px * (varied.ball_angle_rad - base.ball_angle_rad)),
            "hand_px": math.hypot(varied.hand_px[0] - base.hand_px[0], varied.hand_px[1] - base.hand_px[1])}
