"""Distribution summaries with a bootstrap confidence interval of the median (seeded: reproducible)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


def describe(values: Sequence[float], seed: int = 0, n_boot: int = 2000) -> dict[str, Any]:
    """n, median (95 % bootstrap CI), mean, sd, quartiles; empty dict fields as None when there is no value."""
    x = np.asarray([v for v in values if v is not None], float)
    if x.size == 0:
        return {"n": 0, "median": None, "mean": None, "sd": None, "q25": None, "q75": None, "ci95": None}
    out: dict[str, Any] = {
        "n": int(x.size), "median": float(np.median(x)), "mean": float(x.mean()),
        "sd": float(x.std(ddof=1)) if x.size > 1 else 0.0,
        "q25": float(np.percentile(x, 25)), "q75": float(np.percentile(x, 75)),
        "min": float(x.min()), "max": float(x.max()),
    }
    if x.size > 1:
        rng = np.random.default_rng(seed)
        meds = np.median(rng.choice(x, (n_boot, x.size)), axis=1)
        out["ci95"] = [float(np.percentile(meds, 2.5)), float(np.percentile(meds, 97.5))]
    else:
        out["ci95"] = None
    return out
