"""Eye-turned negatives: a real saccade of robot_sim's eyes, the ball fixated, every frame labelled silent."""

import math

import numpy as np

from deixis_gesture_lab.dataset import Clip, DatasetConfig, render_clip
from deixis_gesture_lab.frames import VIEW_CODE
from deixis_gesture_lab.negatives import SACCADE_PX, plan_eye_clip
from deixis_gesture_lab.randomize import sample_actor
from deixis_robot_sim.simulation import Simulation


def test_a_ball_clip_puts_the_ball_where_the_saccade_lands() -> None:
    actor = sample_actor(np.random.default_rng(0), "a")
    plan = plan_eye_clip(np.random.default_rng(1), actor, "plain", "ball")
    scn = plan.scenario
    assert (scn.ball_visible, scn.ball_distance_px, scn.gesture in ("rest", "none")) == (True, SACCADE_PX, True)
    assert -math.pi < plan.angle_rad < 0 and scn.ball_angle_rad == round(plan.angle_rad, 4)
    sim = Simulation(scn)
    try:
        sim.advance(plan.saccade_s)
        assert sim.command_saccade(plan.angle_rad).accepted
        for _ in range(15):
            sim.advance(1 / 30)
        x, y = sim.truth()["ball_px"]
        assert math.hypot(x - 159.5, y - 119.5) < 8.0  # fixated: in the fovea's centre
    finally:
        sim.close()


def test_plans_are_seeded_and_a_pointing_person_is_caught_holding() -> None:
    actor = sample_actor(np.random.default_rng(0), "a")
    plans = [plan_eye_clip(np.random.default_rng(s), actor, "checker", "saccade") for s in range(12)]
    assert plans[3] == plan_eye_clip(np.random.default_rng(3), actor, "checker", "saccade")
    pointing = [p for p in plans if p.scenario.gesture == "point"]
    assert pointing and all(p.saccade_s >= p.scenario.onset_s + p.scenario.transport_s for p in pointing)
    assert all(p.scenario.hold_s is None for p in pointing)  # held to the clip's end, after the saccade


def test_a_rendered_saccade_clip_is_all_negatives_with_real_flow() -> None:
    cfg = DatasetConfig(actors=1)
    frames = render_clip(Clip(0, 0, "saccade", "plain", 11), cfg)
    assert len(frames) == cfg.negative_frames
    assert np.all(frames.view == VIEW_CODE["saccade"]) and np.all(np.isnan(frames.angle_rad))
    assert frames.flow_valid.all() and not frames.pointing.any() and frames.still.all()
    assert frames.negative_kinds()["saccade"].all()
