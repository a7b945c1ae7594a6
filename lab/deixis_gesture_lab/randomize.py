"""Randomised actors and gestures for the gesture networks' training data (gesture-frontend.md §5.4).

Why it is built this way: a prototype that sampled targets on the table and then solved the arm got image
angles that bunched up and hands that left the fovea. Here the hand's pose comes first: the index knuckle is
put near the image centre (+-15 px), the finger's image angle is drawn uniformly (minus any held-out bands), it is
tipped out of the image plane towards the camera by a random amount, and the target is where that finger
line meets the table. So the labels are uniform, the hand stays in the fovea, and the pointed angle (from the
fingertip to the projected target) is the drawn angle by construction (a `bent` finger's tip curls off the
knuckle's line, so that hand is aimed until the line from its tip to the target is the drawn one). The arm then
follows by the analytic solve with a randomised shoulder, swivel and wrist roll, so the same angle comes with
different arm layouts.
The reach is a natural one: the hand starts retracted back along the pointing line (45-90 px behind its hold
place, +-12 px across, 2-15 cm farther from the camera) and extends along the pointed direction, so the motion
carries the direction (a hand rising from one rest place to the centre had flow 86 deg off the label).

Domain randomisation (Tobin et al. 2017: a net trained on scenes drawn wider than the real ones reads the
real ones as one more variation): `spread` > 1 widens the ranges that make one actor and one scene unlike
another (arm segment lengths and thickness, skin tone's jitter, the hand's distance, sensor noise, light
intensity and ambient) about their centres by that factor; `spread` = 1 draws exactly what it always drew.

A dataset holds out whole actors (`sample_actor` with another id and rng), a band of angles
(`exclude_bands`) and a background family (`family`) or a lighting family (`lighting`).
"""

from __future__ import annotations

import colorsys
import math
from collections.abc import Sequence

import numpy as np

from deixis_robot_sim.scenario import BACKGROUNDS, Actor, Background, Lighting, Scenario, pointing

BALL_HUES = (0.5, 0.75)  # cyan to violet: the ball's blue lives here, so sleeves and clutter stay out
LIGHTING = ("any", "dim", "bright")
KINDS = ("point", "rest", "none")
HOLD_PX = 15.0  # the knuckle at hold within +-15 px of the centre: the fingertip stays in the 168-px fovea
SKIN_LIGHT = np.array([0.96, 0.82, 0.72])
SKIN_DARK = np.array([0.33, 0.21, 0.14])


def _rounded3(v: np.ndarray, digits: int) -> tuple[float, float, float]:
    x, y, z = (round(float(c), digits) for c in v)
    return (x, y, z)


def _rounded2(v: np.ndarray, digits: int) -> tuple[float, float]:
    x, y = (round(float(c), digits) for c in v)
    return (x, y)


def _wide(lo: float, hi: float, spread: float, floor: float | None = None) -> tuple[float, float]:
    """[lo, hi] widened about its centre by `spread` (never below `floor`); exactly [lo, hi] at spread 1."""
    if spread == 1.0:
        return lo, hi
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * spread
    return (mid - half if floor is None else max(floor, mid - half)), mid + half


def _colour(rng: np.random.Generator, s: tuple[float, float], v: tuple[float, float]) -> tuple[float, float, float]:
    while True:
        h = float(rng.uniform(0.0, 1.0))
        if not BALL_HUES[0] <= h <= BALL_HUES[1]:
            break
    r, g, b = colorsys.hsv_to_rgb(h, float(rng.uniform(*s)), float(rng.uniform(*v)))
    return (round(r, 4), round(g, 4), round(b, 4))


