"""The onset statistics every report shares: the median's order-statistic CI, censoring at the window, and the
paired and percentile figures the experiment sets the pipeline beside the field model with."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from deixis_fields.spec import Scoring
from deixis_fields.summary import (
    median_ci,
    median_ci_indices,
    onset_summary,
    paired_difference,
    percentile_of,
    summarize,
)
from deixis_fields.trial import BatchResult


def brute_force_indices(n: int, level: float = 0.95) -> tuple[int, int] | None:
    """The largest k with coverage P(x_(k) <= median <= x_(n-k+1)) = 1 - 2 P(B <= k-1) >= level, B ~ Bin(n, 1/2),
    summed exactly in fractions; 0-based (k-1, n-k)."""
    best = None
    for k in range(1, (n + 1) // 2 + 1):
        tail = sum(Fraction(math.comb(n, j), 2 ** n) for j in range(k))
        if 1 - 2 * tail >= Fraction(level).limit_denominator(1000):
            best = (k - 1, n - k)
    return best


@pytest.mark.parametrize("n", [10, 50, 300])
def test_the_ci_index_is_the_exact_binomial_one(n):
    assert median_ci_indices(n) == brute_force_indices(n)


def test_at_ten_the_interval_runs_from_the_second_to_the_ninth_value_not_to_the_maximum():
    assert median_ci_indices(10) == (1, 8)
    assert median_ci(np.arange(1.0, 11.0)) == (2.0, 9.0)


def test_below_six_trials_no_95_percent_interval_exists():
    assert median_ci_indices(5) is None and median_ci_indices(6) == (0, 5)
    assert all(math.isnan(c) for c in median_ci([1.0, 2.0, 3.0]))
    assert brute_force_indices(5) is None


def test_every_n_up_to_120_matches_the_brute_force():
    assert all(median_ci_indices(n) == brute_force_indices(n) for n in range(1, 121))


def kaplan_meier_median(values: np.ndarray, censored: np.ndarray) -> float:
    """The KM median: the first event time where the survival curve reaches 1/2 or below (inf if it never does)."""
    s, at_risk = 1.0, values.size
    for t in np.unique(values):
        here = values == t
        d = int((here & ~censored).sum())
        if d:
            s *= 1 - d / at_risk
            if s <= 0.5 + 1e-12:  # the product of the steps rounds
                return float(t)
        at_risk -= int(here.sum())
    return math.inf


def test_no_saccade_trials_are_counted_at_the_window_not_dropped():
    onsets = [300, 320, 340, 360, None, -1, 3500, 380, None, 400]  # 4 censored: None, -1, past the window
    s = onset_summary(onsets, 3000)
    assert (s["n"], s["saccades"], s["censored"], s["window"]) == (10, 6, 4, 3000)
    assert s["median"] == 390.0  # the 5th and 6th of all ten: 380 and 400 (dropping them gave 350)
    assert s["median_ci95"] == [320.0, 3000.0] and s["ci_upper_censored"] and not s["median_censored"]
    assert s["mean"] == pytest.approx(np.mean([300, 320, 340, 360, 380, 400]))  # the observed onsets only


def test_with_one_fixed_window_the_median_is_the_kaplan_meier_median():
    rng = np.random.default_rng(1)
    for _ in range(50):
        n = int(rng.integers(5, 40))
        raw = rng.integers(100, 1200, n).astype(float)
        window = 900
        censored = raw > window
        s = onset_summary(np.where(censored, -1, raw), window)
        km = kaplan_meier_median(np.minimum(raw, window), censored)
        xs = np.sort(np.minimum(raw, window))
        if 2 * s["censored"] > n:  # more than half censored: neither knows more than ">= window"
            assert s["median_censored"] and s["median"] == window and km == math.inf
        elif s["median_censored"]:  # exactly half: KM stops at the last event, this median is flagged
            assert km == xs[n // 2 - 1] and s["median"] == (km + window) / 2
        elif n % 2:
            assert s["median"] == km
        else:  # an even n averages the two middle values; KM takes the lower one
            assert km == xs[n // 2 - 1] and s["median"] == (xs[n // 2 - 1] + xs[n // 2]) / 2


def test_a_median_on_censored_trials_says_so():
    s = onset_summary([500, None, None, 700, None], 3000)
    assert s["median"] == 3000.0 and s["median_censored"] and s["censored"] == 3


def test_fields_simulate_counts_the_censored_at_its_t_max():
    onset = np.array([400, 500, -1, 600, -1, 450, 550])
    res = BatchResult("m", "p", 0, onset, onset + 50, np.ones(7), np.zeros(7), 3000, "convolved")
    s = summarize(res, Scoring())
    assert s["onset"]["censored"] == 2 == s["no_saccade_before_t_max"] and s["onset"]["n"] == 7
    assert s["onset"]["median"] == 550.0 and s["onset"]["window"] == 3000


def test_the_paired_difference_is_the_sign_tests_interval_of_the_differences():
    a = [300 + k for k in range(10)]
    b = [290 + 2 * k for k in range(10)]
    d = paired_difference(a, b, 3000)
    diffs = np.sort(np.array(a) - np.array(b))  # 10, 9, ..., 1
    assert d["n"] == 10 and d["median"] == float(np.median(diffs))
    assert d["median_ci95"] == [float(diffs[1]), float(diffs[8])]
    assert (d["positive"], d["zero"], d["negative"], d["censored_pairs"]) == (10, 0, 0, 0)
    c = paired_difference([None, 400], [2500, 400], 3000)
    assert c["censored_pairs"] == 1 and c["zero"] == 1 and c["positive"] == 1  # None counted at 3000: +500
    with pytest.raises(ValueError):
        paired_difference([1, 2], [1], 3000)


def test_the_papers_run_as_a_percentile():
    p = percentile_of(551, [100, 200, 551, 600, None], 3000)
    assert p["percentile"] == pytest.approx(100 * 2.5 / 5) and p["below"] == 2 and p["n"] == 5
    lo, hi = p["below_ci95"]
    assert 0 < lo < 40 < hi < 100
