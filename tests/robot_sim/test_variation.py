"""Scene variation per trial (variation.py, robot_sim's vary_scene, `deixis experiment --vary-scene`): the same
seed and trial give the same scene, trials differ, it is off unless asked for, and every draw stays within the
ranges the module states, so the pipeline sample it makes is the one its docstring describes."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest

from deixis_robot_sim import variation
from deixis_robot_sim.scenario import load_scenario
from deixis_robot_sim.service import RobotSimConfig
from deixis_robot_sim.variation import vary

from .test_driver import FakeStage, Outlet, drive


@pytest.mark.parametrize("name", ["object", "congruent", "incongruent", "two_objects", "cueing"])
def test_the_same_seed_and_trial_give_the_same_scene_and_other_trials_another(name):
    base = load_scenario(name)
    assert vary(base, 0, 3) == vary(base, 0, 3)
    scenes = [vary(base, 0, k) for k in range(10)]
    assert len({s.camera_noise_sigma for s in scenes}) == 10
    assert vary(base, 0, 3) != vary(base, 1, 3)
    assert vary(base, 0, 3) != base


def test_level_zero_is_the_scenario_itself_and_a_level_outside_0_1_fails():
    base = load_scenario("congruent")
    assert vary(base, 0, 3, 0.0) is base
    for bad in (-0.1, 1.5, math.nan):
        with pytest.raises(ValueError):
            vary(base, 0, 3, bad)


def test_the_stream_is_not_the_fields_noise_stream():
    """Trial k of the fields integrates default_rng([seed, k]); the scene's stream must be another one."""
    for k in range(5):
        a = variation.rng_for(0, k).random(8)
        b = np.random.default_rng([0, k]).random(8)
        assert not np.allclose(a, b)


def test_it_is_off_by_default_in_robot_sim_and_in_the_experiment():
    from deixis_experiment.cli import register
    from deixis_experiment.runner import ExperimentConfig, scenario_settings

    assert RobotSimConfig().vary_scene == 0.0
    assert "vary_scene" not in scenario_settings(ExperimentConfig(), "congruent")
    assert scenario_settings(ExperimentConfig(vary_scene=1.0), "congruent")["vary_scene"] == 1.0
    ap = argparse.ArgumentParser()
    register(ap.add_subparsers())
    assert ap.parse_args(["experiment"]).vary_scene == 0.0
    assert ap.parse_args(["experiment", "--vary-scene"]).vary_scene == 1.0
    assert ap.parse_args(["experiment", "--vary-scene", "0.5"]).vary_scene == 0.5
    with pytest.raises(ValueError):
        RobotSimConfig(vary_scene=1.5)


@pytest.mark.parametrize("name", ["congruent", "incongruent"])
def test_every_draw_stays_within_its_stated_range(name):
    base = load_scenario(name)
    a0 = base.actor
    for k in range(300):
        s = vary(base, 7, k)
        a = s.actor
        assert variation.NOISE_SIGMA[0] <= s.camera_noise_sigma <= variation.NOISE_SIGMA[1]
        for n in ("upper_arm_m", "forearm_m", "palm_m", "finger_m", "thickness"):
            assert abs(getattr(a, n) / getattr(a0, n) - 1) <= 0.15 + 1e-3
        for got, was, half in zip(a.shoulder_offset_m, a0.shoulder_offset_m, variation.SHOULDER_M, strict=True):
            assert abs(got - was) <= half + 1e-4
        assert abs(a.elbow_swivel_rad) <= 0.4 + 1e-4 and abs(a.wrist_roll_rad) <= 0.5 + 1e-4
        assert all(abs(h - h0) <= 15 + 0.01 for h, h0 in zip(s.hand_px, base.hand_px, strict=True))
        assert abs(s.hand_depth_m - base.hand_depth_m) <= 0.06 + 1e-4
        assert 45 - 0.01 <= s.reach_px[0] <= 90 + 0.01 and abs(s.reach_px[1]) <= 12 + 0.01
        assert 0.015 - 1e-4 <= s.reach_depth_m <= 0.145 + 1e-4
        assert 0 <= s.onset_s <= base.onset_s + 0.15 + 1e-4
        assert 0.4 / 0.95 - 1e-3 <= s.transport_s / base.transport_s <= 1.5 / 0.95 + 1e-3
        along = s.ball_distance_px - base.ball_distance_px
        across = base.ball_distance_px * (s.ball_angle_rad - base.ball_angle_rad)
        assert abs(along) <= 4 + 1e-2 and abs(across) <= 4 + 1e-2
        # the scenario stays itself: what it points at, who points and how the scene looks
        assert (s.target, s.pointed_angle_rad, s.gesture) == (base.target, base.pointed_angle_rad, base.gesture)
        assert (a.handedness, a.skin_rgb, s.background) == (a0.handedness, a0.skin_rgb, base.background)
        assert s.duration_s == base.duration_s


def test_a_lower_level_narrows_every_shift():
    base = load_scenario("congruent")
    for k in range(50):
        full, half = vary(base, 0, k, 1.0), vary(base, 0, k, 0.5)
        assert half.camera_noise_sigma == pytest.approx(full.camera_noise_sigma / 2, abs=2e-3)
        assert abs(half.hand_px[0] - base.hand_px[0]) == pytest.approx(abs(full.hand_px[0] - base.hand_px[0]) / 2,
                                                                       abs=0.01)


def test_the_driver_calls_the_hook_with_each_trial_index_before_its_reset():
    out, stage = Outlet(), FakeStage()
    calls: list[tuple[int, int]] = []
    drive(out, max_frames=2, trials=3).run(stage, base_seed=10, duration_s=9.0,
                                           before_trial=lambda k: calls.append((k, len(stage.seeds))))
    assert calls == [(0, 0), (1, 1), (2, 2)] and stage.seeds == [10, 11, 12]


def test_a_varied_scene_renders_with_its_ball_a_few_px_away_and_noisy_pixels():
    from deixis_robot_sim.simulation import Simulation

    base = load_scenario("object")
    sim = Simulation(base, 320, 240, seed=0)
    try:
        plain_px, plain = sim.truth()["ball_px"], sim.render().astype(int)
        sim.load(vary(base, 0, 2), 2)
        moved_px, noisy = sim.truth()["ball_px"], sim.render().astype(int)
    finally:
        sim.close()
    shift = math.dist(plain_px, moved_px)
    assert 0 < shift <= 4 * math.sqrt(2) + 0.5
    diff = (noisy - plain)[:40]  # the wall above the table: only the sensor noise changes it
    assert 0.5 < float(np.std(diff)) < 4.0
