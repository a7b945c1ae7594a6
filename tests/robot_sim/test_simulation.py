"""The pure core: the scene compiles and steps cleanly, renders deterministically, and its geometry is true.

These tests render real MuJoCo frames (MUJOCO_GL=egl) and check the ground truth against the pixels.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from deixis_proto import EyeState, SceneTruth, Stamp
from deixis_robot_sim.camera import angle_between_deg, image_angle
from deixis_robot_sim.dressing import load_model
from deixis_robot_sim.scenario import load_scenario
from deixis_robot_sim.simulation import Simulation

FPS = 30.0


def run_to(sim: Simulation, t_s: float) -> None:
    while sim.sim_time_s < t_s - 1e-9:
        sim.advance(1.0 / FPS)


def blue_centroid(img: np.ndarray) -> tuple[float, float] | None:
    r, g, b = (img[..., i].astype(int) for i in range(3))
    mask = (b > 120) & (b > r + 60) & (b > g + 40)
    if mask.sum() < 20:
        return None
    ys, xs = np.nonzero(mask)
    return float(xs.mean()), float(ys.mean())


def test_scene_compiles_and_a_trial_steps_without_mujoco_warnings():
    import mujoco

    said: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(said.append)
    try:
        model = load_model()
        assert model.nu == 3 and model.ncam >= 1
        sim = Simulation("incongruent")
        run_to(sim, 0.6)
        assert sim.command_saccade(-2 * math.pi / 3).accepted
        run_to(sim, 2.0)
        sim.render()
        sim.close()
    finally:
        mujoco.set_mju_user_warning(previous)
    assert said == []
    counts = [w.number for w in sim.data.warning]
    assert sum(counts) == 0, counts
    assert np.all(np.isfinite(sim.data.qpos)) and np.all(np.isfinite(sim.data.qvel))


def test_rendering_is_deterministic_for_a_seed_and_noise_follows_the_seed():
    scn = Simulation("congruent").scenario.replace(camera_noise_sigma=2.0, **{"background.clutter": 2})
    frames = []
    for seed in (5, 5, 6):
        sim = Simulation(scn, seed=seed)
        out = []
        for t in (0.0, 0.3, 0.7):
            run_to(sim, t)
            out.append(sim.render())
        sim.close()
        frames.append(out)
    for a, b in zip(frames[0], frames[1], strict=True):
        assert a.shape == (240, 320, 3) and a.dtype == np.uint8
        assert np.array_equal(a, b)
    assert not np.array_equal(frames[0][0], frames[2][0])


def test_the_rendered_ball_is_where_the_truth_says_and_in_the_lower_half_from_frame_0():
    for name in ("object", "congruent", "incongruent"):
        sim = Simulation(name)
        img = sim.render()
        truth = sim.truth()
        seen = blue_centroid(img)
        assert seen is not None, f"{name}: no ball in frame 0"
        assert abs(seen[0] - truth["ball_px"][0]) < 1.5 and abs(seen[1] - truth["ball_px"][1]) < 1.5
        assert truth["ball_angle_rad"] == pytest.approx(-2 * math.pi / 3, abs=1e-6)
        assert seen[1] > 120, "the ball must lie in the lower half of the image"
        SceneTruth(stamp=Stamp(0, 0.0), **truth)
        EyeState(stamp=Stamp(0, 0.0), **sim.eye_state())


def test_gesture_timeline_rest_transport_hold_and_the_hand_ends_in_the_fovea():
    sim = Simulation(load_scenario("congruent", onset_s=0.1, transport_s=0.4))
    c = np.array(sim.camera().centre_px)
    assert sim.truth()["phase"] == "rest"
    rest_tip = np.array(sim.truth()["fingertip_px"])
    assert sim.truth()["pointed_angle_rad"] is None
    run_to(sim, 0.3)
    assert sim.truth()["phase"] == "transport"
    run_to(sim, 0.6)
    truth = sim.truth()
    assert truth["phase"] == "hold"
    tip = np.array(truth["fingertip_px"])
    assert np.all(np.abs(tip - c) < 84), f"fingertip {tip} must be inside the central 168x168 fovea"
    moved = tip - rest_tip
    assert np.linalg.norm(moved) > 60, "the hand starts retracted, well back from its hold place"
    along = math.degrees(abs(math.remainder(image_angle(tuple(rest_tip), tuple(tip)) - truth["pointed_angle_rad"],
                                            2 * math.pi)))
    assert along < 10, f"the reach runs along the pointing line: {along:.1f} deg off it"
    assert Simulation("object").truth()["phase"] == "none"


@pytest.mark.parametrize("name", ["congruent", "incongruent"])
def test_the_paper_scenarios_reach_from_the_first_frame_and_hold_from_0_3_s(name):
    sim = Simulation(name)
    start = np.array(sim.truth()["fingertip_px"])
    run_to(sim, 0.15)
    assert sim.truth()["phase"] == "transport"
    assert np.linalg.norm(np.array(sim.truth()["fingertip_px"]) - start) > 10, "the hand moves in the first frames"
    run_to(sim, 0.35)
    assert sim.truth()["phase"] == "hold"


@pytest.mark.parametrize("name", ["congruent", "incongruent"])
def test_at_hold_the_finger_points_at_its_target_within_3_degrees(name):
    sim = Simulation(name)
    run_to(sim, 1.0)
    hand = sim.model.body("point_hand").id
    finger_axis = sim.data.xmat[hand].reshape(3, 3)[:, 0]
    g = sim.model.geom("point_index").id
    capsule_axis = sim.data.geom_xmat[g].reshape(3, 3)[:, 2]
    to_target = sim.layout.target - sim.fingertip()
    assert angle_between_deg(finger_axis, to_target) < 3.0
    assert min(angle_between_deg(capsule_axis, to_target), angle_between_deg(-capsule_axis, to_target)) < 3.0
    want = sim.scenario.aims_at
    got = sim.truth()["pointed_angle_rad"]
    assert abs(math.degrees(math.remainder(got - want, 2 * math.pi))) < 3.0
    if name == "incongruent":
        assert want == pytest.approx(-math.pi / 6)


@pytest.mark.parametrize("name", ["object", "congruent", "incongruent"])
def test_a_saccade_at_the_balls_angle_fixates_the_ball_within_5_degrees(name):
    sim = Simulation(name)
    run_to(sim, 0.6)
    before = sim.truth()["gaze_to_ball_deg"]
    result = sim.command_saccade(sim.truth()["ball_angle_rad"])
    assert result.accepted and not result.clipped
    run_to(sim, 1.0)
    eyes = sim.eye_state()
    assert eyes["settled"] and eyes["fixation_angle_rad"] == pytest.approx(result.angle_rad)
    assert before > 10.0
    assert sim.truth()["gaze_to_ball_deg"] < 5.0
    seen = blue_centroid(sim.render())
    c = sim.camera().centre_px
    assert seen is not None and math.hypot(seen[0] - c[0], seen[1] - c[1]) < 10.0


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), 0.0, -math.pi, 0.4, -4.0, "left", None])
def test_bad_saccade_commands_are_rejected_before_any_actuator_moves(bad):
    sim = Simulation("object")
    sim.advance(0.1)
    ctrl = sim.data.ctrl.copy()
    result = sim.command_saccade(bad)
    assert not result.accepted and result.reason in ("nan", "out_of_range")
    assert np.array_equal(sim.data.ctrl, ctrl)
    assert sim.motor.counts[result.reason] == 1 and sim.motor.counts["accepted"] == 0


def test_too_frequent_saccades_are_rejected_and_counted():
    sim = Simulation("object")
    assert sim.command_saccade(-1.0).accepted
    sim.advance(0.1)
    ctrl = sim.data.ctrl.copy()
    again = sim.command_saccade(-2.0)
    assert not again.accepted and again.reason == "too_frequent"
    assert np.array_equal(sim.data.ctrl, ctrl)
    sim.advance(0.15)
    assert sim.command_saccade(-2.0).accepted
    assert sim.motor.counts == {"accepted": 2, "nan": 0, "out_of_range": 0, "too_frequent": 1}


def test_bad_arguments_get_clear_errors():
    with pytest.raises(ValueError, match="width x height"):
        Simulation("object", width=5000)
    with pytest.raises(ValueError, match="neither a built-in"):
        Simulation("no-such-scenario")
    sim = Simulation("object")
    for dt in (0.0, -1.0, float("nan"), 100.0):
        with pytest.raises(ValueError, match="dt_s"):
            sim.advance(dt)


def test_render_from_a_second_thread_is_refused_clearly():
    sim = Simulation("object", width=64, height=48)
    sim.render()
    errors: list[BaseException] = []

    def other() -> None:
        try:
            sim.render()
        except RuntimeError as e:
            errors.append(e)

    t = threading.Thread(target=other)
    t.start()
    t.join(10)
    assert errors and "thread" in str(errors[0])


def test_a_simulation_made_in_one_thread_renders_in_another():
    sim = Simulation("object", width=64, height=48)
    out: list[np.ndarray] = []
    def work() -> None:
        out.append(sim.render())
        sim.close()  # the GL context must also be freed in its own thread

    t = threading.Thread(target=work)
    t.start()
    t.join(10)
    assert out and out[0].shape == (48, 64, 3)


def test_labels_and_eye_jitter_are_seeded():
    scn = Simulation("congruent").scenario.replace(camera_jitter_rad=math.radians(0.3))
    runs = []
    for seed in (1, 1, 2):
        sim = Simulation(scn, seed=seed)
        pans = []
        for _ in range(6):
            sim.advance(1 / FPS)
            pans.append(sim.eye_state()["pan_rad"])
        runs.append(pans)
        labels = sim.labels()
    assert runs[0] == runs[1] and runs[0] != runs[2] and max(map(abs, runs[0])) > 1e-4
    assert labels["actor_id"] == "paper" and labels["target_px"] is not None
    assert np.allclose(labels["fingertip_world"], sim.fingertip())


def test_load_reuses_the_model_without_leaking_one_scenario_into_the_next():
    from deixis_gesture_lab.randomize import sample_actor, sample_gesture

    rng = np.random.default_rng(4)
    scns = [sample_gesture(rng, sample_actor(rng, f"a{i}"), family=f) for i, f in enumerate(("checker", "noise"))]
    scns.append(Simulation("object").scenario)
    reused = Simulation(scns[0], width=96, height=72)
    for scn in scns:
        reused.load(scn)
        fresh = Simulation(scn, width=96, height=72)
        for sim in (reused, fresh):
            run_to(sim, 0.5)
        assert np.array_equal(reused.render(), fresh.render()), scn.name
        assert reused.truth() == fresh.truth()
        fresh.close()


def test_a_frame_depends_on_its_time_not_on_how_the_trial_was_stepped():
    scn = Simulation("congruent").scenario.replace(camera_noise_sigma=2.0)
    a, b = Simulation(scn, width=96, height=72), Simulation(scn, width=96, height=72)
    for _ in range(9):
        a.advance(1 / FPS)
    b.advance(4 / FPS)
    b.advance(5 / FPS)
    assert a.sim_time_s == pytest.approx(b.sim_time_s)
    assert np.array_equal(a.render(), b.render())


def test_one_scenario_is_the_same_scene_at_any_resolution():
    small, large = Simulation("incongruent", 320, 240), Simulation("incongruent", 640, 480)
    for sim in (small, large):
        run_to(sim, 0.6)
    ts, tl = small.truth(), large.truth()
    assert tl["ball_angle_rad"] == pytest.approx(ts["ball_angle_rad"], abs=1e-9)
    assert tl["pointed_angle_rad"] == pytest.approx(ts["pointed_angle_rad"], abs=1e-6)
    for key in ("ball_px", "fingertip_px"):
        off_s = np.subtract(ts[key], small.camera().centre_px)
        off_l = np.subtract(tl[key], large.camera().centre_px)
        assert np.allclose(off_l, 2 * off_s, atol=1e-6)
    assert large.command_saccade(tl["ball_angle_rad"]).accepted
    run_to(large, 1.0)
    assert large.truth()["gaze_to_ball_deg"] < 5.0


def test_a_simulation_dropped_unclosed_in_another_thread_leaves_no_traceback(monkeypatch):
    """Its GL context belongs to the thread that rendered: the garbage collector may drop the Simulation in
    any thread, and freeing the context there was EGL_BAD_ACCESS ("exception ignored in Renderer.__del__")."""
    import gc
    import sys

    seen: list = []
    monkeypatch.setattr(sys, "unraisablehook", seen.append)
    box = [Simulation("object", width=64, height=48)]
    box[0].render()  # the context is made and current in this thread

    def drop() -> None:
        box.clear()  # the last reference goes in this thread
        gc.collect()

    t = threading.Thread(target=drop)
    t.start()
    t.join(10)
    gc.collect()
    assert not box and seen == [], [str(u.exc_value) for u in seen]


@pytest.mark.parametrize("offset_deg", [0.0, 3.0])
def test_a_2d_target_is_where_the_eyes_go_with_no_snap_straight_below_the_gaze_too(offset_deg):
    """proto's `target_deg` (a 2-D model's place): the eyes go there, so a target 3 degrees beside the ball lands
    about 3 degrees off it (a 1-D command that near would have snapped onto the ball)."""
    from deixis_robot_sim.motor import target_pixel

    sim = Simulation("object")
    sim.load(load_scenario("object", ball_angle_rad=-math.pi / 2))  # below the line of sight, 80 px out
    run_to(sim, 0.3)
    cam = sim.camera()
    (cx, cy), f = cam.centre_px, cam.focal_px
    bx, by = cam.project(sim.layout.ball)
    target = (math.degrees(math.atan((bx - cx) / f)) + offset_deg, math.degrees(math.atan((cy - by) / f)))
    assert target[1] < -10.0 and target_pixel(target, (cx, cy), f)[1] == pytest.approx(by)
    result = sim.command_saccade(-math.pi / 2, target_deg=target)
    assert result.accepted and result.aimed_at == "target"
    run_to(sim, 0.8)
    err = sim.truth()["gaze_to_ball_deg"]
    assert err < 1.0 if offset_deg == 0 else 2.0 < err < 4.0, err


def test_a_2d_target_in_the_upper_half_is_taken_and_a_1d_angle_there_is_not():
    sim = Simulation("object")
    sim.advance(0.1)
    assert not sim.command_saccade(0.5).accepted
    assert sim.command_saccade(0.5, target_deg=(5.0, 3.0)).accepted
