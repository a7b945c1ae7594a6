"""Distribution summaries for the experiment's JSON: the field model's one statistic (deixis_fields.summary),
with the experiment's key names and None for what an empty or one-value sample does not have.

Why one statistic: the README's tables put the pipeline's medians beside the field model's, so both carry the
same distribution-free interval of the median (order statistics of Binomial(n, 1/2): no resampling, no RNG),
where the experiment once bootstrapped its own.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from deixis_fields.summary import describe as _describe
from deixis_fields.summary import onset_summary


def describe(values: Sequence[float | None]) -> dict[str, Any]:
    """n, median with its 95 % order-statistic CI (`ci95`; None below six values, where none exists), mean, sd,
    quartiles, range; None where there is no value (Nones in `values` are left out)."""
    x = np.asarray([v for v in values if v is not None], float)
    if x.size == 0:
        return {"n": 0, "median": None, "mean": None, "sd": None, "q25": None, "q75": None, "ci95": None}
    d: dict[str, Any] = _describe(x)
    ci = d.pop("median_ci95")
    d["ci95"] = [float(c) for c in ci] if x.size > 1 and not any(math.isnan(c) for c in ci) else None
    return d


def onset_stats(values: Sequence[float | None], window: int) -> dict[str, Any]:
    """The field model's onset statistic (`deixis_fields.summary.onset_summary`: no-saccade trials censored at
    `window`, counted, the median over every trial) with the experiment's key names: `ci95` (None where no
    95 % interval exists, below 6 trials) and None for what an empty sample does not have."""
    d = onset_summary(values, window)
    ci = d.pop("median_ci95")
    d["ci95"] = None if any(math.isnan(c) for c in ci) else [float(c) for c in ci]
    return {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in d.items()}
