"""Scenarios as data, the gesture's timing maths, and the randomised training gestures."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from deixis_gesture_lab.randomize import sample_actor, sample_gesture
from deixis_robot_sim.camera import image_angle
from deixis_robot_sim.gesture import min_jerk, phase_at
from deixis_robot_sim.scenario import Scenario, load_scenario, pointing
from deixis_robot_sim.simulation import Simulation


def test_builtin_scenarios_follow_the_paper():
    obj, con, inc = (load_scenario(n) for n in ("object", "congruent", "incongruent"))
    for s in (obj, con, inc):
        assert s.ball_angle_rad == pytest.approx(-2 * math.pi / 3)
    assert obj.gesture == "none" and obj.aims_at is None
    assert con.gesture == "point" and con.aims_at == pytest.approx(-2 * math.pi / 3)
    assert inc.aims_at == pytest.approx(-math.pi / 6)


def test_overrides_and_files(tmp_path):
    s = load_scenario("congruent", seed=7, onset_s=0.2, **{"actor.handedness": "left"})
    assert (s.seed, s.onset_s, s.actor.handedness) == (7, 0.2, "left")
    path = tmp_path / "mine.toml"
    path.write_text('name = "mine"\n[times]\nonset_s = 0.1\ntransport_s = 0.4\n'
                    '[[objects]]\nname = "ball"\n[[targets]]\nname = "spot"\nangle_rad = -1.0\n'
                    '[[timeline]]\nkind = "reach"\nat = "spot"\nstart = "onset_s"\nduration = "transport_s"\n'
                    '[[timeline]]\nkind = "hold"\n[lighting]\nintensity = 0.5\n')
    mine = load_scenario(path, transport_s=0.8)
    assert (mine.name, mine.pointed_angle_rad, mine.transport_s, mine.lighting.intensity) == (
        "mine", -1.0, 0.8, 0.5)
    assert mine.target == "table" and mine.timeline[1].at is None and phase_at(mine, 0.5)[0] == "transport"
    assert Scenario().replace(seed=3).seed == 3


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ('colour = "red"\n', "scenario: unknown key 'colour'; valid keys are"),
        ('[[objects]]\nname = "ball"\nshine = 1\n', r"objects\[0\]: unknown key 'shine'"),
        ('[[timeline]]\nkind = "wave"\nat = "ball"\n', r"timeline\[0\]: unknown segment kind 'wave'; the kinds are"),
        ('[[timeline]]\nkind = "reach"\nat = "ball"\n', "a reach segment needs a duration"),
        ('[[timeline]]\nkind = "hold"\nat = "cup"\n', "points at 'cup', which is no ball or target"),
        ('[[timeline]]\nkind = "reach"\nat = "ball"\nduration = "go_s"\n', "'go_s' is not one of the scenario's"),
        ("[camera]\nfov = 1\n", "scenario: unknown key 'camera'"),
        ("[actor]\nheight_m = 1.8\n", "actor: unknown key 'height_m'"),
        ('[[objects]]\nname = "m"\nkind = "mark"\nat = "m"\n', "one or 2 balls"),
        ('[[timeline]]\nkind = "hold"\nat = "ball"\n[[timeline]]\nkind = "reach"\nduration = 0.3\n',
         "follows a segment with no duration: give it a start"),
    ],
)
def test_a_scenario_file_with_an_unknown_key_or_kind_fails_in_one_line(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=match) as e:
        load_scenario(path)
    assert "\n" not in str(e.value) and str(path) in str(e.value)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"ball_angle_rad": 0.5}, "ball_angle_rad"),
        ({"target": "table"}, "pointed_angle_rad"),
        ({"gesture": "wave"}, "gesture"),
        ({"colour": "red"}, "unknown key"),
        ({"actor.handedness": "both"}, "handedness"),
        ({"transport_s": -1.0}, "transport_s"),
        ({"background.family": "marble"}, "family"),
        ({"hand_shape": "claw"}, "hand_shape"),
        ({"switch_s": 1.0}, "switch_s: no segment"),
        ({"cue.soa_s": 0.2}, "needs a cueing scenario"),
        ({"distractor": "dog"}, "distractor"),
    ],
)
def test_bad_scenarios_fail_with_the_key_named(changes, match):
    with pytest.raises(ValueError, match=match):
        load_scenario("congruent", **changes)


def test_bad_toml_is_reported(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(ValueError, match="not valid TOML"):
        load_scenario(bad)


def test_minimum_jerk_profile_and_phases():
    assert min_jerk(0.0) == 0.0 and min_jerk(1.0) == pytest.approx(1.0) and min_jerk(0.5) == pytest.approx(0.5)
    xs = [min_jerk(t) for t in np.linspace(0, 1, 101)]
    assert all(b >= a for a, b in itertools.pairwise(xs))
    eps = 1e-4
    assert (min_jerk(eps) - min_jerk(0)) / eps < 1e-3  # starts and ends at rest
    s = load_scenario("congruent", hold_s=0.5, onset_s=0.1, transport_s=0.4)
    assert [phase_at(s, t)[0] for t in (0.05, 0.3, 0.7, 1.1, 1.5)] == ["rest", "transport", "hold", "retract", "rest"]


def test_actor_and_gesture_sampling_is_seeded():
    a1 = sample_actor(np.random.default_rng(3), "anna")
    a2 = sample_actor(np.random.default_rng(3), "anna")
    assert a1 == a2 and a1 != sample_actor(np.random.default_rng(4), "anna")
    g1 = sample_gesture(np.random.default_rng(9), a1, family="checker")
    g2 = sample_gesture(np.random.default_rng(9), a1, family="checker")
    assert g1 == g2 and g1.background.family == "checker"


def test_held_out_bands_are_never_drawn():
    rng = np.random.default_rng(0)
    actor = sample_actor(rng, "a")
    band = (-2.0, -1.5)
    angles = [sample_gesture(rng, actor, exclude_bands=[band]).pointed_angle_rad for _ in range(300)]
    assert not any(band[0] <= a <= band[1] for a in angles)
    lo, hi = -math.pi + 0.17, -0.17
    left = np.mean([a < band[0] for a in angles])
    assert left == pytest.approx((band[0] - lo) / ((band[0] - lo) + (hi - band[1])), abs=0.08)
    hist, _ = np.histogram([a for a in angles if a > band[1]], bins=4, range=(band[1], hi))
    assert hist.min() > 0.6 * hist.mean(), f"angles bunch up: {hist}"
    with pytest.raises(ValueError, match="leave nothing"):
        sample_gesture(rng, actor, angle_band=(-2.0, -1.5), exclude_bands=[(-2.1, -1.4)])


def _at_hold(scn) -> tuple[Simulation, dict, float]:
    """A small render of `scn` advanced to early hold: the simulation, its truth, and the label error (deg)."""
    sim = Simulation(scn, width=160, height=120)
    while sim.sim_time_s < scn.onset_s + scn.transport_s + 0.05:
        sim.advance(1 / 30)
    truth = sim.truth()
    assert truth["phase"] == "hold"
    err = math.remainder(truth["pointed_angle_rad"] - scn.pointed_angle_rad, 2 * math.pi)
    return sim, truth, abs(math.degrees(err))


def test_random_gestures_point_where_labelled_with_the_hand_in_the_fovea():
    rng = np.random.default_rng(11)
    errors, reach_errors = [], []
    for i in range(10):
        actor = sample_actor(rng, f"actor{i % 3}")
        scn = sample_gesture(rng, actor, family=("plain", "checker", "gradient", "noise")[i % 4])
        sim, truth, err_deg = _at_hold(scn)
        errors.append(err_deg)
        start, end = (sim.rest_camera.project(p.knuckle) for p in (sim.layout.rest, sim.layout.hold))
        off_line = math.remainder(image_angle(start, end) - scn.pointed_angle_rad, 2 * math.pi)
        reach_errors.append(abs(math.degrees(off_line)))
        c = np.array(sim.camera().centre_px)
        assert np.all(np.abs(np.array(truth["fingertip_px"]) - c) < 84 / 2), "fovea at half size"
        img = sim.render()
        assert img.shape == (120, 160, 3) and img.std() > 5
    assert max(errors) < 3.0
    # the knuckle's path: along the line, up to +-12 px across over 45-90 px (15 deg at most)
    assert max(reach_errors) < 16, f"the reach runs along the pointing line: {reach_errors}"


def test_a_reach_from_the_table_starts_on_the_table_beside_the_fovea():
    sim = Simulation(pointing(reach_from="table"))
    tip = np.array(sim.truth()["fingertip_px"]) - np.array(sim.camera().centre_px)
    assert np.max(np.abs(tip)) > 70, "at rest the hand sits at or beyond the fovea's edge"
    with pytest.raises(ValueError, match="reach_from"):
        pointing(reach_from="air")
    with pytest.raises(ValueError, match="pose must be one of"):
        load_scenario("congruent", **{"timeline": [{"kind": "reach", "at": "ball", "duration": 0.3, "pose": "air"}]})


def test_negative_examples_rest_and_empty_scenes():
    rng = np.random.default_rng(2)
    actor = sample_actor(rng, "neg")
    rest = Simulation(sample_gesture(rng, actor, kind="rest"))
    rest.advance(0.5)
    assert rest.truth()["phase"] == "rest" and rest.truth()["pointed_angle_rad"] is None
    empty = Simulation(sample_gesture(rng, actor, kind="none"))
    assert empty.truth()["phase"] == "none" and empty.truth()["fingertip_px"] is None


@pytest.mark.parametrize("theta", [-3.0, -2.9, -0.25, -0.14])
def test_a_finger_tipped_towards_the_camera_at_a_shallow_angle_still_has_a_target_in_view(theta):
    scn = load_scenario("congruent", target="direction", pointed_angle_rad=theta, toward_camera_rad=0.7)
    sim = Simulation(scn, width=160, height=120)
    assert sim.rest_camera.project(sim.layout.target) is not None
    while sim.sim_time_s < 0.6:
        sim.advance(1 / 30)
    got = sim.truth()["pointed_angle_rad"]
    assert got is not None and abs(math.degrees(math.remainder(got - theta, 2 * math.pi))) < 3.0


@pytest.mark.parametrize(("distractor", "body"), [("sway", "torso"), ("idle_hand", "idle_hand")])
def test_distractor_motion_moves_something_else_while_the_hand_holds(distractor, body):
    sim = Simulation(load_scenario("congruent", distractor=distractor, distractor_amp_m=0.05, distractor_hz=1.0))
    seen = []
    for t in (0.75, 1.0):
        while sim.sim_time_s < t - 1e-9:
            sim.advance(1 / 30)
        assert sim.truth()["phase"] == "hold"
        seen.append((sim.data.xpos[sim.model.body(body).id].copy(), sim.fingertip().copy()))
    assert np.linalg.norm(seen[0][0] - seen[1][0]) > 0.02
    assert np.allclose(seen[0][1], seen[1][1])


def test_hand_shapes_change_the_hand_but_the_label_stays_the_target():
    tips = {}
    for shape in ("index", "whole", "bent"):
        sim = Simulation(load_scenario("incongruent", hand_shape=shape), width=160, height=120)
        while sim.sim_time_s < 0.6:
            sim.advance(1 / 30)
        tips[shape] = sim.fingertip()
        assert sim.truth()["pointed_angle_rad"] is not None
    assert np.allclose(tips["index"], tips["whole"])
    assert 0.005 < np.linalg.norm(tips["index"] - tips["bent"]) < 0.03


def test_a_bent_hand_is_aimed_so_its_curled_tip_points_at_the_drawn_angle():
    """The curled tip sits off the knuckle's line; the line from the tip to the target is still the label."""
    import dataclasses

    rng = np.random.default_rng(5)
    errors, offsets = [], []
    for i in range(12):
        scn = dataclasses.replace(sample_gesture(rng, sample_actor(rng, f"actor{i % 3}")), hand_shape="bent")
        sim, _, err_deg = _at_hold(scn)
        errors.append(err_deg)
        hold = sim.layout.hold
        offsets.append(np.linalg.norm(np.cross(sim.fingertip() - hold.knuckle, hold.direction)))
    assert max(errors) < 0.5
    assert min(offsets) > 0.01  # the tip really is curled off the finger's line
