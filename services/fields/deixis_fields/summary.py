"""Distributions of a batch of trials: onset, offset and RT statistics, where saccades land, accuracy.

The paper reports single runs; the model's trial-to-trial spread is hundreds of steps, so medians come with a
distribution-free 95% confidence interval (order statistics of the binomial, no resampling, no RNG).

Onsets are *censored*: a trial without a saccade by the end of its window (the protocol's t_max, or the
pipeline's trial length, which the experiment takes from the same t_max) has an onset somewhere past the
window. Dropping such trials makes a condition that often fails to saccade look fast, so `onset_summary`, the
one onset statistic of the field model's runs and of the pipeline's, counts them at the window: the median is
taken over every trial with the censored ones at +window. Every trial here runs to the same fixed window (type I
censoring), so below the window the Kaplan-Meier survival curve is the empirical one and its median is this
median (for an even n this one averages the two middle values where KM takes the lower); where half the trials
or more are censored the median is not known, only that it is at least the window, and the summary says so
(`median_censored`). The same holds for the interval's upper end (`ci_upper_censored`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .spec import Scoring
from .trial import BatchResult


def median_ci_indices(n: int, level: float = 0.95) -> tuple[int, int] | None:
    """0-based order statistics (lo, hi) of a sorted sample of n that bracket the median with coverage >= level.

    Distribution-free: the number of values below the true median is Binomial(n, 1/2), so [x_(k), x_(n-k+1)]
    (1-based) covers it with probability 1 - 2 P(B <= k-1); k is the largest with P(B <= k-1) <= (1-level)/2.
    Exact (the binomial's CDF in log space), not the normal approximation, whose rounding put the upper end one
    too high (at n = 10 the maximum). None below the n where any interval reaches the level (n < 6 at 95%).
    """
    if n <= 0:
        return None
    alpha = (1.0 - level) / 2
    k = np.arange(n + 1)
    log_pmf = np.concatenate(([0.0], np.cumsum(np.log((n - k[1:] + 1) / k[1:])))) - n * math.log(2.0)
    cdf = np.cumsum(np.exp(log_pmf))
    ok = np.flatnonzero(cdf <= alpha * (1 + 1e-12))  # P(B <= j) <= alpha for j in ok; k - 1 = the largest j
    if ok.size == 0:
        return None
    kk = int(ok[-1]) + 1  # 1-based rank of the lower end
    kk = min(kk, (n + 1) // 2)
    return kk - 1, n - kk


def median_ci(values: np.ndarray | Sequence[float], level: float = 0.95) -> tuple[float, float]:
    """Order-statistic confidence interval of the median (`median_ci_indices`); NaNs where none exists."""
    v = np.sort(np.asarray(values, dtype=float))
    idx = median_ci_indices(int(v.size), level)
    if idx is None:
        return (math.nan, math.nan)
    return (float(v[idx[0]]), float(v[idx[1]]))


def censored_onsets(onsets: np.ndarray | Sequence[float | None], window: int) -> tuple[np.ndarray, np.ndarray]:
    """(values, censored): every trial's onset with the censored ones (no saccade: None, NaN or < 0, or an
    onset past the window) set to `window`, and which they are."""
    o = np.array([math.nan if v is None else float(v) for v in onsets], dtype=float)
    censored = ~np.isfinite(o) | (o < 0) | (o > window)
    return np.where(censored, float(window), o), censored


def onset_summary(onsets: np.ndarray | Sequence[float | None], window: int, level: float = 0.95) -> dict[str, Any]:
    """The onset statistics of a set of trials, no-saccade trials counted as censored at `window`.

    n: every trial; saccades and censored: how many had an onset in the window and how many not; median and
    its CI (`median_ci`) over every trial with the censored at the window, `median_censored` and
    `ci_upper_censored` where they fall on a censored trial (then the true value is only known to be >= the
    window); q25 and q75 the same way; mean, sd, min and max of the observed onsets only (a mean cannot be
    taken over censored values: `mean_of` says so).
    """
    x, cens = censored_onsets(onsets, window)
    n, c = int(x.size), int(cens.sum())
    nan = math.nan
    out: dict[str, Any] = {"n": n, "saccades": n - c, "censored": c, "window": int(window),
                           "censored_at": "the window (no saccade by then)", "mean_of": "observed onsets"}
    if n == 0:
        return {**out, "median": nan, "median_ci95": [nan, nan], "median_censored": False,
                "ci_upper_censored": False, "q25": nan, "q75": nan, "mean": nan, "sd": nan, "min": nan,
                "max": nan}
    xs = np.sort(x)
    idx = median_ci_indices(n, level)
    obs = x[~cens]
    out.update(median=float(np.median(xs)), median_ci95=[nan, nan] if idx is None else
               [float(xs[idx[0]]), float(xs[idx[1]])], median_censored=bool(2 * c >= n),
               ci_upper_censored=bool(idx is not None and idx[1] >= n - c),
               q25=float(np.percentile(xs, 25)), q75=float(np.percentile(xs, 75)),
               q10=float(np.percentile(xs, 10)), q90=float(np.percentile(xs, 90)),
               mean=float(obs.mean()) if obs.size else nan,
               sd=float(obs.std(ddof=1)) if obs.size > 1 else (0.0 if obs.size else nan),
               min=float(obs.min()) if obs.size else nan, max=float(obs.max()) if obs.size else nan)
    return out


def paired_difference(a: np.ndarray | Sequence[float | None], b: np.ndarray | Sequence[float | None], window: int,
                      level: float = 0.95) -> dict[str, Any]:
    """a - b trial by trial (trials that share their noise), both censored at `window` (`censored_onsets`).

    The median of the differences with the sign test's interval: the order-statistic CI of the differences'
    median (`median_ci`), distribution-free and exact, no resampling. A pair with a censored side has a
    difference that is only a bound; they are counted (`censored_pairs`), and a pair censored on both sides
    counts as 0. `positive`/`zero`/`negative`: the sign test's counts.
    """
    xa, ca = censored_onsets(a, window)
    xb, cb = censored_onsets(b, window)
    if xa.size != xb.size:
        raise ValueError(f"paired_difference: {xa.size} against {xb.size} trials")
    d = xa - xb
    n = int(d.size)
    lo, hi = median_ci(d, level)
    return {"n": n, "median": float(np.median(d)) if n else math.nan, "median_ci95": [lo, hi],
            "mean": float(d.mean()) if n else math.nan, "positive": int((d > 0).sum()), "zero": int((d == 0).sum()),
            "negative": int((d < 0).sum()), "censored_pairs": int((ca | cb).sum()),
            "ci": "sign test: order statistics of the differences (distribution-free)"}


def percentile_of(value: float, onsets: np.ndarray | Sequence[float | None], window: int,
                  level: float = 0.95) -> dict[str, Any]:
    """Where a single run's onset (the paper's) lies in a distribution of trials, censored ones at the window:
    the mid-rank percentile (below + half the ties), and the Wilson interval of the share of trials below it."""
    x, _ = censored_onsets(onsets, window)
    n = int(x.size)
    if n == 0:
        return {"value": value, "n": 0, "percentile": math.nan, "below": 0, "below_ci95": [math.nan, math.nan]}
    below, ties = int((x < value).sum()), int((x == value).sum())
    lo, hi = proportion_ci(below, n, level)
    return {"value": value, "n": n, "percentile": 100.0 * (below + 0.5 * ties) / n, "below": below,
            "below_ci95": [100.0 * lo, 100.0 * hi]}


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
    offsets = result.offset[result.offset >= 0]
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
        "onset": onset_summary(result.onset, result.t_max), "offset": describe(offsets), "rt": describe(rt[valid]),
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
        ci = "none (n < 6)" if math.isnan(lo) else f"[{lo:.{ci_digits}f}, {hi:.{ci_digits}f}]"  # sample values
        if d.get("ci_upper_censored"):
            ci = ci[:-1] + "+]"  # the upper end is a censored trial: at least the window
        med = f"{d['median']:{f}}" + ("+" if d.get("median_censored") else "")
        text = (f"{name:<9} median {med} {what:<5}  95% CI {ci:<18}  mean {d['mean']:{f}}  "
                f"sd {d['sd']:{f}}  q25 {d['q25']:{f}}  q75 {d['q75']:{f}}  (n={d['n']})")
        if "censored" in d:
            text += (f"; {d['censored']} without a saccade by step {d['window']}, counted there (median and CI "
                     f"over every trial; mean and sd over the {d['saccades']} saccades)")
        return text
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
