"""`deixis bench live`: its figures from observed messages, and (slow tier) a short real run in processes."""

from __future__ import annotations

import math

import pytest

from deixis_experiment.observer import Observer
from deixis_lab.benches.live import bench, figures
from deixis_proto import EdgeFeatures, EyeState, SaccadeCommand, SceneTruth, Stamp, StepAck

BALL = -2 * math.pi / 3


def _frame(obs: Observer, trial: int, seq: int, err: float, fixation: float | None, settled: bool = True,
           features: bool = True) -> None:
    stamp = Stamp(seq, seq / 30, trial)
    obs.add(SceneTruth(stamp=stamp, scenario="congruent", ball_angle_rad=BALL, ball_px=(1.0, 1.0),
                       pointed_angle_rad=BALL, phase="hold", gaze_to_ball_deg=err))
    obs.add(EyeState(stamp=stamp, pan_rad=0.0, tilt_rad=0.0, gaze_dir=(1.0, 0.0, 0.0),
                     fixation_angle_rad=fixation, settled=settled))
    obs.add(StepAck(stamp=stamp, service="fields", model_step=33 * seq))
    if features:
        obs.add(EdgeFeatures(stamp=stamp, values=[0.0] * 196))


def test_figures_leave_out_the_cut_off_trial_and_compare_the_stages():
    obs = Observer()
    for trial in range(3):
        for seq in range(10):  # reaches the ball at frame 3, stays (trial 1: leaves it at frame 8)
            off = trial == 1 and seq >= 8
            _frame(obs, trial, seq, 20.0 if seq < 3 or off else 1.0, None if seq < 2 else BALL,
                   settled=seq != 2, features=trial != 1)
        obs.add(SaccadeCommand(stamp=Stamp(1, 1 / 30, trial), angle_rad=BALL, onset_step=300))
    out = figures(obs, {"scenario": "congruent"})
    assert out["trials"] == 2 and out["trials_left_out"] == 1
    assert out["saccades_per_trial"]["median"] == 1 and out["trials_reaching_the_ball"] == 2
    assert out["on_ball_share_per_trial"]["min"] == pytest.approx(5 / 7)
    assert out["on_ball_frames_after_first_fixation"] == [12, 14] and not out["on_ball_goal_met"]
    assert out["final_gaze_error_deg"]["max"] == 20.0
    assert out["trials_seen_by_stage"]["features"] == 1 and out["trials_seen_by_stage"]["robot_sim"] == 2
    assert not out["stages_agree"] and out["trials_seen_by_stage"]["perception"] == 0


@pytest.mark.slow
def test_a_short_live_run_in_processes(tmp_path):
    out = bench(["--seconds", "8", "--phases", "scenario,two_objects", "--logs", str(tmp_path)])
    phase = out["phases"]["scenario"]
    assert phase["run"] and phase["trials"] >= 2, phase
    assert phase["stages_agree"], phase["trials_seen_by_stage"]
    assert phase["trials_reaching_the_ball"] >= 1
    assert "two_objects" in out["phases"]


def test_two_objects_share_on_the_pointed_object():
    from deixis_experiment import scoring
    from deixis_experiment.observer import TrialRecord

    t = TrialRecord(0)
    errs = [None, 30, 3, 2, 40, 35, 4, 1]  # on the first object, the hand turns (frame 4), the eyes follow (6)
    for seq, err in enumerate(errs):
        t.truths[seq] = SceneTruth(stamp=Stamp(seq, seq / 30), scenario="two_objects", ball_angle_rad=BALL,
                                   ball_px=(1.0, 1.0), pointed_angle_rad=BALL, phase="hold",
                                   pointed_object=None if err is None else "ball", gaze_to_pointed_deg=err)
    assert scoring.on_pointed_frames(t) == (4, 6) and scoring.on_pointed_share(t) == 4 / 6


def test_an_unknown_phase_is_refused_with_the_known_ones(capsys):
    from deixis_lab.benches.live import parse

    with pytest.raises(SystemExit) as e:
        parse(["--phases", "scenario,congruent"])
    assert e.value.code == 2 and "no phase 'congruent'" in capsys.readouterr().err
    assert parse(["--phases", "two_objects"]).phases == "two_objects"
