"""The experiment's printed table and JSON: first-saccade onsets beside the paper's, and what came after.

Why apart from the runner: the runner drives services; this only formats results (a dict per scenario from
runner.summarise), so the CLI and the README's table read the same columns. The onset column is the reset
node's onset of each trial's first saccade; `s > 0` is the step the saccade motor field first crossed
threshold (median); `sacc/trial` counts every saccade; `on ball` is the median share of a trial's frames on the
ball from its first fixation on it (scoring.RULES gives the tolerances). The printed table ends with a line per
scenario saying whether the paper's onset lies in the CI, and a legend of its columns: a reader of the output
alone must not have to guess what `s > 0` or `won: ball/pointed/else` mean.

A second table sets the pipeline against the field model on the same trials (paired.py): n, both medians with
their CIs and no-saccade counts (censored at the window), the median paired difference with its sign-test CI,
its three parts (perception's angle, the gesture networks' angles, the front end's timing) and the paper's
single run as a percentile of either distribution.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .paper import ON_POINTED_GOAL
from .scoring import ON_BALL_DEG, WINNER_TOL_RAD

COLUMNS = ("scenario", "paper", "onset (median)", "95% CI", "n", "s > 0", "sacc/trial", "landing err",
           "on ball", "won: ball/pointed/else")
WIDTHS = (12, 6, 15, 12, 7, 7, 10, 12, 8, 22)
LEGEND = (
    "the paper's scenario (two_objects: the person points at one ball, then at another)",
    "the paper's saccade onset for it (Serhan et al. 2018)",
    "median over every trial of the first saccade's onset (the step the reset node fired), a trial without one "
    "counted at the window ('+': the median is at least the window)",
    "95% interval of that median (order statistics: distribution-free); '-' below six trials (none exists)",
    "trials with a saccade / trials (the others are counted at the window in the median)",
    "median step at which the saccade motor field s first crossed threshold (activation > 0)",
    "mean saccades per trial, every saccade counted, not only the first",
    "median angle between gaze and ball once the eyes settled after the first saccade",
    f"median share of a trial's frames with gaze within {ON_BALL_DEG:g} deg of the ball, from its first fixation on it",
    f"first saccades commanded within {math.degrees(WINNER_TOL_RAD):g} deg of the ball / of the pointed place "
    "/ neither",
)
PAIRED_COLUMNS = ("scenario", "n", "pipeline", "no sacc", "model", "no sacc", "P - M", "P - O", "O - T", "T - M",
                  "paper pctl P / M")
PAIRED_WIDTHS = (12, 4, 16, 7, 16, 7, 16, 14, 14, 14, 16)
PAIRED_LEGEND = (
    "the paper's scenario",
    "trials paired: pipeline trial k and field-model trial k integrate the same noise, default_rng([seed, k])",
    "the pipeline's median onset [95% CI], over every trial with those without a saccade counted at the window "
    "('+': at least the window)",
    "trials without a saccade by the window (censored)",
    "the field model's (`deixis fields simulate`, the scenario's protocol) on the same trials, the same way",
    "trials without a saccade by the window (censored)",
    "median of the paired differences pipeline - model [95% CI: sign test, the differences' order statistics]",
    "of which perception's object angle: the pipeline against its recorded inputs replayed with the ball's "
    "true angle",
    "the gesture networks' pointing angles: object angle true against every angle true",
    "the front end's timing and strengths (when estimates arrive, how long, their silences): every angle true "
    "against the model's protocol",
    "the paper's single run as a percentile of the pipeline's / the model's onsets",
)


def _num(d: dict[str, Any], key: str, fmt: str, none: str = "-") -> str:
    v = d.get(key)
    return fmt.format(v) if v is not None else none


def table(results: list[dict[str, Any]]) -> str:
    lines = [_row(COLUMNS, WIDTHS)]
    lines.append("-" * len(lines[0]))
    for r in results:
        o, w = r["onset"], r.get("winners", {})
        cells = (
            r["scenario"],
            str(r["paper_onset_step"] or "-"),
            _num(o, "median", "{:.0f}", "none") + ("+" if o.get("median_censored") else ""),
            f"[{o['ci95'][0]:.0f}, {o['ci95'][1]:.0f}" + ("+]" if o.get("ci_upper_censored") else "]")
            if o.get("ci95") else "-",
            f"{r['saccades']}/{r['trials']}",
            _num(r.get("s_threshold_step", {}), "median", "{:.0f}"),
            _num(r.get("saccades_per_trial", {}), "mean", "{:.2f}"),
            _num(r["landing_error_deg"], "median", "{:.1f} deg"),
            _num({"v": (r.get("on_ball_share") or {}).get("median")}, "v", "{:.0%}"),
            f"{w.get('ball', 0)}/{w.get('pointed place', 0)}/{w.get('elsewhere', 0)}",
        )
        lines.append(_row(cells, WIDTHS))
    for r in results:
        if r.get("on_pointed_frames") is None:
            continue
        share, name = r["on_pointed_share"], r["scenario"]
        if share is None:
            lines.append(f"{name}: the eyes never reached a pointed object")
            continue
        lines.append(f"{name}: on the object pointed at now {share:.0%} of the frames after the first fixation "
                     f"(goal {ON_POINTED_GOAL:.0%}); followed the second gesture in "
                     f"{r['followed_second_gesture']}/{r['trials']} trials, "
                     + _num(r["second_hold_to_saccade_s"], "median", "{:.2f} s") + " after its hold began")
    lines += landing_table(results)
    lines += paired_table(results)
    lines += model_alone_table(results)
    lines += ["", "does the paper's onset lie in the 95% CI of the median onset measured here?"]
    lines += [f"  {paper_in_ci(r)}" for r in results]
    lines += ["", "columns (onsets and steps in model steps, 1 step = 1 ms):"]
    width = max(len(c) for c in COLUMNS)
    lines += [f"  {name:<{width}}  {text}" for name, text in zip(COLUMNS, LEGEND, strict=True)]
    return "\n".join(lines)


LANDING_COLUMNS = ("scenario", "trials", "no sacc", "landing err", "aimed", "landed - aimed", "sacc/trial",
                   "mean", "final err")
LANDING_WIDTHS = (12, 6, 7, 22, 22, 14, 12, 5, 10)
LANDING_LEGEND = (
    "the paper's scenario",
    "trials run",
    "trials without a saccade within the window: no landing; left out of the landing columns, counted as 0 "
    "saccades in sacc/trial and at the window in the onset's median",
    "angle between gaze and ball once the eyes settled after the first saccade (SceneTruth), median [95% CI] "
    "(n: trials whose eyes settled)",
    "2-D models: the first command's target (target_deg) to the ball on its frame, the model's aim, median [95% CI]",
    "2-D models: landing error minus aim error, median: robot_sim's execution (camera geometry, the aim)",
    "saccades per trial, every saccade counted, median [95% CI]",
    "their mean",
    "gaze to ball on the trial's last frame, median",
)
MODEL_COLUMNS = ("scenario", "n", "pipeline onset", "no sacc", "model onset", "no sacc", "P - M", "pipeline err",
                 "model err")
MODEL_WIDTHS = (12, 4, 16, 7, 16, 7, 16, 18, 18)


def _deg_ci(d: dict[str, Any] | None, fmt: str = "{:.2f}") -> str:
    """'median [lo, hi] (n)' of a described sample (stats.describe), '-' where it is empty."""
    if not d or not d.get("n") or d.get("median") is None:
        return "-"
    text = fmt.format(d["median"])
    if d.get("ci95"):
        text += " [" + ", ".join(fmt.format(c) for c in d["ci95"]) + "]"
    return text + f" ({d['n']})"


def landing_table(results: list[dict[str, Any]]) -> list[str]:
    """Where the first saccade landed and how many saccades a trial made, with n, medians and CIs; whose
    decision the landing is (the paper model's snap or a 2-D model's own target) heads it."""
    rows = [r for r in results if "landing_error_deg" in r]
    if not rows:
        return []
    whose = sorted({r["landing_is"] for r in rows if r.get("landing_is")})
    lines = ["", "landing and saccades per trial (landing: " + ("; ".join(whose) or "as robot_sim aimed") + "):",
             _row(LANDING_COLUMNS, LANDING_WIDTHS)]
    lines.append("-" * len(lines[-1]))
    for r in rows:
        spt = r.get("saccades_per_trial") or {}
        diff = r.get("landed_minus_aimed_deg") or {}
        cells = (r["scenario"], str(r["trials"]), str(r["trials"] - r["saccades"]),
                 _deg_ci(r["landing_error_deg"]), _deg_ci(r.get("aim_error_deg")),
                 _num(diff, "median", "{:+.2f}"), _deg_ci(spt, "{:g}").rsplit(" (", 1)[0],
                 _num(spt, "mean", "{:.2f}"), _num(r.get("final_error_deg") or {}, "median", "{:.2f}"))
        lines.append(_row(cells, LANDING_WIDTHS))
    lines += ["", "landing columns (degrees):"]
    width = max(len(c) for c in LANDING_COLUMNS)
    lines += [f"  {name:<{width}}  {text}" for name, text in zip(LANDING_COLUMNS, LANDING_LEGEND, strict=True)]
    return lines


def model_alone_table(results: list[dict[str, Any]]) -> list[str]:
    """A 2-D model's pipeline against the field model alone on the same trials (model_alone.py): onsets, their
    paired difference and both landing errors."""
    paired = [r for r in results if (r.get("model_alone") or {}).get("paired")]
    if not paired:
        return []
    lines = ["", "the pipeline against the field model alone on the same trials (2-D: no inputs recorded to replay; "
                 "the protocol with the scene's places; onsets in steps, no saccade counted at the window):",
             _row(MODEL_COLUMNS, MODEL_WIDTHS)]
    lines.append("-" * len(lines[-1]))
    for r in paired:
        m = r["model_alone"]
        on, err = m["onset"], m["landing_error_deg"]
        cells = (r["scenario"], str(on["pipeline"]["n"]), _median_ci(on["pipeline"]), str(on["pipeline"]["censored"]),
                 _median_ci(on["model"]), str(on["model"]["censored"]), _median_ci(m["difference"]),
                 _deg_ci(err["pipeline"]), _deg_ci(err["model"]))
        lines.append(_row(cells, MODEL_WIDTHS))
    lines += ["  P - M: median of the paired onset differences [sign-test 95% CI]; errs: landing error, degrees, "
              "median [95% CI] (n); the model's is its target's distance from the ball"]
    return lines


def _median_ci(d: dict[str, Any] | None) -> str:
    """'median [lo, hi]' of an onset or difference summary, '+' where it lies on censored trials."""
    if not d or not d.get("n"):
        return "-"
    med, ci = d.get("median"), d.get("median_ci95") or d.get("ci95")
    if med is None or (isinstance(med, float) and math.isnan(med)):
        return "-"
    text = f"{med:.0f}" + ("+" if d.get("median_censored") else "")
    if ci and ci[0] is not None and not (isinstance(ci[0], float) and math.isnan(ci[0])):
        text += f" [{ci[0]:.0f}, {ci[1]:.0f}" + ("+]" if d.get("ci_upper_censored") else "]")
    return text


def paired_table(results: list[dict[str, Any]]) -> list[str]:
    """The pipeline against the field model on the same trials, with the stage that explains the difference:
    lines for `table` (none where no scenario was paired)."""
    paired = [r for r in results if (r.get("paired") or {}).get("paired")]
    if not paired:
        return []
    window = sorted({p["paired"]["window"] for p in paired})
    lines = ["", "the pipeline against the field model on the same trials (onset steps; no saccade by the window, "
                 f"{'/'.join(map(str, window))} steps, counted there):", _row(PAIRED_COLUMNS, PAIRED_WIDTHS)]
    lines.append("-" * len(lines[-1]))
    for r in paired:
        p = r["paired"]
        on, diff, pct = p.get("onset", {}), p.get("difference", {}), p.get("paper_percentile", {})
        pipe, model = on.get("pipeline") or {}, on.get("model") or {}
        cells = (r["scenario"], str(pipe.get("n", "-")), _median_ci(pipe), str(pipe.get("censored", "-")),
                 _median_ci(model), str(model.get("censored", "-")),
                 _median_ci(diff.get("pipeline_minus_model")), _median_ci(diff.get("perception_angle")),
                 _median_ci(diff.get("gesture_angles")), _median_ci(diff.get("front_end_timing")),
                 " / ".join(f"{pct[k]['percentile']:.0f}" if k in pct else "-" for k in ("pipeline", "model")))
        lines.append(_row(cells, PAIRED_WIDTHS))
    for r in paired:
        p = r["paired"]
        why = p.get("explained_by")
        left = {k: v for k, v in p.get("replays", {}).get("all_true", {}).items() if k == "not_replayable"}
        extra = (f"; {left['not_replayable']} trial(s) not replayable past the pipeline's saccade (the hand still "
                 "moved), left out of the parts") if left else ""
        if not p.get("protocol_matches_scene", True):
            extra += "; the protocol's places differ from the scene's: T - M carries that too"
        if why:
            lead = ("the difference is mostly" if why.get("shown") else
                    "no paired difference shown (its CI holds 0, or there is none below 6 trials); the largest part is")
            lines.append(f"  {r['scenario']}: {lead} {why['what']} ({why['median']:+.0f} steps)" + extra)
    lines += ["", "paired columns:"]
    width = max(len(c) for c in PAIRED_COLUMNS)
    seen: set[str] = set()
    for name, text in zip(PAIRED_COLUMNS, PAIRED_LEGEND, strict=True):
        if name not in seen:
            lines.append(f"  {name:<{width}}  {text}")
            seen.add(name)
    return lines


def paper_in_ci(r: dict[str, Any]) -> str:
    """One line: whether the paper's onset for this scenario lies in the CI of the median onset measured here."""
    paper, ci, name = r.get("paper_onset_step"), (r.get("onset") or {}).get("ci95"), r["scenario"]
    if paper is None:
        return f"{name}: the paper has no value for it"
    if not ci:
        return f"{name}: paper {paper}; no CI (fewer than 6 trials; more --trials give one)"
    lo, hi = ci
    if lo <= paper <= hi:
        return f"{name}: the paper's {paper} lies in the CI [{lo:.0f}, {hi:.0f}]"
    side = "below" if paper < lo else "above"
    return f"{name}: the paper's {paper} lies outside the CI [{lo:.0f}, {hi:.0f}] ({side} it)"


def _row(cells: tuple[str, ...], widths: tuple[int, ...]) -> str:
    return " ".join(f"{c:<{w}}" if i == 0 else f"{c:>{w}}" for i, (c, w) in enumerate(zip(cells, widths, strict=True)))


def order_ok(results: list[dict[str, Any]]) -> bool | None:
    med = {r["scenario"]: r["onset"].get("median") for r in results}
    if not all(med.get(k) is not None for k in ("object", "congruent", "incongruent")):
        return None
    return bool(med["congruent"] < med["object"] < med["incongruent"])


def to_jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: to_jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [to_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x
