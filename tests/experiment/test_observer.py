"""The experiment's bookkeeping: trials split where seq restarts, the winner judged from the hold pose."""

from __future__ import annotations

import math

from deixis_experiment.observer import Observer, winner
from deixis_experiment.stats import describe
from deixis_proto import EyeState, SaccadeCommand, SceneTruth, Stamp

BALL = -2 * math.pi / 3


def truth(seq: int, phase: str, pointed: float | None) -> SceneTruth:
    return SceneTruth(stamp=Stamp(seq, seq / 30), scenario="x", ball_angle_rad=BALL, ball_px=(100.0, 180.0),
                      pointed_angle_rad=pointed, phase=phase, gaze_to_ball_deg=1.0)


def test_trials_split_at_seq_restart_and_the_winner_uses_the_hold_angle():
    obs = Observer()
    for seq in range(6):  # trial 0: transport frames read -2.14 rad (near the ball), hold is at -pi/6
        obs.add(truth(seq, "transport" if seq < 3 else "hold", -2.14 if seq < 3 else -math.pi / 6))
        obs.add(EyeState(stamp=Stamp(seq, seq / 30), pan_rad=0.0, tilt_rad=0.0, gaze_dir=(1.0, 0.0, 0.0),
                         fixation_angle_rad=None if seq < 5 else BALL, settled=True))
    obs.add(SaccadeCommand(stamp=Stamp(4, 4 / 30), angle_rad=-0.55, onset_step=140, trial=0))
    for seq in range(3):
        obs.add(truth(seq, "none", None))
    t0, t1 = obs.snapshot()
    s = t0.summary()
    assert (s["frames"], s["onset_step"], s["winner"]) == (6, 140, "pointed")
    assert s["pointed_angle_rad"] == -math.pi / 6 and s["landing_error_deg"] == 1.0
    assert t1.summary()["onset_step"] is None and t1.frames == 3


def test_winner_rule():
    assert winner(BALL + 0.05, BALL, -math.pi / 6) == "ball"
    assert winner(-math.pi / 6, BALL, -math.pi / 6) == "pointed"
    assert winner(BALL, BALL, BALL + math.radians(5)) == "ball"  # pointing at the ball: one place
    assert winner(BALL, None, None) is None


def test_describe_has_a_reproducible_ci():
    d = describe([300, 400, 500, 600, 700])
    assert d["median"] == 500 and d["n"] == 5 and d["ci95"][0] <= 500 <= d["ci95"][1]
    assert describe([300, 400, 500, 600, 700]) == d and describe([])["median"] is None
