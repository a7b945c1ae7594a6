"""The bench's paired figures: the engine and its draw bound alternated in short windows of one run.

Why: the ratio `of_draw_bound` is only meaningful where both sides are measured under the same load; the
figures must be there for one request and for run_condition's and a live frame's request lengths, with the
noise drawn ahead and only within requests, and the CPU-time view beside the wall clock's.
"""

import numpy as np

from deixis_fields.spec import ModelSpec
from deixis_lab.fields.bench import _paired


def test_paired_figures_set_each_rate_beside_its_bound():
    out = _paired(ModelSpec.load("paper"), 1, np.float64, 50, 2, requests=(25,), lookahead=(64, 0))
    assert out["trial_steps_per_s"] > 0 and out["draw_bound_trial_steps_per_s"] > 0
    assert out["of_draw_bound"] > 0 and 0 < out["of_draw_bound_cpu"] <= 1.5
    assert 0 < out["noise_bound_trial_steps_per_s"] and out["of_noise_bound"] > 0  # draws and their transforms
    assert out["draws_cpu_us_per_trial_step"] < out["cpu_us_per_trial_step"] * 1.5
    ahead, within = out["in_requests_of_25"], out["in_requests_of_25_drawn_within_requests"]
    assert ahead["lookahead_steps"] == 64 and within["lookahead_steps"] == 0
    assert ahead["trial_steps_per_s"] > 0 and within["trial_steps_per_s"] > 0
