"""Distributions of a batch of trials: onset, offset and RT statistics, where saccades land, accuracy.

The paper reports single runs; the model's trial-to-trial spread is hundreds of steps, so medians come with a
distribution-free 95% confidence interval (order statistics of the binomial, no resampling, no RNG).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .protocol import Scoring
from .trial import BatchResult


def median_ci(values: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """Order-statistic confidence interval of the median (normal approximation of Binomial(n, 1/2))."""
    v = np.sort(np.asarray(values, dtype=float))
    n = v.size
    if n == 0:
        return (math.nan, math.nan)
    z = {0.95: 1.959964, 0.99: 2.575829}.get(level, 1.959964)
    half = z * math.sqrt(n) / 2
    lo = max(math.floor(n / 2 - half), 0)
    hi = min(math.ceil(n / 2 + half), n - 1)
    return (float(v[lo]), float(v[hi]))


def proportion_ci(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a share k/n: closed form, no RNG, sensible at 0 and n (unlike k/n ± z·se)."""
    if n <= 0:
        return (math.nan, math.nan)
    z = {0.95: 1.959964, 0.99: 2.575829}.get(level, 1.959964)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def describe(values: np.ndarray) -> dict[str, float | int | list[float]]:
    """Median (with CI), mean, sd and quartiles of a sample; NaNs where it is empty."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        nan = math.nan
        return {"n": 0, "median": nan, "median_ci95": [nan, nan], "mean": nan, "sd": nan, "q25": nan,
                "q75": nan, "min": nan, "max": nan}
    return {"n": int(v.size), "median": float(np.median(v)), "median_ci95": list(median_ci(v)),
            "mean": float(v.mean()), "sd": float(v.std(ddof=1)) if v.size > 1 else 0.0,
            "q25": float(np.percentile(v, 25)), "q75": float(np.percentile(v, 75)),
            "min": float(v.min()), "max": float(v.max())}


def summarize(result: BatchResult, scoring: Scoring) -> dict[str, Any]:
    """The figures `deixis fields simulate` prints (and `--json` carries)."""
    sacc = result.onset >= 0
    onsets, offsets = result.onset[sacc], result.offset[result.offset >= 0]
    both = sacc & (result.offset >= 0)
    stamp = result.offset if scoring.rt_from == "offset" else result.onset
    has_rt = both if scoring.rt_from == "offset" else sacc
    rt = stamp - scoring.rt_origin_step + scoring.latency_steps
    if scoring.correct == "amplitude_positive":
        correct = both & (np.nan_to_num(result.amplitude) > 0)
    else:
        correct = sacc & (np.abs(result.landing - scoring.target) <= scoring.tolerance)
    valid = has_rt & (rt >= scoring.rt_min) & (rt <= scoring.rt_max)
    if scoring.correct == "amplitude_positive":
        valid &= correct
    n = int(result.onset.size)
    out: dict[str, Any] = {
        "model": result.model, "protocol": result.protocol, "seed": result.seed,
        "noise_method": result.noise_method, "trials": n,
        "saccades": int(sacc.sum()), "no_saccade_before_t_max": int(n - sacc.sum()),
        "onset": describe(onsets), "offset": describe(offsets), "rt": describe(rt[valid]),
        "rt_definition": f"{scoring.rt_from} - {scoring.rt_origin_step} + {scoring.latency_steps}",
        "valid_trials": int(valid.sum()), "accuracy": float(correct.sum() / n) if n else math.nan,
        "landing": describe(result.landing[sacc]),
        "amplitude": describe(result.amplitude[both]),
    }
    out["onset_median"] = out["onset"]["median"]
    out["onset_mean"] = out["onset"]["mean"]
    out["rt_mean"] = out["rt"]["mean"]
    out["rt_median"] = out["rt"]["median"]
    if scoring.correct == "amplitude_positive":
        out["share_rightward"] = float((np.nan_to_num(result.amplitude[both]) > 0).mean()) if both.any() else 0.0
    if scoring.target is not None:
        land = result.landing[sacc]
        out["target"] = scoring.target
        out["share_near_target"] = float((np.abs(land - scoring.target) <= scoring.tolerance).mean()) \
            if land.size else math.nan
        if scoring.competitor is not None:
            to_t, to_c = np.abs(land - scoring.target), np.abs(land - scoring.competitor)
            out["competitor"] = scoring.competitor
            out["share_won_by_target"] = float((to_t < to_c).mean()) if land.size else math.nan
            out["share_won_by_competitor"] = float((to_c <= to_t).mean()) if land.size else math.nan
            won_t, won_c = sacc.copy(), sacc.copy()
            won_t[sacc], won_c[sacc] = to_t < to_c, to_c <= to_t
            out["onset_when_target_wins"] = describe(result.onset[won_t])
            out["onset_when_competitor_wins"] = describe(result.onset[won_c])
    return out


def format_text(s: dict[str, Any]) -> str:
    """A short human-readable report of `summarize`'s dict."""
    def line(name: str, d: dict[str, Any]) -> str:
        if not d["n"]:
            return f"{name:<9} (none)"
        lo, hi = d["median_ci95"]
        return (f"{name:<9} median {d['median']:8.1f}  [95% CI {lo:.0f}-{hi:.0f}]  mean {d['mean']:8.1f}  "
                f"sd {d['sd']:7.1f}  q25 {d['q25']:8.1f}  q75 {d['q75']:8.1f}  (n={d['n']})")
    rows = [f"{s['model']} / {s['protocol']}: {s['trials']} trials, seed {s['seed']} ({s['noise_method']} noise), "
            f"{s['saccades']} saccades ({s['no_saccade_before_t_max']} without one before t_max)",
            line("onset", s["onset"]), line("offset", s["offset"]),
            line("rt", s["rt"]) + f"   rt = {s['rt_definition']}, {s['valid_trials']} valid",
            line("landing", s["landing"]), f"accuracy  {s['accuracy']:.3f}"]
    if "share_rightward" in s:
        rows.append(f"rightward {s['share_rightward']:.3f} of the saccades")
    if "share_near_target" in s:
        rows.append(f"near target {s['target']:.3f}: {s['share_near_target']:.3f} of the saccades")
    if "share_won_by_target" in s:
        rows.append(f"won by the target {s['share_won_by_target']:.3f}, by the competitor at "
                    f"{s['competitor']:.3f}: {s['share_won_by_competitor']:.3f}")
    return "\n".join(rows)
