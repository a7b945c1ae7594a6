"""The experiment's report: the trial Figure 2 shows, its first attractor only, s's threshold step, the table."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from deixis_experiment.observer import TrialRecord
from deixis_experiment.report import table
from deixis_experiment.runner import median_trial, summarise
from deixis_experiment.threshold import first_crossing
from deixis_fields.figure import first_region
from deixis_fields.service.record import InputRecord, replay
from deixis_proto import SaccadeCommand, SceneTruth, Stamp


def _trial(index: int, onset: int | None) -> TrialRecord:
    t = TrialRecord(index)
    t.truths[0] = SceneTruth(stamp=Stamp(0, 0.0, index), scenario="x", ball_angle_rad=-2.0, ball_px=(1.0, 1.0),
                             pointed_angle_rad=None, phase="none", gaze_to_ball_deg=10.0)
    if onset is not None:
        t.saccades.append(SaccadeCommand(stamp=Stamp(0, 0.0, index), angle_rad=-2.0, onset_step=onset))
    return t


def test_figure_shows_the_trial_nearest_the_median_onset():
    trials = [_trial(0, 900), _trial(1, 480), _trial(2, None), _trial(3, 560), _trial(4, 300), _trial(5, 1000)]
    assert median_trial(trials).index == 3  # onsets 300, 480, 560, 900, 1000: the median is trial 3's
    tie = [_trial(0, 900), _trial(1, 500), _trial(3, 560), _trial(4, 300)]
    assert median_trial(tie).index == 1  # median 530: 500 and 560 tie, the lower index
    assert median_trial([_trial(0, None)]).index == 0


def test_only_the_first_attractor_is_outlined():
    above = np.zeros((10, 8), bool)
    above[2:5, 1:3] = True  # the first saccade's attractor
    above[4, 3] = True  # touching it diagonally: the same region
    above[7:9, 5:7] = True  # a later one
    keep = first_region(above)
    assert keep[2:5, 1:3].all() and keep[4, 3] and not keep[7:9, 5:7].any()
    assert not first_region(np.zeros((3, 3), bool)).any()


def test_s_crosses_threshold_before_the_reset_node_fires(tmp_path: Path):
    rec = InputRecord("paper", seed=0, trial=0)
    rec.add(0, 1500, {"object": (-2.09, 1.0), "edge": None, "flow": None, "fixation": None})
    path = tmp_path / "trial0.json"
    rec.write(path)
    events, _, _ = replay(path)
    crossing = first_crossing(path)
    assert events and crossing is not None and 0 < crossing <= events[0].onset


def test_the_table_keeps_its_columns_and_adds_what_came_after():
    rows = summarise("congruent", [_trial(0, 280), _trial(1, 300)], 1.0, crossings={0: 250, 1: 270})
    assert rows["s_threshold_step"]["median"] == 260 and rows["onset"]["median"] == 290
    assert rows["winners"] == {"ball": 2, "pointed place": 0, "elsewhere": 0}
    text = table([rows])
    assert "onset (median)" in text and "s > 0" in text and "sacc/trial" in text and "2/2" in text
    assert not math.isnan(rows["saccades_per_trial"]["mean"])


def test_the_table_defines_every_column_once_and_says_whether_the_paper_lies_in_the_ci():
    # six trials: the fewest with a 95% order-statistic interval of the median
    inside = summarise("congruent", [_trial(k, 270 + 5 * k) for k in range(6)], 1.0)  # paper: 284
    outside = summarise("object", [_trial(k, 300 + 10 * k) for k in range(6)], 1.0)  # paper: 551
    single = summarise("incongruent", [_trial(0, 800)], 1.0)
    text = table([inside, outside, single]).splitlines()
    lo, hi = inside["onset"]["ci95"]
    assert f"  congruent: the paper's 284 lies in the CI [{lo:.0f}, {hi:.0f}]" in text
    lo, hi = outside["onset"]["ci95"]
    assert f"  object: the paper's 551 lies outside the CI [{lo:.0f}, {hi:.0f}] (above it)" in text
    assert any(line.startswith("  incongruent: paper 807; no CI") for line in text)
    legend = text[text.index("columns (onsets and steps in model steps, 1 step = 1 ms):") + 1:]
    for column in ("s > 0", "won: ball/pointed/else", "on ball", "95% CI", "n"):
        assert sum(line.split("  ")[1] == column for line in legend) == 1, column
