"""The rules by which the eye-centred fields follow the eyes (eyes.py), one test per rule, on the real model."""

import math

import numpy as np
import pytest

from deixis_fields.service.driver import FrameDriver, FrameRules
from deixis_fields.service.eyes import EyeRules
from deixis_fields.spec import ModelSpec, ProtocolSpec
from deixis_fields.trial import TrialSetup
from deixis_proto import DetectedObject, EyeState, Objects, PointingEstimate, Stamp

BALL = -2 * math.pi / 3
FPS = 30


def frame(d, seq, ball_px=80.0, angle=BALL, edge=None):
    stamp = Stamp(seq=seq, sim_time_s=seq / FPS)
    objs = [] if ball_px is None else [DetectedObject("ball", angle, (0.0, 0.0), 50.0, distance_px=ball_px)]
    d.offer(Objects(stamp=stamp, objects=objs))
    d.offer(PointingEstimate(stamp=stamp, gesture=edge is not None, edge_angle_rad=edge))
    (p,) = d.ready()
    return d.process(p)


RESIDUAL = -1.29  # the angle of a foveated ball's small leftover offset (what perception reports)


def run(d, frames, landed_px=3.0, edge=None):
    """A closed loop in miniature: the ball at 80 px until the first saccade, then at `landed_px` (foveated)."""
    saccades, out_seq = [], []
    for seq in range(frames):
        after = bool(saccades)
        out = frame(d, seq, landed_px if after else 80.0, RESIDUAL if after else BALL, None if after else edge)
        saccades += [(seq, e) for e in out.saccades]
        out_seq.append(out)
    return saccades, out_seq


def driver(seed=0, frame_rules=None, **rules):
    return FrameDriver(TrialSetup(ModelSpec.load("paper"), ProtocolSpec.load("paper"), seed, first_saccade=False),
                       frame_rules or FrameRules(), eyes=EyeRules(**rules))


def test_inputs_are_off_while_the_eyes_move():
    d = driver(seed=1)
    held, first = [], None
    for seq in range(60):
        out = frame(d, seq, 80.0 if first is None else 3.0)
        if out.saccades:
            first = seq
        if first is not None and seq / FPS < first / FPS + 0.15 - 1e-9:
            held.append(d.trial.inputs())
    assert first is not None and len(held) == math.ceil(0.15 * FPS)
    assert all(all(v is None for v in h.values()) for h in held)
    assert d.trial.inputs()["fixation"] == (0.0, 7.0)  # landed: the foveated ball is taken again


def test_the_perception_and_pointing_fields_are_released_on_landing():
    d = driver(seed=2)
    h = d.trial.engine.model.h[d.trial.engine.slices["p"]][0]
    for seq in range(200):
        out = frame(d, seq, 80.0 if not d.flight.saccades else 3.0, edge=BALL if not d.flight.saccades else None)
        if out.landed:
            act = d.trial.activations()
            assert np.all(act["p"] == h) and np.all(act["ptr"] == h)
            assert seq / FPS >= 0.15
            return
    pytest.fail("no saccade landed in 200 frames")


def test_a_foveated_object_drives_the_fixation_node_not_a_place():
    d = driver()
    frame(d, 0, ball_px=3.0, angle=-0.4)  # a residual offset: its angle is noise
    assert d.trial.inputs()["object"] is None and d.trial.inputs()["fixation"] == (0.0, 7.0)
    frame(d, 1, ball_px=60.0, angle=-0.4)
    assert d.trial.inputs()["object"][0] == -0.4 and d.trial.inputs()["fixation"] is None
    frame(d, 2, ball_px=None)  # a producer that gives no distance: the angle is all there is
    assert d.trial.inputs()["object"] is None and d.trial.inputs()["fixation"] is None


@pytest.mark.parametrize("seed", range(6))
def test_after_landing_on_the_ball_the_model_makes_no_second_saccade(seed):
    """3 s of the loop: one saccade, then the ball at the fovea holds the gaze (nothing drives another)."""
    saccades, _ = run(driver(seed=seed), 3 * FPS, edge=BALL)
    assert len(saccades) == 1 and abs(saccades[0][1].landing - BALL) < 0.2


def test_without_the_rules_the_old_peak_drives_a_saccade_to_where_nothing_is():
    """The rules are what keeps the gaze: off, the self-sustained peaks of the old view saccade again."""
    for seed in range(6):
        saccades, _ = run(driver(seed=seed, settle_s=0.0, fovea_radius_px=0.0, release=()), 3 * FPS, edge=BALL)
        assert len(saccades) > 1, seed


