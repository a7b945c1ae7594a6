"""The experiment's bookkeeping: trials filed by stamp.trial, every saccade scored, the stated tolerances."""

from __future__ import annotations

import math

from deixis_experiment import scoring
from deixis_experiment.observer import Observer
from deixis_experiment.stats import describe
from deixis_proto import EyeState, SaccadeCommand, SceneTruth, Stamp

BALL = -2 * math.pi / 3


def truth(seq: int, phase: str, pointed: float | None, trial: int = 0, err: float = 1.0) -> SceneTruth:
    return SceneTruth(stamp=Stamp(seq, seq / 30, trial), scenario="x", ball_angle_rad=BALL, ball_px=(100.0, 180.0),
                      pointed_angle_rad=pointed, phase=phase, gaze_to_ball_deg=err)


def gaze(seq: int, fixation: float | None, settled: bool = True, trial: int = 0) -> EyeState:
    return EyeState(stamp=Stamp(seq, seq / 30, trial), pan_rad=0.0, tilt_rad=0.0, gaze_dir=(1.0, 0.0, 0.0),
                    fixation_angle_rad=fixation, settled=settled)


def saccade(seq: int, angle: float, onset: int, trial: int = 0) -> SaccadeCommand:
    return SaccadeCommand(stamp=Stamp(seq, seq / 30, trial), angle_rad=angle, onset_step=onset)


def test_trials_are_filed_by_stamp_trial_and_the_winner_uses_the_hold_angle():
    obs = Observer()
    for seq in range(6):  # trial 0: transport frames read -2.14 rad (near the ball), hold is at -pi/6
        obs.add(truth(seq, "transport" if seq < 3 else "hold", -2.14 if seq < 3 else -math.pi / 6))
        obs.add(gaze(seq, None if seq < 5 else -0.55))
    obs.add(saccade(4, -0.55, 140))
    for seq in (1, 2, 3):  # trial 1's frame 0 never arrived: still its own trial
        obs.add(truth(seq, "none", None, trial=1))
    obs.add(truth(6, "hold", -math.pi / 6))  # a late frame of trial 0 after trial 1 began stays in trial 0
    t0, t1 = obs.snapshot()
    s = t0.summary()
    assert (s["frames"], s["onset_step"], s["winner"]) == (7, 140, "pointed place")
    assert s["pointed_angle_rad"] == -math.pi / 6 and s["landing_error_deg"] == 1.0
    assert t1.summary()["onset_step"] is None and t1.frames == 3
    assert obs.seen()["SceneTruth"] == {0: 7, 1: 3}


def test_every_saccade_is_listed_with_where_it_landed():
    obs = Observer()
    errs = [15, 15, 15, 9, 2, 2, 2, 2, 12, 20, 20, 20]  # on the ball (<= 5 deg) at 4..7, then off
    for seq, err in enumerate(errs):
        obs.add(truth(seq, "hold", BALL, err=err))
        fixation = None if seq < 3 else (BALL if seq < 8 else -0.3)
        obs.add(gaze(seq, fixation, settled=seq not in (3, 8)))
    obs.add(saccade(2, BALL + 0.05, 300))
    obs.add(saccade(7, -0.3, 700))
    obs.add(saccade(10, -0.2, 1000))  # the eyes never move for this one: no landing
    (t,) = obs.snapshot()
    rows = t.summary()["saccade_list"]
    assert [r["onset_step"] for r in rows] == [300, 700, 1000]
    assert [r["landed_seq"] for r in rows] == [4, 9, None]
    assert [r["landing_error_deg"] for r in rows] == [2, 20, None]
    assert [r["winner"] for r in rows] == ["ball", "elsewhere", "elsewhere"]
    assert scoring.first_fixation(t) == 4
    assert scoring.on_ball_share(t) == 4 / 8 and scoring.final_error_deg(t) == 20


def test_a_saccade_the_robot_answers_late_lands_after_the_eyes_moved():
    """Real time: frames after the command's may still show the old, settled pose; they are not the landing."""
    obs = Observer()
    for seq in range(8):
        obs.add(truth(seq, "hold", BALL, err=15 if seq < 5 else 1))
        obs.add(gaze(seq, None if seq < 4 else BALL, settled=seq != 4))
    obs.add(saccade(1, BALL, 300))
    (t,) = obs.snapshot()
    assert t.summary()["saccade_list"][0]["landed_seq"] == 5


def test_winner_rule_has_a_stated_tolerance():
    tol = scoring.WINNER_TOL_RAD
    assert scoring.winner(BALL + 0.9 * tol, BALL, -math.pi / 6) == "ball"
    assert scoring.winner(-math.pi / 6 - 0.9 * tol, BALL, -math.pi / 6) == "pointed place"
    assert scoring.winner(-1.3, BALL, -math.pi / 6) == "elsewhere"
    assert scoring.winner(BALL, BALL, BALL + math.radians(5)) == "ball"  # pointing at the ball: one place
    assert scoring.winner(BALL + 2 * tol, BALL, BALL + math.radians(5)) == "elsewhere"
    assert scoring.winner(BALL, None, None) is None
    assert "20 deg" in scoring.RULES["winner"] and "5 deg" in scoring.RULES["on_ball"]


def test_second_hold_to_saccade():
    obs = Observer()
    phases = ["rest", "transport", "hold", "hold", "transport", "hold", "hold", "hold"]
    for seq, phase in enumerate(phases):
        obs.add(truth(seq, phase, BALL))
    obs.add(saccade(3, BALL, 300))
    obs.add(saccade(7, -0.5, 900))
    (t,) = obs.snapshot()
    assert math.isclose(scoring.second_hold_to_saccade_s(t), 2 / 30)


def test_describe_has_a_reproducible_ci():
    d = describe([300, 400, 500, 600, 700, 800])
    assert d["median"] == 550 and d["n"] == 6 and d["ci95"] == [300, 800]  # n = 6: the extremes, P = 0.969
    assert describe([300, 400, 500, 600, 700, 800]) == d and describe([])["median"] is None
    assert describe([300, 400, 500, 600, 700])["ci95"] is None  # no order statistics cover 95 % below n = 6


def test_second_hold_from_the_scenario_timing():
    obs = Observer()
    for seq in range(10):
        obs.add(truth(seq, "hold", BALL))  # one long hold: the switch is not in the phase
    obs.add(saccade(2, BALL, 300))
    obs.add(saccade(8, -0.5, 900))
    (t,) = obs.snapshot()
    assert math.isclose(scoring.second_hold_to_saccade_s(t, hold2_s=6 / 30), 2 / 30)
    assert scoring.second_hold_to_saccade_s(t) is None and scoring.second_hold_to_saccade_s(t, 9 / 30) is None


def test_a_burst_of_commands_before_one_movement_lands_once():
    """Real time: the fields service may send commands stamped while the eyes already move; the movement belongs
    to the first, the others got none."""
    obs = Observer()
    for seq in range(16):
        obs.add(truth(seq, "hold", BALL, err=15 if seq < 13 else 0.5))
        obs.add(gaze(seq, None if seq < 11 else BALL, settled=seq not in (11, 12)))
    for seq in (10, 11, 12):
        obs.add(saccade(seq, BALL, 300 + seq))
    (t,) = obs.snapshot()
    assert [r["landed_seq"] for r in t.summary()["saccade_list"]] == [13, None, None]
    assert scoring.movements(t) == [(11, 13)]
