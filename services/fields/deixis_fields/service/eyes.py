"""How the head-centred fields follow the eyes: the rules the live driver applies around each saccade.

Why these rules (docs/results/following-the-eyes.md has the measurements): the perception and
pointing fields lived on angles around the *current* image centre, so a saccade moved everything they held
(they are head-centred now, which keeps places put, but what is seen mid-flight is still smeared).
Their peaks sustain themselves, so without a rule a peak at an object's old retinal angle survives the
saccade and drives the next one to where nothing is. The rules, each by the name the code and the README use:

- **Suppression until landing** (`Flight`): from the onset of a saccade until the eyes have landed (and the model's
  own saccade is over), the live inputs are off; frames seen while the eyes move carry nothing the model should
  integrate. "Landed" is read from the robot's eye state when it publishes one (robot_sim's EyeState: settled, at
  the fixation this saccade commanded); a command the robot refused or never got ends the wait after
  `max_flight_s`. Without any eye state (a camera and no robot), the eyes are taken to have landed `settle_s` of
  sim time after the frame that decided the saccade.
- **Release** at the saccade and on landing: on the frame that carries a saccade, and again on the first frame
  after the eyes landed, the fields named in `release` (the perception and pointing fields) go back to rest. Their
  polar coordinates cannot be remapped by a gaze shift (a shift of the image is no shift along the angle), so the
  honest choice is to let go and read the new view afresh. Letting go at once matters when the pipeline lags the
  robot: a self-sustained peak kept through a long wait for the eyes drives the attention and motor fields into a
  second saccade to the old place. The attention and motor fields are inhibited by the reset node during the
  saccade (IOWA §1.8).
- **Fixation** (a foveated object is fixation, not a place; `foveated`): an object within `fovea_radius_px` of the
  image centre has an angle that is noise (its residual offset), so it drives the fixation node x (I_x =
  `fixation_level`, the IOWA fixation stimulus) instead of a Gaussian in the perception field. The attention
  field's foveal bump from x is masked from the motor field, so a fixated object causes no saccade (IOWA §1.4).
- **Point at the fovea** (pointing at what the eyes are on is pointing at the fovea; `points_at`): the person's
  finger still aims at the object the eyes have landed on (a head-centred angle within `pointed_fixation_tol_rad`
  of that object's), and it drives the pointing field at the model's fovea (the space's centre, which the foveal
  mask keeps from the motor field) instead of at the object's place, so a held point keeps the attention where the
  eyes are and holds off the other objects, and moves them only when it turns to another place.
- **Motion disengages** (a hand moving to another place disengages fixation; `disengaged`, `motion_disengages`):
  while the flow network reports the hand moving and pointing away from the object the eyes are on (not within
  `pointed_fixation_tol_rad` of it), the fixation node's drive is withdrawn (I_x = 0), as at a gap (IOWA §1.4: the
  fixation stimulus gone, saccades come sooner). Why motion and not the edge network's reading as well: a held hand
  carries no news, and a hand held at another place (the incongruent scene's) would keep the eyes unengaged for as
  long as it is held; tried in lock-step (two_objects, 20 trials), the edge reading as well gave the same share on
  the pointed object (81 %) with more looks away (2.85 saccades per trial against 2.55). A new movement is what a
  re-pointing person makes.
- **Point engages** (a point at what the eyes are on engages them; `gaze_drive`, `point_engages`): while the edge
  network reads the person's hand pointing at the object the eyes are on (point at the fovea's test on the held
  point) and motion has not disengaged them, the gaze-change node's drive I_g is `joint_gaze_drive` (2) instead of
  the protocol's tonic 4. In IOWA, g is the drive to leave fixation (4 always, 8 at the tone that calls the eyes
  away); a partner pointing at the very thing looked at is the opposite of a call away, so it lowers that drive.
  Without it, a lone other object in the periphery won a saccade against fixation in about a third of the
  two-object trials while the person still pointed at the first. Following is untouched by construction: once the
  hand points elsewhere the test fails and I_g is the protocol's again (and motion disengages has withdrawn I_x). A
  node's drive and not a field input, because a stronger foveal input to the pointing field builds a self-sustained
  peak that outlasts the point and held the eyes when the person re-pointed.

The fields themselves are head-centred (driver.py): every angle is measured around the head's straight-ahead
point (`ahead_px`), so what the fields hold after a saccade is still where it was on the table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TypeGuard

from deixis_proto import DetectedObject, EyeState


@dataclass(frozen=True)
class EyeRules:
    """The rules' settings (a rule is off when its setting is 0 / empty / False)."""

    settle_s: float = 0.15
    fovea_radius_px: float = 16.0
    fixation_level: float = 7.0
    release: tuple[str, ...] = ("p", "ptr")
    max_flight_s: float = 1.0
    pointed_fixation_tol_rad: float = 0.35
    motion_disengages: bool = True
    point_engages: bool = True
    joint_gaze_drive: float = 2.0

    def __post_init__(self) -> None:
        for name in ("settle_s", "fovea_radius_px", "fixation_level", "max_flight_s", "pointed_fixation_tol_rad",
                     "joint_gaze_drive"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")

    def foveated(self, obj: DetectedObject) -> bool:
        """Is this object at fixation? (Unknown distance: no, its angle is all there is.)"""
        return obj.distance_px is not None and obj.distance_px <= self.fovea_radius_px

    def points_at(self, pointed_rad: float, fixated_rad: float) -> bool:
        """Does a pointed (head-centred) angle point at the object the eyes are on? (Point at the fovea.)"""
        return abs(math.remainder(pointed_rad - fixated_rad, math.tau)) <= self.pointed_fixation_tol_rad

    def disengaged(self, flow_rad: float | None, fixated_rad: float | None) -> bool:
        """Does a moving hand point away from the object the eyes are on, withdrawing fixation? (Motion disengages.)"""
        return self.motion_disengages and flow_rad is not None and fixated_rad is not None \
            and not self.points_at(flow_rad, fixated_rad)

    def gaze_drive(self, edge_rad: float | None, fixated_rad: float | None, disengaged: bool) -> float | None:
        """The gaze-change drive I_g while a held point is at the object the eyes are on, else None: the
        protocol's own. (Point engages.)"""
        joint = self.point_engages and not disengaged and edge_rad is not None and fixated_rad is not None \
            and self.points_at(edge_rad, fixated_rad)
        return self.joint_gaze_drive if joint else None


class Flight:
    """The state of suppression until landing: whether the eyes are taken to be moving, for which command, and
    since when."""

    def __init__(self, rules: EyeRules) -> None:
        self.rules = rules
        self.since_s: float | None = None
        self.angle: float | None = None
        self.saccades = 0
        self.landings = 0
        self.timeouts = 0

    @property
    def moving(self) -> bool:
        return self.since_s is not None

    def start(self, frame_time_s: float, angle_rad: float) -> None:
        """A saccade to `angle_rad` began while integrating up to the frame at `frame_time_s`."""
        self.saccades += 1
        self.since_s, self.angle = frame_time_s, angle_rad

    def _commanded(self, gaze: EyeState | None) -> TypeGuard[EyeState]:
        return gaze is not None and gaze.fixation_angle_rad is not None and self.angle is not None \
            and abs(gaze.fixation_angle_rad - self.angle) < 1e-9

    def landed(self, frame_time_s: float, model_in_saccade: bool, gaze: EyeState | None, gaze_known: bool,
               newest: EyeState | None = None) -> bool:
        """True once, on the first frame the eyes have landed (then the fields are released).

        `gaze` is the robot's eye state of this frame (None: none came with it), `newest` the newest eye state
        received (in real time the robot can be far ahead of the frame integrated here); `gaze_known` says
        whether the robot publishes eye states at all. The wait for a refused command is measured on the
        robot's clock (the newest eye state), so a pipeline that lags behind the robot never times out a
        command the robot took.
        """
        if self.since_s is None or model_in_saccade:
            return False
        waited = frame_time_s - self.since_s
        if gaze_known:
            if not (self._commanded(gaze) and gaze.settled):
                if self._commanded(newest):
                    return False  # taken: the eyes land on a frame still to come
                ahead = newest.stamp.sim_time_s - self.since_s if newest is not None else waited
                if max(waited, ahead) < self.rules.max_flight_s - 1e-9:
                    return False
                self.timeouts += 1  # refused (too soon, out of range) or lost: the eyes did not move for it
        elif waited < self.rules.settle_s - 1e-9:
            return False
        self.since_s = self.angle = None
        self.landings += 1
        return True

    def reset(self) -> None:
        self.since_s = self.angle = None