def sample_actor(rng: np.random.Generator, actor_id: str, spread: float = 1.0) -> Actor:
    """A person: arm segment lengths x0.85-1.15, thickness, handedness, skin tone, sleeve and shirt colour (the
    lengths' and thickness' ranges and the skin's jitter `spread` times as wide)."""
    if spread < 1.0:
        raise ValueError(f"spread must be >= 1, got {spread!r}")
    k = rng.uniform(*_wide(0.85, 1.15, spread, 0.5), 4)
    t = float(rng.uniform(0.0, 1.0))
    skin = (1.0 - t) * SKIN_LIGHT + t * SKIN_DARK + rng.normal(0.0, 0.02 * spread, 3)
    sleeve = _colour(rng, (0.2, 0.9), (0.2, 0.95))
    return Actor(
        actor_id=actor_id,
        handedness="right" if rng.uniform() < 0.75 else "left",
        upper_arm_m=round(0.29 * k[0], 4),
        forearm_m=round(0.26 * k[1], 4),
        palm_m=round(0.09 * k[2], 4),
        finger_m=round(0.075 * k[3], 4),
        thickness=round(float(rng.uniform(*_wide(0.85, 1.15, spread, 0.5))), 4),
        skin_rgb=_rounded3(np.clip(skin, 0.05, 1.0), 4),
        sleeve_rgb=sleeve,
        shirt_rgb=sleeve if rng.uniform() < 0.5 else _colour(rng, (0.1, 0.9), (0.2, 0.95)),
        sleeve="short" if rng.uniform() < 0.3 else "long",
        shoulder_offset_m=_rounded3(rng.uniform([-0.05, -0.04, -0.03], [0.05, 0.04, 0.03]), 4),
    )


def _angle(rng: np.random.Generator, band: tuple[float, float], exclude: Sequence[tuple[float, float]]) -> float:
    lo, hi = band
    if not -math.pi < lo < hi < 0:
        raise ValueError(f"angle_band must lie inside ]-pi, 0[ with lo < hi, got {band!r}")
    for _ in range(10_000):
        a = float(rng.uniform(lo, hi))
        if not any(e_lo <= a <= e_hi for e_lo, e_hi in exclude):
            return a
    raise ValueError(f"exclude_bands {list(exclude)} leave nothing of angle_band {band!r}")


def sample_lighting(rng: np.random.Generator, lighting: str = "any", spread: float = 1.0) -> Lighting:
    """Light direction, intensity x0.4-1.5 (dim: 0.4-0.8, bright: 0.8-1.5), ambient, shadows (intensity and
    ambient `spread` times as wide)."""
    if lighting not in LIGHTING:
        raise ValueError(f"lighting must be one of {LIGHTING}, got {lighting!r}")
    lo, hi = {"any": (0.4, 1.5), "dim": (0.4, 0.8), "bright": (0.8, 1.5)}[lighting]
    return Lighting(
        intensity=round(float(rng.uniform(*_wide(lo, hi, spread, 0.2))), 4),
        azimuth_rad=round(float(rng.uniform(-math.pi, math.pi)), 4),
        elevation_rad=round(float(rng.uniform(0.5, 1.45)), 4),
        ambient=round(float(rng.uniform(*_wide(0.15, 0.5, spread, 0.05))) * (0.7 if lighting == "dim" else 1.0), 4),
        shadows=bool(rng.uniform() < 0.3),
    )


