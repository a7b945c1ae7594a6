"""Angular-error figures, per frame and per gesture, as reference/gesture-frontend.md section 2.6 asks.

Why these: the mean and median circular error say how far off a read-out is; the share in the right 45 deg
octant (|error| <= 22.5 deg) and on the right side of the robot's midline say whether a Posner-style cue would
still send attention the right way. Chance for labels spread over 180 deg: a constant guess ~45 deg, random ~60.
"""

from __future__ import annotations

import math

import numpy as np

from deixis_gesture_nets.tuning import angular_error_deg

OCTANT_HALF_DEG = 22.5


def summary(pred_rad: np.ndarray, true_rad: np.ndarray, gesture: np.ndarray | None = None) -> dict[str, float]:
    """Frame-level median/mean error (deg), % in octant, % right side, and the median of per-gesture medians."""
    pred = np.asarray(pred_rad, dtype=np.float64)
    true = np.asarray(true_rad, dtype=np.float64)
    keep = np.isfinite(true)
    pred, true = pred[keep], true[keep]
    n = len(true)
    if n == 0:
        return {"frames": 0}
    answered = np.isfinite(pred)
    err = np.where(answered, angular_error_deg(np.nan_to_num(pred), true), 180.0)
    side_ok = np.sign(np.cos(np.nan_to_num(pred, nan=math.pi / 2))) == np.sign(np.cos(true))
    out = {
        "frames": int(n),
        "median_deg": float(np.median(err)),
        "mean_deg": float(np.mean(err)),
        "octant_pct": float(100.0 * np.mean(err <= OCTANT_HALF_DEG)),
        "side_pct": float(100.0 * np.mean(side_ok & answered)),
    }
    if gesture is not None:
        g = np.asarray(gesture)[keep]
        per = [np.median(err[g == k]) for k in np.unique(g)]
        out["gestures"] = len(per)
        out["gesture_median_deg"] = float(np.median(per))
    return out


def strength_ratio(rest_strength: np.ndarray, moving_strength: np.ndarray) -> float:
    """Mean strength at rest over mean strength while moving (the flow net should stay under 0.25)."""
    moving = float(np.mean(moving_strength)) if len(moving_strength) else float("nan")
    rest = float(np.mean(rest_strength)) if len(rest_strength) else float("nan")
    return rest / moving if moving > 0 else float("nan")


def improvement_pct(model_err: float, baseline_err: float) -> float:
    """How much lower the model's error is than the baseline's, in % of the baseline (30 = 30 % lower)."""
    return float(100.0 * (baseline_err - model_err) / baseline_err) if baseline_err > 0 else float("nan")
