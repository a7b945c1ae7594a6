"""The service's integration rules without a bus: holding, timeouts, trials by id, bad stamps."""

import math
import time

import numpy as np

from deixis_fields.service.driver import FrameDriver, FrameRules
from deixis_fields.spec import ModelSpec, ProtocolSpec
from deixis_fields.trial import TrialSetup
from deixis_proto import DetectedObject, EyeState, Objects, PointingEstimate, Stamp

BALL = -2 * math.pi / 3


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def msgs(seq, t=None, gesture=False, trial=0, run=0):
    stamp = Stamp(seq=seq, sim_time_s=seq / 30 if t is None else t, trial=trial, run=run)
    return (Objects(stamp=stamp, objects=[DetectedObject("cup", 0.0, (0, 0), 5.0),
                                           DetectedObject("ball", BALL, (0, 0), 9.0)]),
            PointingEstimate(stamp=stamp, gesture=gesture, edge_angle_rad=-0.5 if gesture else None))


def driver(seed=0, clock=time.monotonic, **rules):
    setup = TrialSetup(ModelSpec.load("paper"), ProtocolSpec.load("paper"), seed, first_saccade=False)
    return FrameDriver(setup, FrameRules(**rules), clock=clock)


def test_inputs_act_on_the_steps_after_their_frame_and_are_held():
    d = driver(object_name="ball")
    for m in msgs(0):
        d.offer(m)
    (p,) = d.ready()
    out = d.process(p)
    assert out.model_step == 0 and d.trial.inputs()["object"][0] == BALL  # the ball, not the first object
    obj, point = msgs(1, gesture=True)
    d.offer(point)
    assert d.ready() == []  # waits for the objects of frame 1
    d.offer(obj)
    out = d.process(d.ready()[0])
    assert out.model_step == 33 and d.trial.inputs()["edge"] == (-0.5, 1.0) and d.trial.inputs()["flow"] is None


def test_a_missing_input_times_out_with_the_held_value():
    clock = Clock()
    d = driver(clock=clock, input_timeout_s=0.2)
    for m in msgs(0, gesture=True):
        d.offer(m)
    d.process(d.ready()[0])
    d.offer(msgs(1)[0])  # objects only; the gesture stage is silent
    assert d.ready() == []
    clock.now = 0.25
    out = d.process(d.ready()[0])
    assert out.timed_out and d.trial.inputs()["edge"] == (-0.5, 1.0)  # held from frame 0


def eyes(seq, ahead=(160.0, 120.0)):
    return EyeState(stamp=Stamp(seq=seq, sim_time_s=seq / 30), pan_rad=0.0, tilt_rad=0.0, gaze_dir=(1.0, 0.0, 0.0),
                    ahead_px=ahead)


def test_once_the_eyes_are_heard_a_frame_waits_for_its_own_eye_state_unless_a_later_one_came():
    d = driver()
    for m in msgs(0):
        d.offer(m)
    assert len(d.ready()) == 1  # no eye state heard yet: objects and pointing complete a frame
    d.offer(eyes(0))
    for m in msgs(1):
        d.offer(m)
    assert d.ready() == []  # frame 1's eye state (where the eyes are, whether they landed) has not come
    d.offer(eyes(1, ahead=(150.0, 120.0)))
    (p,) = d.ready()
    d.process(p)
    assert d.ahead_px == (150.0, 120.0)  # taken with its own eye state, whichever callback ran first
    for m in msgs(2):
        d.offer(m)
    d.offer(eyes(3))  # frame 2's eye state was lost (newest-only): a later one says it is not coming
    assert [q.stamp.seq for q in d.ready()] == [2]


def test_a_new_trial_id_resets_and_an_old_trial_is_dropped_and_counted_not_seq_going_back():
    d = driver(seed=4)
    for seq in range(3):
        for m in msgs(seq):
            d.offer(m)
        d.process(d.ready()[0])
    d.offer(msgs(2)[1])  # late duplicate of a processed frame
    assert d.dropped == 1 and d.ready() == []
    for m in msgs(5, trial=1):  # trial 1 whose frames 0..4 were missed: still a new trial
        d.offer(m)
    out = d.process(d.ready()[0])
    assert out.new_trial and out.trial == 1 and out.model_step == round(5 / 30 * 1000)
    assert d.trial.engine.trial_ids[0] == 1 and d.trial.seed == 4
    for m in msgs(3):  # trial 0 again: stale, counted, never processed
        d.offer(m)
    assert d.stale_trial == 2 and d.ready() == []
    for m in msgs(6, trial=1):
        d.offer(m)
    out = d.process(d.ready()[0])
    assert not out.new_trial and out.trial == 1


