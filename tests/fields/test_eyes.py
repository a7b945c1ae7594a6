"""The rules by which the eye-centred fields follow the eyes (eyes.py), one test per rule, on the real model."""

import math

import numpy as np
import pytest

from deixis_fields.driver import FrameDriver
from deixis_fields.eyes import EyeRules
from deixis_fields.protocol import ProtocolSpec
from deixis_fields.spec import ModelSpec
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


def driver(seed=0, **rules):
    return FrameDriver(ModelSpec.load("paper"), ProtocolSpec.load("paper"), seed=seed, eyes=EyeRules(**rules))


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
    h = d.trial.engine.h[d.trial.engine.slices["p"]][0]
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
    """The robot is 1.5 s ahead: its eye states already say the command was taken and when the eyes settled."""
    d = driver(seed=1, max_flight_s=0.5)
    seq, angle = first_saccade(d)
    took, lag = seq + 40, 45  # the robot took the command 40 frames (1.3 s) after the frame that decided it
    for n in range(seq + 1, seq + 1 + lag + 3):  # the robot's eye states arrive well ahead of the frames
        d.offer(eye(n, settled=n >= took + 3, fixation=angle if n >= took else None))
    landed = [n for n in range(seq + 1, took + 6) if frame(d, n, 80.0 if n < took + 3 else 3.0).landed]
    assert landed == [took + 3] and d.flight.timeouts == 0
