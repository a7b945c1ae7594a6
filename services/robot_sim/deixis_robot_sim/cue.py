"""The pointing-cueing task as timelines: a fixated mark at the centre, a cue of some kind, then a target ball.

Why these pieces (Rohlfing, Longo & Bertenthal 2012; the field model's models/cueing.protocol.toml): the
infants fixate the hand at the centre; from the cue's onset the hand either reaches along the pointing line
(`dynamic`), appears already pointing and holds still (`static`), moves along the line as a fist with no finger
pointing (`motion`), or moves one way while its finger points the other (`against`: the finger at the cued
angle a, the hand travelling towards its mirror image -pi - a, the other side of the table); `none` shows no
hand at all (the baseline). At the cue's onset + SOA the target ball appears and the hand goes, so the infants
need not disengage from it (Farroni et al.'s technique).

Each kind is a timeline (timeline.py) over the scenario's named times `onset_s` (the cue's onset), `transport_s`
and `soa_s`: the arm away until the cue, the cue's segments, the arm away again from `onset_s + soa_s`. The
target ball appears and the fixation mark vanishes at that same time (assets/cueing.toml says so in its objects).

How the pipeline gets the fixation the protocols assume: the fields drive the fixation node only from a
*foveated object* (fields eyes.py rule 3), and a hand is not an object. So the scene carries a small green
fixation mark (an object of kind `mark`) where the hand is held, a few px above the hold knuckle and a little
nearer the eyes than the hand (never hidden behind it). Perception, told to look for it (`fixation:h45-80:...`),
sees it within the fovea radius, which the fields turn into the fixation drive I_x; it goes when the target
comes, as the protocols' fixation drive does. It sits straight above the centre (image angle pi/2), so its
residual angle is never near a pointed angle on the table (rule 4 would then move the pointing to the fovea).
Until the cue the pointing arm is out of view: a still hand in a pointing pose would be read by the edge
network, a cue before the cue.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from .timeline import Segment

CUE_KINDS = ("none", "dynamic", "static", "motion", "against")
FIXATION_OBJECT = "fixation:h45-80:s120-255:v40-255"  # perception's colour range for the (green) mark
CUED = "cued"  # the cueing scenario's target: the finger direction at the cued angle


@dataclass(frozen=True)
class Cue:
    """What a cueing scenario's timeline makes: the cue's kind and its SOA (read back by `describe`)."""

    kind: str = "dynamic"
    soa_s: float = 0.1

    def __post_init__(self) -> None:
        if self.kind not in CUE_KINDS:
            raise ValueError(f"cue kind must be one of {CUE_KINDS}, got {self.kind!r}")
        if not (isinstance(self.soa_s, int | float) and math.isfinite(self.soa_s) and self.soa_s > 0):
            raise ValueError(f"cue soa_s must be a positive number of seconds, got {self.soa_s!r}")

    @property
    def moves(self) -> bool:
        """Does the hand travel during the cue? (static: it appears at its hold pose; none: no hand.)"""
        return self.kind in ("dynamic", "motion", "against")


def segments(kind: str, at: str = CUED) -> tuple[Segment, ...]:
    """The timeline of one kind of cue at target `at` (see the module docstring)."""
    Cue(kind)  # the kind's check
    away, gone = Segment("away", at=at, start=0.0), Segment("away", at=at, start="onset_s + soa_s")
    if kind == "none":
        return (away,)
    if kind == "static":
        return away, Segment("appear", at=at, start="onset_s"), gone
    reach = Segment("reach", at=at, start="onset_s", duration="transport_s",
                    pose="mirror" if kind == "against" else "line")
    return away, reach, Segment("hold", at=at), gone


def describe(timeline: Sequence[Segment], hand_shape: str, soa_s: float) -> Cue:
    """The cue a cueing timeline makes (the kind `segments` wrote it for; `motion` is a reach with a fist)."""
    shown = [s for s in timeline if s.kind != "away"]
    if not shown:
        return Cue("none", soa_s)
    if shown[0].kind == "appear":
        return Cue("static", soa_s)
    if shown[0].pose == "mirror":
        return Cue("against", soa_s)
    return Cue("motion" if hand_shape == "fist" else "dynamic", soa_s)


def mirror(angle_rad: float) -> float:
    """The other side of the table: an image angle a -> -pi - a (left <-> right about the vertical)."""
    return -math.pi - angle_rad


def motion_angle(kind: str, cued_rad: float) -> float | None:
    """The image direction the hand travels in during the cue (None: it does not travel)."""
    if kind in ("dynamic", "motion"):
        return cued_rad
    if kind == "against":
        return mirror(cued_rad)
    return None


def congruent(cued_rad: float, ball_rad: float) -> bool:
    """Is the target on the cued side (left / right of the vertical through the centre)?"""
    return (cued_rad < -math.pi / 2) == (ball_rad < -math.pi / 2)