def sample_gesture(rng: np.random.Generator, actor: Actor, family: str = "plain", *, kind: str = "point",
                   lighting: str = "any", angle_rad: float | None = None,
                   angle_band: tuple[float, float] = (-math.pi + 0.17, -0.17),
                   exclude_bands: Sequence[tuple[float, float]] = (), spread: float = 1.0) -> Scenario:
    """One randomised trial of `actor` against background `family`.

    kind: `point` (a gesture), `rest` (the hand lies at rest throughout) or `none` (nobody: an empty scene),
    the last two for negative examples. The pointed angle is `angle_rad` or uniform over `angle_band` minus
    `exclude_bands`; speed (transport 0.4-1.5 s), onset, hold, retract, the ball's place, lighting, clutter,
    sensor noise (sigma 1-3 of 255), eye jitter, hand shape and distractor motion (half of the gestures: a swaying torso
    or the other hand sliding) vary per gesture; `spread` > 1 widens the hand's distance, the sensor noise and
    the light (domain randomisation, see the module's docstring).
    """
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    if family not in BACKGROUNDS:
        raise ValueError(f"family must be one of {BACKGROUNDS}, got {family!r}")
    theta = float(angle_rad) if angle_rad is not None else _angle(rng, angle_band, exclude_bands)
    if not -math.pi < theta < 0:
        raise ValueError(f"angle_rad must lie in ]-pi, 0[, got {theta!r}")
    per_gesture = rng.uniform([-0.1, -0.08, -0.04], [0.1, 0.08, 0.04])
    shoulder = tuple(round(float(a + b), 4) for a, b in zip(actor.shoulder_offset_m, per_gesture, strict=True))
    gesture_actor = Actor(**{**actor.__dict__, "shoulder_offset_m": shoulder,
                             "elbow_swivel_rad": round(float(rng.uniform(-0.4, 0.4)), 4),
                             "wrist_roll_rad": round(float(rng.uniform(-0.5, 0.5)), 4)})
    onset = round(float(rng.uniform(0.0, 0.3)), 4)
    transport = round(float(rng.uniform(0.4, 1.5)), 4)
    hold = round(float(rng.uniform(0.3, 1.0)), 4)
    retract = bool(rng.uniform() < 0.5)
    duration = onset + transport + hold + (0.4 if retract else 0.0)
    background = Background(
        family=family,
        wall_rgb=_colour(rng, (0.0, 0.4), (0.45, 0.95)),
        table_rgb=_colour(rng, (0.1, 0.6), (0.3, 0.8)),
        clutter=int(rng.integers(0, 4)),
    )
    seed = int(rng.integers(0, 2**31 - 1))
    return pointing(
        name=f"{actor.actor_id}-{kind}-{seed}",
        seed=seed,
        duration_s=round(duration if kind == "point" else float(rng.uniform(0.8, 1.6)), 4),
        ball_angle_rad=round(float(rng.uniform(-math.pi + 0.3, -0.3)), 4),
        ball_distance_px=round(float(rng.uniform(60.0, 110.0)), 2),
        ball_visible=bool(rng.uniform() < 0.5),
        gesture=kind,
        target="direction",
        pointed_angle_rad=theta,
        toward_camera_rad=round(float(rng.uniform(0.0, 0.7)), 4),
        onset_s=onset,
        transport_s=transport,
        hold_s=hold if retract else None,
        retract_s=0.4,
        hand_px=_rounded2(rng.uniform(-HOLD_PX, HOLD_PX, 2), 2),
        hand_depth_m=round(float(rng.uniform(*_wide(0.5, 0.62, spread))), 4),
        rest_px=(round(float(rng.uniform(88.0, 110.0)), 2), round(float(rng.uniform(10.0, 35.0)), 2)),
        reach_from="line",
        reach_px=(round(float(rng.uniform(45.0, 90.0)), 2), round(float(rng.uniform(-12.0, 12.0)), 2)),
        reach_depth_m=round(float(rng.uniform(0.02, 0.15)), 4),
        camera_noise_sigma=round(float(rng.uniform(*_wide(1.0, 3.0, spread, 0.3))), 3),
        camera_jitter_rad=round(math.radians(float(rng.uniform(0.0, 0.3))), 6),
        hand_shape=str(rng.choice(["index", "index", "index", "whole", "bent"])),
        distractor=str(rng.choice(["none", "none", "sway", "idle_hand"])),
        distractor_amp_m=round(float(rng.uniform(0.02, 0.06)), 4),
        distractor_hz=round(float(rng.uniform(0.4, 1.5)), 4),
        actor=gesture_actor,
        lighting=sample_lighting(rng, lighting, spread),
        background=background,
    )
