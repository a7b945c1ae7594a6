"""`deixis experiment --model retina`: the model chosen once, where each 2-D saccade aimed, the model alone on the
same trials, and the landing table with n, medians and CIs.

Why: a 2-D model records no inputs, so the paper model's replay pairing has nothing to replay; the field model
alone on the scene's places, trial k with trial k's noise, is what says whether the pipeline changed anything,
and a 2-D command's target splits the landing error into the model's aim and robot_sim's execution.
"""

from __future__ import annotations

import math

import pytest

from deixis_experiment.cli import pick_model
from deixis_experiment.model_alone import aim_errors, compare, is_2d, scene_protocols
from deixis_experiment.observer import TrialRecord
from deixis_experiment.report import landing_table, model_alone_table
from deixis_experiment.runner import LANDING_IS, summarise
from deixis_fields.spec import ModelSpec, ProtocolSpec
from deixis_fields.trial import TrialSetup, run_condition
from deixis_proto import EyeState, SaccadeCommand, SceneTruth, Stamp

BELOW_PX = (159.5, 199.5)  # 80 px straight below the image centre of robot_sim's 320 x 240 camera


def _trial(index: int, target: tuple[float, float] | None, ball_px=BELOW_PX, landed_deg: float = 1.0) -> TrialRecord:
    """A trial whose first saccade (commanded at seq 1) aimed at `target`, the eyes moving at 2-3, settled at 4."""
    t = TrialRecord(index)
    for seq in range(6):
        stamp = Stamp(seq, seq / 30, index)
        t.truths[seq] = SceneTruth(stamp=stamp, scenario="object", ball_angle_rad=-math.pi / 2, ball_px=ball_px,
                                   pointed_angle_rad=None, phase="none",
                                   gaze_to_ball_deg=17.3 if seq < 4 else landed_deg)
        t.gazes[seq] = EyeState(stamp=stamp, pan_rad=0.0, tilt_rad=0.0, gaze_dir=(1.0, 0.0, 0.0),
                                settled=seq not in (2, 3), fixation_angle_rad=None if seq < 3 else -math.pi / 2)
    if target is not None:
        t.saccades.append(SaccadeCommand(stamp=Stamp(1, 1 / 30, index), angle_rad=-math.pi / 2, onset_step=480,
                                         target_deg=target))
    return t


def test_the_model_is_named_once_and_checked_before_anything_starts():
    settings: dict = {}
    assert pick_model("retina", settings) == "retina" and settings["fields"]["model"] == "retina"
    assert pick_model(None, {"fields": {"model": "retina"}}) == "retina"
    assert pick_model(None, {}) == "paper"
    with pytest.raises(ValueError, match="disagree"):
        pick_model("retina", {"fields": {"model": "paper"}})
    with pytest.raises(ValueError, match=r"shipped: .*retina"):
        pick_model("no-such-model", {})
    assert is_2d("retina") and not is_2d("paper")


def test_a_2d_landing_splits_into_the_models_aim_and_the_robots_execution():
    t = _trial(0, (0.0, -15.0), landed_deg=2.4)
    got = aim_errors(t)
    assert got["aim_error_deg"] == pytest.approx(17.269 - 15.0, abs=0.01)  # the ball 80 px below: -17.27 deg
    assert got["landed_minus_aimed_deg"] == pytest.approx(2.4 - got["aim_error_deg"])
    assert aim_errors(_trial(1, None))["aim_error_deg"] is None


def test_the_landing_table_counts_trials_without_a_saccade_and_gives_medians_with_cis():
    trials = [_trial(k, (0.0, -16.0), landed_deg=1.0 + 0.1 * k) for k in range(6)] + [_trial(6, None)]
    result = summarise("object", trials, 1.0, window=3000)
    result["landing_is"] = LANDING_IS["2-D"]
    for t, row in zip(trials, result["per_trial"], strict=True):
        row.update(aim_errors(t))
    text = "\n".join(landing_table([result]))
    assert "the model's own" in text and "no sacc" in text
    line = next(x for x in text.splitlines() if x.startswith("object"))
    cells = line.split()
    assert cells[1:3] == ["7", "1"]  # 7 trials, 1 without a saccade (no landing: left out, and said so)
    assert "(6)" in line and "[" in line  # the median's CI over the 6 landings
    assert "left out of the landing columns" in text


def test_the_scene_places_replace_the_protocols():
    p = scene_protocols("retina", "incongruent", (1.0, -10.0), -0.4)
    cond = p.condition("incongruent")
    obj = next(s for s in cond.stimuli if s.input == "object")
    rays = [s for s in cond.stimuli if s.input in ("edge", "flow")]
    assert (obj.position, obj.y) == (1.0, -10.0) and all(r.direction == -0.4 for r in rays)


def test_the_model_alone_runs_the_pipelines_trials_with_their_noise():
    """Trials 0 and 1 with the ball where the protocol has it: the model alone is `deixis fields simulate`'s."""
    paper_px = (159.5 - 40.0, 119.5 + 69.282)  # -2pi/3, 80 px: the protocol's (-8.835, -15.068)
    trials = [_trial(k, (-8.0, -15.0), ball_px=paper_px) for k in (0, 1)]
    rows = summarise("object", trials, 1.0, window=3000)["per_trial"]
    out = compare("retina", "object", trials, rows, seed=0, window=3000)
    assert out["paired"] and out["ball_deg"] == pytest.approx([-8.835, -15.068], abs=0.01)
    alone = run_condition(TrialSetup(ModelSpec.load("retina"), ProtocolSpec.load("retina"), 0), "object", 2)
    assert [p["model"] for p in out["per_trial"]] == [int(o) for o in alone.onset]
    assert out["onset"]["model"]["n"] == 2 and out["landing_error_deg"]["model"]["n"] == 2
    assert any(line.startswith("object") for line in model_alone_table([{"scenario": "object", "model_alone": out}]))
    assert not compare("retina", "two_objects", trials, rows, seed=0, window=3000)["paired"]


def test_the_shown_trials_2d_figure_is_the_model_alone_on_its_noise(tmp_path):
    from deixis_experiment.model_alone import figure_2d

    png = figure_2d("retina", "object", _trial(0, (0.0, -16.0)), tmp_path / "f.png", seed=0)
    assert png is not None and png.stat().st_size > 20_000
