"""Perception on frames of robot_sim's MuJoCo scene: the rendered blue ball's detected angle matches the
scene's ground truth, at several places, with sensor noise; told no colours, perception reports the scene's
objects and nothing else (not the red shirt and sleeves, the skin or the table) through whole trials of every
built-in scene, a saccade included (docs/results/perception.md has the counts)."""

from __future__ import annotations

import math

import pytest

from deixis_perception import BALL_OBJECTS, PerceptionParams, detect_objects
from deixis_robot_sim.scenario import load_scenario
from deixis_robot_sim.simulation import Simulation


@pytest.mark.parametrize("angle", [-0.4, -1.2, -2.0, -2.8])
def test_rendered_ball_angle_matches_truth(angle: float) -> None:
    scenario = load_scenario("object").replace(ball_angle_rad=angle, camera_noise_sigma=2.0)
    sim = Simulation(scenario, 320, 240, seed=3)
    try:
        img, truth = sim.render(), sim.truth()
    finally:
        sim.close()
    (ball,) = detect_objects(img)
    assert ball.name == "blue" and not ball.above_midline
    assert detect_objects(img, PerceptionParams(objects=BALL_OBJECTS))[0].px == ball.px
    assert abs(ball.angle_rad - truth["ball_angle_rad"]) < 0.01
    assert abs(ball.px[0] - truth["ball_px"][0]) < 1.5 and abs(ball.px[1] - truth["ball_px"][1]) < 1.5
    assert ball.area_px > 200


def test_each_scenario_sees_one_ball() -> None:
    for name in ("object", "congruent", "incongruent"):
        sim = Simulation(name, 320, 240, seed=1)
        try:
            objs, truth = detect_objects(sim.render()), sim.truth()
        finally:
            sim.close()
        assert [o.name for o in objs] == ["blue"], name  # the red sleeve, the skin and the table are not objects
        assert abs(objs[0].angle_rad - truth["ball_angle_rad"]) < 0.01


@pytest.mark.parametrize("name", ["object", "congruent", "incongruent", "two_objects", "cueing"])
def test_only_the_scenes_objects_through_a_trial(name: str) -> None:
    """Every other frame of a whole trial, the eyes making a saccade to the ball half-way: each report lies on an
    object in view (the balls, the cueing task's fixation mark) and each object in view is reported."""
    sim = Simulation(name, 320, 240, seed=1)
    wrong: list[str] = []
    try:
        n = round(sim.scenario.duration_s * 30)
        for k in range(n):
            if k % 2 == 0:
                objs, truth = detect_objects(sim.render()), sim.in_view()
                assert truth, f"{name} frame {k}: nothing in view"
                for o in objs:
                    if not any(math.dist(o.px, t["px"]) <= max(3.0, t["radius_px"]) for t in truth):
                        wrong.append(f"frame {k}: a {o.name} blob at {o.px} is no object of the scene")
                for t in truth:
                    if not any(math.dist(o.px, t["px"]) <= max(3.0, t["radius_px"]) for o in objs):
                        wrong.append(f"frame {k}: {t['name']} at {t['px']} not seen")
            if k == n // 2:
                sim.command_saccade(float(sim.truth()["ball_angle_rad"]))
            sim.advance(1 / 30)
    finally:
        sim.close()
    assert not wrong, "\n".join(wrong[:10])
