"""The pointing-cueing scenarios (cue.py): each cue kind's timing and geometry, as the camera shows it.

What the field model's protocols assume, checked on the rendered scene: a fixation mark in the fovea until the
target comes, the hand in view only from the cue's onset to the target's, travelling along the cued line
(dynamic, motion), not at all (static), or against its finger (against), and the ball appearing at
onset + SOA at the side the scenario names.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from deixis_perception.detector import PerceptionParams, detect_objects
from deixis_robot_sim.cue import FIXATION_OBJECT, Cue, congruent, mirror, motion_angle
from deixis_robot_sim.gesture import phase_at
from deixis_robot_sim.scenario import load_scenario
from deixis_robot_sim.simulation import Simulation

FPS = 30
LEFT, RIGHT = -5 * math.pi / 6, -math.pi / 6
SEEN = PerceptionParams(objects=("ball:h100-130:s120-255:v40-255", FIXATION_OBJECT))


def frames(kind: str, soa_s: float = 0.5, **over) -> list[dict]:
    """Per frame up to 0.2 s past the target: phase, knuckle and fingertip px, and what perception finds."""
    scn = load_scenario("cueing", **{"cue.kind": kind, "cue.soa_s": soa_s, **over})
    sim = Simulation(scn, width=320, height=240)
    out = []
    try:
        for i in range(round((scn.onset_s + soa_s + 0.2) * FPS) + 1):
            lab, truth = sim.labels(), sim.truth()
            objs = {o.name: o for o in detect_objects(sim.render(), SEEN)}
            out.append({"t": i / FPS, "phase": truth["phase"], "knuckle": lab["knuckle_px"], "tip": lab["fingertip_px"],
                        "objects": objs})
            sim.advance(1 / FPS)
    finally:
        sim.close()
    return out


def image_angle(a, b) -> float:
    """The image angle (y up) of the vector from pixel a to pixel b."""
    return math.atan2(-(b[1] - a[1]), b[0] - a[0])


def off(a: float, b: float) -> float:
    return abs(math.remainder(a - b, math.tau))


def during(fr: list[dict], kind: str, soa_s: float) -> list[dict]:
    return [f for f in fr if 0.5 - 1e-9 <= f["t"] < 0.5 + soa_s - 1e-9]


@pytest.fixture(scope="module")
def runs() -> dict[str, list[dict]]:
    return {kind: frames(kind) for kind in ("dynamic", "static", "motion", "against", "none")}


@pytest.mark.parametrize("kind", ["dynamic", "static", "motion", "against", "none"])
def test_the_timeline_fixation_cue_then_target(runs, kind):
    for f in runs[kind]:
        before, target = f["t"] < 0.5 - 1e-9, f["t"] >= 1.0 - 1e-9
        cue_on = not before and not target and kind != "none"
        assert (f["phase"] != "none") == cue_on, f
        assert ("ball" in f["objects"]) == target, f  # the target only from onset + SOA
        assert ("fixation" in f["objects"]) == (not target), f  # the mark until the target comes
        if not target:
            assert f["objects"]["fixation"].distance_px < 16, f  # in the fovea: the fields' fixation drive
            assert f["objects"]["fixation"].above_midline  # far from every pointed angle on the table


def test_static_appears_pointing_and_does_not_move(runs):
    cue = during(runs["static"], "static", 0.5)
    assert {f["phase"] for f in cue} == {"hold"}
    path = np.array([f["knuckle"] for f in cue])
    assert np.ptp(path, axis=0).max() < 0.5  # no motion at all
    assert off(image_angle(cue[0]["knuckle"], cue[0]["tip"]), LEFT) < math.radians(15)


@pytest.mark.parametrize("kind, moves_to", [("dynamic", LEFT), ("motion", LEFT), ("against", RIGHT)])
def test_the_hand_travels_along_the_cued_line_or_against_it(runs, kind, moves_to):
    cue = during(runs[kind], kind, 0.5)
    start, end = cue[0]["knuckle"], cue[-1]["knuckle"]
    assert math.dist(start, end) > 40  # a reach, not a twitch
    assert off(image_angle(start, end), moves_to) < math.radians(15)
    assert math.dist(end, (159.5, 119.5)) < 6  # ending at the centre, where the mark is
    finger = image_angle(end, cue[-1]["tip"])
    if kind == "dynamic":
        assert off(finger, LEFT) < math.radians(15)  # the finger along the motion
    if kind == "against":
        assert off(finger, LEFT) < math.radians(15)  # the finger to the cued side, the hand moving to the other
        assert math.cos(finger) * math.cos(image_angle(start, end)) < 0


def test_motion_has_no_finger(runs):
    """A fist: the fingertip stays within a knuckle's reach, where a pointing finger sticks out ~7 cm."""
    reach = [math.dist(f["knuckle"], f["tip"]) for f in during(runs["motion"], "motion", 0.5)]
    finger = [math.dist(f["knuckle"], f["tip"]) for f in during(runs["dynamic"], "dynamic", 0.5)]
    assert max(reach) < 0.5 * min(finger)


@pytest.mark.parametrize("ball, side", [(LEFT, True), (RIGHT, False)])
def test_the_target_appears_at_onset_plus_soa_on_the_side_named(ball, side):
    fr = frames("dynamic", soa_s=0.1, ball_angle_rad=ball)
    first = next(f for f in fr if "ball" in f["objects"])
    assert first["t"] == pytest.approx(0.6, abs=1e-6)
    assert off(first["objects"]["ball"].angle_rad, ball) < math.radians(5)
    assert congruent(LEFT, ball) is side


def test_cue_rules():
    assert motion_angle("against", LEFT) == pytest.approx(RIGHT) and mirror(RIGHT) == pytest.approx(LEFT)
    assert motion_angle("static", LEFT) is None
    with pytest.raises(ValueError, match="cue kind"):
        Cue(kind="wave")
    with pytest.raises(ValueError, match="needs a cueing scenario"):
        load_scenario("congruent", **{"cue.kind": "dynamic"})
    scn = load_scenario("cueing", **{"cue.kind": "motion"})
    assert scn.shape == "fist" and scn.replace(**{"cue.kind": "dynamic"}).shape == "index"
    assert phase_at(scn, 0.49)[0] == "none" and phase_at(scn, 0.5)[0] == "transport" and phase_at(scn, 0.6)[0] == "none"


@pytest.mark.parametrize("kind", ["none", "dynamic", "static", "motion", "against"])
def test_each_cue_is_a_timeline_that_reads_back_as_that_cue(kind):
    scn = load_scenario("cueing", soa_s=0.3, **{"cue.kind": kind})
    assert scn.cue == Cue(kind, 0.3)
    assert scn.timeline[0].kind == "away" and scn.timeline[-1].kind == "away"
    assert scn.timeline[-1].start == ("onset_s + soa_s" if kind != "none" else 0.0)  # the hand goes with the cue
    assert scn.ball.appear == "onset_s + soa_s"
    assert phase_at(scn, 0.79)[0] == ("none" if kind == "none" else "hold" if kind == "static" else "transport")
    assert phase_at(scn, 0.81)[0] == "none"