def eye(seq, settled, fixation=None):
    return EyeState(stamp=Stamp(seq=seq, sim_time_s=seq / FPS), pan_rad=0.0, tilt_rad=0.0,
                    gaze_dir=(1.0, 0.0, 0.0), fixation_angle_rad=fixation, settled=settled)


def first_saccade(d, frames=60):
    for seq in range(frames):
        d.offer(eye(seq, True))
        out = frame(d, seq)
        if out.saccades:
            return seq, out.saccades[-1].landing
    pytest.fail("no saccade")


def test_with_the_robots_eye_state_the_eyes_land_when_it_says_so_however_late():
    """Real time lags: the command may reach the eyes long after settle_s; the robot's eye state decides."""
    d = driver(seed=1)
    seq, angle = first_saccade(d)
    late = seq + 12  # 0.4 s later, well past settle_s
    for n in range(seq + 1, late + 3):
        d.offer(eye(n, settled=n >= late, fixation=angle if n >= late - 2 else None))
        out = frame(d, n, 80.0 if n < late else 3.0)
        assert out.landed == (n == late), n
        assert (d.trial.inputs()["object"] is None) and (d.trial.inputs()["fixation"] is None) == (n < late)


def test_a_refused_command_ends_the_wait_after_max_flight_s():
    d = driver(seed=1, max_flight_s=0.3)
    seq, _ = first_saccade(d)
    landed = []
    for n in range(seq + 1, seq + 20):
        d.offer(eye(n, settled=True, fixation=None))  # the eyes never took the command
        if frame(d, n).landed:
            landed.append(n)
    assert landed == [seq + 9] and d.flight.timeouts == 1  # 9 frames = 0.3 s


def test_an_eye_state_alone_never_makes_a_frame_wait():
    d = driver()
    d.offer(eye(0, True))
    assert d.ready() == [] and d.pending == {}


def test_a_pipeline_lagging_behind_the_robot_does_not_time_out_a_command_the_robot_took():
    """The robot is 1.5 s ahead: its eye states already say the command was taken and when the eyes settled.
    (Seed 2: its trial makes no spontaneous saccade in the 1.3 s wait with either noise method; seed 1 does
    with `spectral`, and a new saccade is a new command to wait for, which is not what this rule is about.)"""
    d = driver(seed=2, max_flight_s=0.5)
    seq, angle = first_saccade(d)
    took, lag = seq + 40, 45  # the robot took the command 40 frames (1.3 s) after the frame that decided it
    for n in range(seq + 1, seq + 1 + lag + 3):  # the robot's eye states arrive well ahead of the frames
        d.offer(eye(n, settled=n >= took + 3, fixation=angle if n >= took else None))
    landed = [n for n in range(seq + 1, took + 6) if frame(d, n, 80.0 if n < took + 3 else 3.0).landed]
    assert landed == [took + 3] and d.flight.timeouts == 0


# --- head-centred inputs (proto v3): angles around the head's straight-ahead point, rule 4 --------------------

CENTRE = (159.5, 119.5)
GREEN = -math.pi / 4


def px_at(origin, angle, dist):
    return (origin[0] + dist * math.cos(angle), origin[1] - dist * math.sin(angle))


def scene_frame(d, seq, ahead, objects, edge=None, flow=None, fixation=None):
    """One frame of a two-object scene seen with the head's straight-ahead point at `ahead` (pixels): each
    object (name, head-centred angle, distance from the person in px) placed in the image, perception's fields
    (eye-centred angle and distance) computed from that image, the eye state carrying `ahead`."""
    stamp = Stamp(seq=seq, sim_time_s=seq / FPS)
    seen = []
    for name, angle, dist in objects:
        px = px_at(ahead, angle, dist)
        dx, dy = px[0] - CENTRE[0], CENTRE[1] - px[1]
        seen.append(DetectedObject(name, math.atan2(dy, dx), px, 50.0, distance_px=math.hypot(dx, dy)))
    d.offer(EyeState(stamp=stamp, pan_rad=0.0, tilt_rad=0.0, gaze_dir=(1.0, 0.0, 0.0), ahead_px=ahead,
                     fixation_angle_rad=fixation))
    d.offer(Objects(stamp=stamp, objects=seen))
    d.offer(PointingEstimate(stamp=stamp, gesture=edge is not None or flow is not None, edge_angle_rad=edge,
                             flow_angle_rad=flow))
    (p,) = d.ready()
    return d.process(p)


