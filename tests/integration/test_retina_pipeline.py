"""The retina model through the whole pipeline in the test process, lock-step: the ball straight below the gaze.

Why: that place is the paper model's blind direction (its fovea is the direction -pi/2); with a 2-D field the
ball there is a saccade target like any other. robot_sim aims a 2-D command at its target with no snap to a
seen object, so where the eyes land is the model's own decision: the test checks that the first saccade goes
to the ball and that the robot lands where the model aimed (robot_sim's truth `gaze_to_ball_deg` against the
command's `target_deg` and the ball's pixel), so an error of the geometry (pixels, focal length, the image
centre, the sign of the elevation) anywhere between perception and the motor shows here.

Where the landing error comes from (docs/results/retina-experiment.md): not the pipeline. The robot lands
within 0.1 degrees of the model's target (the geometry and robot_sim's aim), the target is the centroid of the
motor field's output where its peak is (a centroid of the output above 0.5 alone moves it by under 0.25 degrees:
no sub-sample read-out error), and the pipeline's trial k aims where the field model alone aims on trial k's
noise. The model's aim scatters: the motor peak follows the attention peak, which the attention field's noise
(IOWA's q_a = 0.9) moves within the input the perception peak gives it, so the scatter is as wide as that
peak lets it be. With p's lateral interaction the paper model's (a surround, so every object keeps a narrow
peak) the engine alone lands a median 1.1 degrees from the ball straight below the gaze (90 % within 2.2; 0.3
with q_a = 0); with the wider peak p had before, 2.1. This trial lands 1.3 degrees off, so the issue's bound,
2 degrees, holds here, and the pipeline's own share is held to half a degree.
"""

from __future__ import annotations

import math

import pytest

from deixis_experiment.launcher import ThreadLauncher
from deixis_experiment.runner import ExperimentConfig, Run
from deixis_fields.retina_driver import ImageGeometry
from deixis_runtime.testing import loopback


@pytest.fixture(scope="module")
def below() -> tuple[dict, list]:
    """The object scenario, ball straight below the gaze (80 px), one lock-step trial: (summary, trial records)."""
    cfg = ExperimentConfig(scenarios=("object",), trials=1, seed=0, model="retina", viewer="off",
                           ball_angle_rad=-math.pi / 2, duration_s=1.5)
    with loopback() as net:
        launcher = ThreadLauncher(net)
        try:
            run = Run(cfg, launcher, net.bus("experiment"))
            run.start_stages()
            result = run.scenario("object")
            return result, run.observer.snapshot()
        finally:
            launcher.stop_all()


def test_the_first_saccade_goes_to_the_ball_straight_below_the_gaze(below):
    result, trials = below
    trial = result["per_trial"][0]
    assert trial["winner"] == "ball", trial
    first = trials[0].first_saccade()
    assert first is not None and first.target_deg is not None, "no 2-D command"
    az, el = first.target_deg
    assert abs(az) < 4.0 and -22.0 < el < -12.0, first  # below the line of sight, 17 degrees out
    assert trial["landing_error_deg"] is not None and trial["landing_error_deg"] <= 2.0, trial


def test_the_robot_lands_where_the_model_aimed(below):
    result, trials = below
    record = trials[0]
    first = record.first_saccade()
    assert first is not None and first.target_deg is not None
    truth = record.truths[first.stamp.seq]  # the frame the saccade was decided on
    ball = ImageGeometry(centre_px=(159.5, 119.5)).degrees(truth.ball_px)
    aimed_off = math.hypot(first.target_deg[0] - ball[0], first.target_deg[1] - ball[1])
    landed_off = result["per_trial"][0]["landing_error_deg"]
    assert abs(landed_off - aimed_off) < 0.5, (aimed_off, landed_off)
