"""The long pipeline run (slow tier): the README's 10 trials per scenario through the whole pipeline, in process.

What `scripts/run.sh` reports: the paper's order of saccade onsets (congruent pointing speeds the saccade to the
ball, incongruent pointing slows it), one saccade per trial, landing on the ball.
"""

from __future__ import annotations

import pytest
from pipeline_run import run_scenarios

SCENARIOS = ("object", "congruent", "incongruent")


@pytest.mark.slow
def test_ten_trials_per_scenario_keep_the_papers_order_and_land_on_the_ball(tmp_path):
    results = run_scenarios(scenarios=SCENARIOS, trials=10, seed=0, out=tmp_path)
    onset = {name: r["onset"]["median"] for name, r in results.items()}
    assert onset["congruent"] < onset["object"] < onset["incongruent"], onset
    for name, r in results.items():
        assert r["saccades_per_trial"]["median"] == 1, (name, r["saccades_per_trial"])
        assert r["landing_error_deg"]["median"] < 5.0, (name, r["landing_error_deg"])
