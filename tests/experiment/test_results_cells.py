"""The results files' "median [lo, hi]" cell (deixis_lab.cells), as the cueing, paired and 2-D generators write it."""

from __future__ import annotations

import math

import pytest

from deixis_lab.cells import ci_cell, summary_cell

pytestmark = pytest.mark.unit


def test_a_cell_is_the_median_and_its_interval():
    assert ci_cell(284.4, [250, 301.6]) == "284 [250, 302]"
    assert ci_cell(0.5, (0.25, 0.75), scale=100) == "50 [25, 75]"
    assert ci_cell(3, [1, 4], "{:g}") == "3 [1, 4]"  # an int stays an int


def test_a_missing_figure_is_a_dash_and_a_missing_interval_is_left_out():
    for median in (None, math.nan, math.inf):
        assert ci_cell(median, [1, 2]) == "–"
    assert ci_cell(7, None) == ci_cell(7, [None, None]) == ci_cell(7, [math.nan, math.nan]) == "7"


def test_censoring_is_marked_on_the_median_and_the_upper_bound():
    d = {"median": 807, "median_ci95": [700, 1000], "median_censored": True, "ci_upper_censored": True}
    assert summary_cell(d) == "807+ [700, 1000+]"
    assert summary_cell({"median": -12, "ci95": [-20, 3]}, "{:+.0f}") == "-12 [-20, +3]"
    assert summary_cell(None) == summary_cell({}) == "–"


def test_the_interval_key_is_the_first_of_keys_that_holds_one():
    d = {"median": 1.0, "ci95": [0.5, 1.5], "median_ci95": [0.9, 1.1]}
    assert summary_cell(d, "{:.1f}") == "1.0 [0.9, 1.1]"
    assert summary_cell(d, "{:.1f}", ("ci95", "median_ci95")) == "1.0 [0.5, 1.5]"
