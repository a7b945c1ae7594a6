"""The two-object scene: a blue and a green ball, the hand points at the blue one, holds, then at the green one.
Perception (two colour specs) sees both all along; the truth says which is pointed at; a saccade lands on either."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from deixis_perception import PerceptionParams, detect_objects
from deixis_robot_sim.gesture import phase_at
from deixis_robot_sim.scenario import load_scenario
from deixis_robot_sim.simulation import Simulation

TWO = PerceptionParams(objects=("ball:h100-130:s120-255:v40-255", "green:h45-80:s120-255:v40-255"))
BLUE, GREEN = -2 * math.pi / 3, -math.pi / 4
FPS = 30.0


@pytest.fixture(scope="module")
def run():
    """Every 5th frame of the whole 4-s trial: perception's objects, SceneTruth's fields, the pointed truth."""
    sim = Simulation("two_objects")
    out = []
    try:
        for n in range(121):
            if n % 5 == 0:
                out.append((n, detect_objects(sim.render(), TWO), sim.truth(), sim.pointed()))
            sim.advance(1 / FPS)
    finally:
        sim.close()
    return out


def test_perception_sees_both_objects_in_every_frame(run):
    for n, objs, _, _ in run:
        by = {o.name: o for o in objs}
        assert set(by) == {"ball", "green"}, (n, objs)
        assert abs(by["ball"].angle_rad - BLUE) < 0.02 and abs(by["green"].angle_rad - GREEN) < 0.02
        assert all(abs(o.distance_px - 80.0) < 2.0 for o in objs)


def test_the_hand_points_at_the_blue_ball_then_at_the_green_one(run):
    """The shipped switch is a new gesture (a retract to the start of a reach to the green ball): a pull-back
    that points at nothing, then a reach along the line to the green ball, held from 2.5 s."""
    phases = set()
    for n, _, truth, pointed in run:
        t = n / FPS
        if 0.3 < t < 2.0:
            assert truth["phase"] == "hold" and pointed["pointed_object"] == "ball"
            assert math.degrees(abs(truth["pointed_angle_rad"] - BLUE)) < 3.0
        elif 2.0 <= t < 2.2:
            assert truth["phase"] == "retract" and pointed["pointed_object"] is None
        elif t >= 2.55:
            assert truth["phase"] == "hold" and pointed["pointed_object"] == "object2"
            assert math.degrees(abs(truth["pointed_angle_rad"] - GREEN)) < 3.0
        phases.add(truth["phase"])
        if pointed["gaze_to_pointed_deg"] is not None:
            assert pointed["gaze_to_pointed_deg"] > 10.0, "the eyes at rest are on neither"
    assert {"transport", "hold", "retract"} <= phases


def test_the_new_reach_moves_along_the_line_to_the_second_object():
    """A retract then a reach: the fingertip's image path in the reach runs towards the green ball (the flow
    network reads a direction from it); a `turn` segment instead: the hand turns in place, the tip barely travels."""
    def tip_path(scenario):
        sim = Simulation(load_scenario(scenario))
        try:
            tips = {}
            for n in range(80):
                tips[n] = sim.truth()["fingertip_px"]
                sim.advance(1 / FPS)
            return tips
        finally:
            sim.close()

    line, turn = tip_path("two_objects"), tip_path(Path(__file__).with_name("scenes") / "two_objects_turn.toml")
    a, b = line[66], line[75]  # 2.2 s (the reach starts) and 2.5 s (it holds)
    heading = math.atan2(-(b[1] - a[1]), b[0] - a[0])
    assert abs(math.remainder(heading - GREEN, math.tau)) < 0.5 and math.dist(a, b) > 20.0
    assert math.dist(turn[45], turn[54]) < math.dist(a, b)  # its turn: 1.5-1.8 s


@pytest.mark.parametrize("name, angle", [("ball", BLUE), ("green", GREEN)])
def test_a_saccade_lands_on_either_object(name, angle):
    sim = Simulation("two_objects")
    try:
        for _ in range(75):  # 2.5 s: the hand holds the green ball
            sim.advance(1 / FPS)
        objs = detect_objects(sim.render(), TWO)
        r = sim.command_saccade(angle + 0.15, objs)
        assert r.aimed_at == name
        for _ in range(15):
            sim.advance(1 / FPS)
        on = {o["name"]: o["gaze_deg"] for o in sim.objects()}
        assert on["ball" if name == "ball" else "object2"] < 1.0
        assert sim.pointed()["pointed_object"] == "object2"
    finally:
        sim.close()


def test_the_second_gesture_is_checked():
    with pytest.raises(ValueError, match="switch_s: no segment"):
        load_scenario("congruent", switch_s=1.0)
    with pytest.raises(ValueError, match="not before an earlier segment"):
        load_scenario("two_objects", onset_s=2.5)  # the first reach after the switch
    with pytest.raises(ValueError, match="angle_rad must lie in"):
        load_scenario("two_objects", objects=[{"name": "ball"}, {"name": "object2", "angle_rad": 0.5}])
    held = load_scenario("two_objects", hold_s=0.5)  # ends the last hold: 0.5 s, then back along its line
    assert [phase_at(held, t)[0] for t in (2.6, 3.1, 3.5)] == ["hold", "retract", "rest"]


def test_one_object_scenes_have_no_second_object():
    sim = Simulation("congruent")
    try:
        assert sim.layout.ball2 is None and len(sim.layout.balls) == 1
        assert [o["name"] for o in sim.objects()] == ["ball"]
    finally:
        sim.close()


def test_the_service_takes_the_scenario_by_name():
    from deixis_robot_sim.service import RobotSimConfig

    scn = RobotSimConfig(scenario="two_objects").load()
    assert scn.name == "two_objects" and scn.switch_s == 2.0 and scn.part("object2").angle_rad == pytest.approx(GREEN)