def test_every_object_is_an_input_at_its_head_centred_angle_wherever_the_eyes_are():
    d = driver()
    objects = [("ball", BALL, 80.0), ("green", GREEN, 80.0)]
    scene_frame(d, 0, CENTRE, objects)  # eyes straight ahead: head-centred = eye-centred
    assert d.trial.inputs()["object"][0] == pytest.approx(BALL) and \
        d.trial.more_objects()[0][0] == pytest.approx(GREEN)
    ahead = px_at(CENTRE, math.pi / 3, 80.0)  # the eyes went to the lower left: the person is up and right
    scene_frame(d, 1, ahead, [("ball", BALL, 80.0), ("green", GREEN, 120.0)])
    # the ball is 80 px from the person, 0 px from the image centre: foveated, so fixation, not a place
    assert d.trial.inputs()["fixation"] == (0.0, 7.0)
    assert d.trial.inputs()["object"][0] == pytest.approx(GREEN) and d.trial.more_objects() == []
    # the green ball's eye-centred angle is far from its head-centred one; the field gets the head-centred one
    eye_angle = d.pending or None
    assert eye_angle is None


def test_pointing_at_the_fixated_object_points_at_the_fovea_and_elsewhere_at_its_place():
    d = driver()
    ahead = px_at(CENTRE, math.pi / 3, 80.0)  # the eyes are on the ball at BALL (head-centred)
    objects = [("ball", BALL, 80.0), ("green", GREEN, 80.0)]
    scene_frame(d, 0, ahead, objects, edge=BALL + 0.2)  # still pointing at the ball (the net's error)
    fovea = (d.trial.engine.x_min + d.trial.engine.x_max) / 2
    assert d.trial.inputs()["edge"][0] == pytest.approx(fovea)
    scene_frame(d, 1, ahead, objects, edge=GREEN + 0.1)  # the hand turned to the green ball
    assert d.trial.inputs()["edge"][0] == pytest.approx(GREEN + 0.1)
    d2 = driver(pointed_fixation_tol_rad=0.0)  # the rule off: the point lands on the ball's place
    scene_frame(d2, 0, ahead, objects, edge=BALL + 0.2)
    assert d2.trial.inputs()["edge"][0] == pytest.approx(BALL + 0.2)


def test_a_hand_moving_to_another_place_withdraws_fixation_a_held_or_pointing_hand_does_not():
    ahead = px_at(CENTRE, math.pi / 3, 80.0)  # the eyes are on the ball at BALL
    objects = [("ball", BALL, 80.0), ("green", GREEN, 80.0)]
    d = driver()
    scene_frame(d, 0, ahead, objects, edge=GREEN)  # a still hand read as pointing elsewhere: no news
    assert d.trial.inputs()["fixation"] == (0.0, 7.0)
    scene_frame(d, 1, ahead, objects, edge=GREEN, flow=GREEN + 0.1)  # the hand moves to the green ball
    assert d.trial.inputs()["fixation"] is None and d.disengaged
    scene_frame(d, 2, ahead, objects, flow=BALL + 0.1)  # moving, but at what the eyes are on
    assert d.trial.inputs()["fixation"] == (0.0, 7.0)
    off = driver(motion_disengages=False)
    scene_frame(off, 0, ahead, objects, edge=GREEN, flow=GREEN)
    assert off.trial.inputs()["fixation"] == (0.0, 7.0)


def second_gesture_saccades(seed: int, events: list | None = None, frame_rules: FrameRules | None = None,
                            **rules) -> list[tuple[float, float]]:
    """The whole loop in miniature with the real model, timed as robot_sim's two_objects and the shipped nets
    read it: edge from 0.2 s, flow while the hand reaches (0.1-0.3 s, 2.3-2.5 s), nothing while it pulls back
    (2.0-2.2 s); the eyes land 0.1 s after a command, the robot's eye state says so and moves `ahead_px`.
    Returns (time, nearer ball) of each saccade (their events appended to `events` when given)."""
    d, ahead, fix, landed_at, saccades = driver(seed, frame_rules, **rules), CENTRE, None, None, []
    for seq in range(120):
        t = seq / FPS
        target = BALL if t < 2.0 else GREEN
        edge = target if (0.2 <= t < 2.0 or t >= 2.35) else None
        flow = target if (0.1 <= t < 0.3 or 2.3 <= t < 2.5) else None
        if landed_at is not None and t >= landed_at:
            ahead = px_at(CENTRE, saccades[-1][1] + math.pi, 80.0)  # on the ball: the person is opposite
            landed_at = None
        out = scene_frame(d, seq, ahead, [("ball", BALL, 80.0), ("green", GREEN, 80.0)], edge, flow,
                          fix if landed_at is None else None)
        for ev in out.saccades:
            if events is not None:
                events.append(ev)
            near = min((BALL, GREEN), key=lambda a: abs(a - ev.landing))
            saccades.append((t, near))
            fix, landed_at = ev.landing, t + 0.1
    return saccades


