"""Figure 2 says what it shows: the trial picked by the stated rule (nearest the table's median onset, no-saccade
trials censored at the window), a title that says so and says when that trial's saccade did not go to the ball,
the outlines in the legend, the onset mark and the outlined attractor one event, units on every axis. Read from
the matplotlib objects, not the pixels."""

from __future__ import annotations

import numpy as np

from deixis_experiment.observer import TrialRecord
from deixis_experiment.runner import figure_title, median_trial
from deixis_fields.figure import TrialHistory, draw_history, onset_region
from deixis_proto import SaccadeCommand, SceneTruth, Stamp

BALL = -2.0


def _trial(index: int, onset: int | None, angle: float = BALL) -> TrialRecord:
    t = TrialRecord(index)
    t.truths[0] = SceneTruth(stamp=Stamp(0, 0.0, index), scenario="x", ball_angle_rad=BALL, ball_px=(1.0, 1.0),
                             pointed_angle_rad=-0.5, phase="hold", gaze_to_ball_deg=10.0)
    if onset is not None:
        t.saccades.append(SaccadeCommand(stamp=Stamp(0, 0.0, index), angle_rad=angle, onset_step=onset))
    return t


def test_the_median_is_the_tables_with_no_saccade_censored_at_the_window():
    trials = [_trial(0, 400), _trial(1, None), _trial(2, None), _trial(3, 500), _trial(4, None)]
    assert median_trial(trials).index == 0  # saccades only: 400, 500 -> 450, the lower index on the tie
    assert median_trial(trials, window=3000).index == 1  # 400, 500, 3000 x 3: the median is a no-saccade trial
    title = figure_title("object", median_trial(trials, 3000), trials, 3000)
    assert "nearest the median (3000 steps over 5 trials, no saccade counted at 3000)" in title
    assert "no saccade within the trial" in title


def test_the_title_says_when_the_trials_saccade_did_not_go_to_the_ball():
    trials = [_trial(0, 600), _trial(1, 900, angle=-0.5), _trial(2, 1000), _trial(3, 700), _trial(4, 650)]
    shown = median_trial(trials, 3000)  # 600, 650, 700, 900, 1000: the median is trial 3's
    assert shown.index == 3 and "to the ball (4 of 5 trials' first saccades went there)" in figure_title(
        "incongruent", shown, trials, 3000)
    odd = [_trial(0, 600), _trial(1, 750, angle=-0.5), _trial(2, 1000)]
    title = figure_title("incongruent", median_trial(odd, 3000), odd, 3000)
    assert "trial 1" in title and "did NOT go to the ball: it went to the pointed place" in title
    assert "2 went to the ball" in title


def _history(onset: int) -> TrialHistory:
    steps = np.arange(1, 1001)
    coords = np.linspace(-np.pi, 0, 41)
    s = np.full((1000, 41), -5.0)
    s[100:160, 5:8] = 3.0  # a transient that dies before the saccade's attractor forms
    s[500:800, 30:34] = 4.0  # the attractor the saccade at `onset` belongs to
    p = np.full((1000, 41), -5.0)
    p[50:900, 30:33] = 2.0
    nodes = {"r": np.where(steps >= onset, 1.0, -1.0)}
    return TrialHistory(steps, {"p": p, "s": s}, nodes, coords, onset, -1, -0.4)


def test_the_outline_is_the_attractor_of_the_marked_onset():
    h = _history(onset=700)
    region = onset_region(h.fields["s"] > 0, h.steps, h.onset)
    rows = np.flatnonzero(region.any(axis=1))
    assert (rows[0], rows[-1]) == (500, 799) and not region[100:160].any()  # not the earlier transient
    assert onset_region(h.fields["s"] > 0, h.steps, -1)[100:160].any()  # without an onset: the first region


def test_legends_name_the_outlines_and_the_onset_and_every_axis_has_its_unit():
    fig = draw_history(_history(onset=700), "a title")
    try:
        p_ax, s_ax, node_ax = fig.axes[:3]  # the panels; their colorbars come after them
        legend = {ax: [t.get_text() for t in ax.get_legend().get_texts()] for ax in (p_ax, s_ax, node_ax)}
        assert "output > 0.5 (u_p > 0)" in legend[p_ax]
        assert "the saccade's attractor: u_s > 0 from step 501" in legend[s_ax]
        onset = "saccade onset, step 700 (reset node)"
        assert all(onset in texts for texts in legend.values())
        assert [ln.get_ydata()[0] for ln in s_ax.get_lines()] == [700]  # the mark on the s panel: that onset
        labels = [lb for ax in fig.axes[:3] for lb in (ax.get_xlabel(), ax.get_ylabel())]
        labels += [cb.get_ylabel() for cb in fig.axes[3:]]  # the colour scales
        assert len(labels) == 8 and all("(" in lb for lb in labels), labels
        assert fig._suptitle.get_text() == "a title"
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)
