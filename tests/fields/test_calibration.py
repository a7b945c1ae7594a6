"""The calibrated `paper` model: the paper's order of speed over 300 noisy trials (slow), and a quick check."""

import numpy as np
import pytest

from deixis_fields.spec import ModelSpec, ProtocolSpec
from deixis_fields.summary import median_ci
from deixis_fields.trial import TrialSetup, run_condition
from deixis_lab.fields.calibration import TARGETS, evaluate, loss


def test_quick_order_and_loss_on_a_few_trials():
    scores = evaluate(ModelSpec.load("paper"), ProtocolSpec.load("paper"), trials=12, seed=100)
    assert scores["congruent"]["median"] < scores["object"]["median"]
    assert all(s["saccades"] == 1.0 for s in scores.values())
    assert np.isfinite(loss(scores))


def test_median_ci_brackets_the_median():
    v = np.random.default_rng(0).normal(500, 100, 301)
    lo, hi = median_ci(v)
    assert lo < np.median(v) < hi and hi - lo < 40


@pytest.mark.slow
def test_the_three_scenarios_over_300_trials():
    model, protocols = ModelSpec.load("paper"), ProtocolSpec.load("paper")
    medians = {}
    for name in TARGETS:
        res = run_condition(TrialSetup(model, protocols, 2026), name, 300)
        assert (res.onset >= 0).mean() > 0.95
        medians[name] = float(np.median(res.onset[res.onset >= 0]))
    assert medians["congruent"] < medians["object"] < medians["incongruent"]
    for name, target in TARGETS.items():
        assert abs(medians[name] / target - 1) < 0.2, (name, medians[name], target)
