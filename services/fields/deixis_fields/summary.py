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
        "rt_from": scoring.rt_from, "rt_origin_step": scoring.rt_origin_step, "latency_steps": scoring.latency_steps,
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


def rt_text(rt_from: str, origin: int, latency: int) -> str:
    """How RT was computed, in words a reader of the output follows ("rt = onset - 0 + 0" said nothing)."""
    text = f"rt = the saccade's {rt_from} step"
    if origin:
        text += f" - {origin} (the protocol's origin step)"
    if latency:
        text += f" + {latency} (latency steps)"
    return text


def format_text(s: dict[str, Any], unit: str = "") -> str:
    """A short human-readable report of `summarize`'s dict; `unit`: the model space's unit, for the landing."""
    def line(name: str, d: dict[str, Any], what: str, digits: int, ci_digits: int) -> str:
        if not d["n"]:
            return f"{name:<9} (none)"
        lo, hi = d["median_ci95"]
        f = f"8.{digits}f"
        ci = f"[{lo:.{ci_digits}f}, {hi:.{ci_digits}f}]"  # order statistics: values of the sample
        return (f"{name:<9} median {d['median']:{f}} {what:<5}  95% CI {ci:<18}  mean {d['mean']:{f}}  "
                f"sd {d['sd']:{f}}  q25 {d['q25']:{f}}  q75 {d['q75']:{f}}  (n={d['n']})")
    origin, latency = s.get("rt_origin_step"), s.get("latency_steps")
    how = (rt_text(s.get("rt_from", "onset"), origin, latency) if origin is not None and latency is not None
           else f"rt = {s['rt_definition']}")
    rows = [f"{s['model']} / {s['protocol']}: {s['trials']} trials, seed {s['seed']} ({s['noise_method']} noise), "
            f"{s['saccades']} saccades ({s['no_saccade_before_t_max']} without one before t_max)",
            line("onset", s["onset"], "steps", 1, 0), line("offset", s["offset"], "steps", 1, 0),
            line("rt", s["rt"], "steps", 1, 0) + f"   ({how}; {s['valid_trials']} valid)",
            line("landing", s["landing"], "", 3, 3), f"accuracy  {s['accuracy']:.3f}"]
    if "share_rightward" in s:
        rows.append(f"rightward {s['share_rightward']:.3f} of the saccades")
    if "share_near_target" in s:
        rows.append(f"near target {s['target']:.3f}: {s['share_near_target']:.3f} of the saccades")
    if "share_won_by_target" in s:
        rows.append(f"won by the target {s['share_won_by_target']:.3f}, by the competitor at "
                    f"{s['competitor']:.3f}: {s['share_won_by_competitor']:.3f}")
    rows.append("onset, offset and rt in model steps (1 step = 1 ms)" + (f"; landing in {unit}" if unit else ""))
    return "\n".join(rows)