def test_the_model_follows_a_second_gesture_to_the_other_object():
    """The first saccade goes to the blue ball and the first one after the new gesture to the green ball in most
    seeds (the model's own noise sends an odd saccade early to the other ball now and then)."""
    firsts, follows = 0, 0
    for seed in range(6):
        saccades = second_gesture_saccades(seed)
        early = [near for t, near in saccades if t < 2.0]
        later = [near for t, near in saccades if t >= 2.0]
        firsts += bool(early) and early[0] == BALL
        follows += bool(later) and later[0] == GREEN
    assert firsts >= 5 and follows >= 5, (firsts, follows)


def test_the_moving_hand_frees_the_eyes_sooner_than_the_held_fixation_would():
    """Rule 5's point, on the same seeds: the saccade to the green ball comes sooner after the second reach
    began with the rule than without it (the fixated ball's drive held the eyes, the IOWA overlap effect)."""
    def latency(**rules) -> float:
        times = [next((t for t, near in second_gesture_saccades(seed, **rules) if t >= 2.0 and near == GREEN), 4.0)
                 for seed in range(6)]
        return float(np.mean(times)) - 2.2
    assert latency() < latency(motion_disengages=False)


def test_a_held_point_at_the_fixated_object_lowers_the_gaze_change_drive_and_only_then():
    ahead = px_at(CENTRE, math.pi / 3, 80.0)  # the eyes are on the ball at BALL
    objects = [("ball", BALL, 80.0), ("green", GREEN, 80.0)]
    d = driver()

    def drive_in_engine() -> float:
        (g,) = [s.amplitude for s in d.trial.engine.stimuli if s.input == "gaze_drive"]
        return g
    scene_frame(d, 0, ahead, objects)  # no one points: the protocol's tonic drive
    assert d.trial.gaze_drive is None and drive_in_engine() == 4.0
    scene_frame(d, 1, ahead, objects, edge=BALL + 0.2)  # a held point at the ball the eyes are on
    assert d.trial.gaze_drive == 2.0 and drive_in_engine() == 2.0
    scene_frame(d, 2, ahead, objects, edge=GREEN)  # held at the other ball
    assert d.trial.gaze_drive is None and drive_in_engine() == 4.0
    scene_frame(d, 3, ahead, objects, edge=BALL, flow=GREEN)  # still on the ball, moving away: rule 5 wins
    assert d.disengaged and d.trial.gaze_drive is None
    scene_frame(d, 4, CENTRE, objects, edge=BALL)  # the eyes on the person, not on an object
    assert d.trial.gaze_drive is None
    off = driver(point_engages=False)
    scene_frame(off, 0, ahead, objects, edge=BALL)
    assert off.trial.gaze_drive is None
    with pytest.raises(ValueError, match="joint_gaze_drive"):
        EyeRules(joint_gaze_drive=-1.0)


def test_a_held_point_keeps_the_eyes_off_the_other_object_and_the_next_gesture_is_still_followed():
    """Rule 6's point on the miniature loop: without it the other ball wins a saccade now and then while the
    person still points at the one looked at (4 in 12 seeds when measured); with it none does, and every seed
    still follows the second gesture to the green ball."""
    def count(**rules) -> tuple[int, int]:
        strays = follows = 0
        for seed in range(12):
            saccades = second_gesture_saccades(seed, **rules)
            early = [near for t, near in saccades if t < 2.0]
            later = [near for t, near in saccades if t >= 2.0]
            strays += early[1:].count(GREEN) + later[1:].count(BALL)
            follows += bool(later) and later[0] == GREEN
        return strays, follows
    (with_rule, follows), (without, _) = count(), count(point_engages=False)
    assert with_rule < without and follows >= 11, (with_rule, without, follows)


def test_a_record_with_the_lowered_drive_replays_to_the_same_saccades(tmp_path):
    from deixis_fields.service.record import replay
    path = tmp_path / "trial{trial}.json"
    live: list = []
    second_gesture_saccades(3, live, FrameRules(record_path=str(path)))
    events, _, data = replay(tmp_path / "trial0.json", first_saccade=False)
    assert any("gaze_drive" in seg for seg in data["segments"])
    assert len(live) >= 2 and [(e.onset, e.landing) for e in events if e.offset is None] == \
        [(e.onset, e.landing) for e in live]