def test_pending_frames_run_in_trial_then_seq_order_and_a_newer_complete_frame_sheds_the_older():
    d = driver()
    for m in (*msgs(0, trial=1), *msgs(7)):
        d.offer(m)
    (newest,) = d.ready()
    assert newest.stamp.key == (1, 0) and d.shed == 1  # trial 0's last frame is of a view gone by


def test_a_backlog_is_shed_not_waited_out():
    """Real time under load: frames 0-4 lost their pointing (the gesture stage answers the newest only) and
    frame 5 is complete: frame 5 is taken at once, not after five input timeouts."""
    now = [0.0]
    d = driver(clock=lambda: now[0])
    for seq in range(5):
        d.offer(msgs(seq)[0])  # objects only
    assert d.ready() == []  # nothing complete, none timed out yet
    for m in msgs(5):
        d.offer(m)
    (p,) = d.ready()
    assert p.stamp.seq == 5 and d.shed == 5 and d.pending == {}
    out = d.process(p)
    assert out.model_step == d.trial.engine.steps_in(p.stamp.sim_time_s)  # model time ran through the shed ones


def test_timed_out_frames_still_run_in_order_when_none_is_complete():
    now = [0.0]
    d = driver(clock=lambda: now[0])
    for seq in range(3):
        d.offer(msgs(seq)[0])
    now[0] = 10.0
    assert [p.stamp.seq for p in d.ready()] == [0, 1, 2] and d.shed == 0


def test_a_jump_in_sim_time_is_bounded():
    d = driver(max_gap_steps=100)
    for m in msgs(0):
        d.offer(m)
    d.process(d.ready()[0])
    for m in msgs(1, t=1e6):
        d.offer(m)
    out = d.process(d.ready()[0])
    assert out.model_step == 10**9 and d.skipped_steps == 10**9 - 100


def test_a_parameter_set_is_finite_in_range_and_atomic():
    import pytest

    from deixis_fields.spec import SpecError

    d = driver()
    before = d.params()
    for bad in ({"c_pa": float("nan")}, {"c_pa": float("inf")}, {"tau": 0.0}, {"c_pa": 3.0, "tau_p": 0.5}):
        with pytest.raises(SpecError):
            d.set_params(bad)
        assert d.params() == before  # a refused set changes nothing, not even its valid part
    for m in msgs(0):
        d.offer(m)
    d.process(d.ready()[0])
    for m in msgs(30):
        d.offer(m)
    out = d.process(d.ready()[0])
    assert out.model_step == 1000 and all(np.isfinite(v).all() for v in d.trial.activations().values())


def test_a_restarted_source_starts_afresh_even_with_the_same_trial_number():
    d = driver(seed=2)
    for seq in range(6):
        for m in msgs(seq, trial=0, run=7):
            d.offer(m)
        d.process(d.ready()[0])
    assert d.trial.step == 167
    for m in msgs(0, trial=0, run=9):  # robot_sim restarted: trial 0 again, not a late message of trial 0
        d.offer(m)
    out = d.process(d.ready()[0])
    assert out.new_trial and out.model_step == 0 and d.source_runs.restarts == 1 and d.stale_trial == 0
    for m in msgs(3, trial=0, run=7):  # a straggler of the old run: dropped, counted
        d.offer(m)
    assert d.ready() == [] and d.source_runs.restarts == 1 and d.stale_trial == 2


def test_a_record_keeps_the_age_it_was_made_at(tmp_path):
    """A live record of the paper model at 7 months names its variant, so it replays at 7 months."""
    import json

    path = tmp_path / "trial{trial}.json"
    d = FrameDriver(TrialSetup(ModelSpec.load("paper", variant="7"), ProtocolSpec.load("paper"), first_saccade=False),
                    FrameRules(record_path=str(path)))
    for seq in range(3):
        for m in msgs(seq):
            d.offer(m)
        for p in d.ready():
            d.process(p)
    assert json.loads((tmp_path / "trial0.json").read_text())["variant"] == "7"
