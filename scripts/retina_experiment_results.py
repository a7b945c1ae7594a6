"""`deixis experiment --model retina --json` (and the two studies' --json) into a results file.

    python scripts/retina_experiment_results.py --experiment retina.json --landing landing.json \\
        --motion motion.json \\
        --git-state state.txt --load-start 14.4 --load-end 20.1 --command "deixis experiment --model retina ..." \\
        --out docs/results/retina-experiment.md

Why a generator: the figures must be the run's own, with the commit and machine that made them. What it writes:
the paper's three scenarios through the whole pipeline with the 2-D model (reaction times beside the paper's
single runs and beside the field model alone on the same trials), where the first saccade landed (the model's
own error: robot_sim aims at the 2-D target with no snap), split into the model's aim and robot_sim's
execution, saccades per trial, every figure with its n, median and 95 % CI, the trials without a saccade
counted; then where the landing error comes from (the field model alone with each noise source off) and
what the hand's motion does to the pointing scenarios (the field model alone with it in the fovea, as
the protocols and the live driver put it, without it, and in the periphery).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from deixis_lab.cells import summary_cell

sys.path.insert(0, str(Path(__file__).resolve().parent))
import pipeline_paired_results as paired_results  # type: ignore[import-not-found]


def _ci(d: dict[str, Any] | None, fmt: str = "{:.0f}", key: str = "ci95") -> str:
    """'median [lo, hi]' of a summary (`key`, else `median_ci95`), '–' where no trial counted (deixis_lab.cells)."""
    return summary_cell(d if d and d.get("n") else None, fmt, (key, "median_ci95"))


def _pctl(paper: int | None, per_trial: list[dict[str, Any]], window: int) -> str:
    """The paper's single run as a percentile of the trials' first onsets (no saccade counted at the window)."""
    if paper is None or not per_trial:
        return "–"
    x = [r["onset_step"] if r["onset_step"] is not None else window for r in per_trial]
    below, ties = sum(v < paper for v in x), sum(v == paper for v in x)
    return f"{100 * (below + 0.5 * ties) / len(x):.0f}"


def onset_rows(scenarios: list[dict[str, Any]]) -> list[str]:
    out = ["| scenario | paper (one run) | pipeline, median [95 % CI] | without a saccade | 10th–90th percentile | "
           "paper's run as percentile | field model alone, same trials | pipeline − model, paired |",
           "|---|---|---|---|---|---|---|---|"]
    for r in scenarios:
        o, m = r["onset"], r.get("model_alone") or {}
        alone = (m.get("onset") or {}).get("model")
        q = f"{o['q10']:.0f}–{o['q90']:.0f}" if o.get("q10") is not None else "–"
        out.append(f"| {r['scenario']} | {r['paper_onset_step'] or '–'} | {_ci(o)} | {o['censored']} of {o['n']} | "
                   f"{q} | {_pctl(r['paper_onset_step'], r['per_trial'], r['window_steps'])} | "
                   f"{_ci(alone, key='median_ci95') + ' (' + str(alone['censored']) + ' without)' if alone else '–'} | "
                   f"{_ci(m.get('difference'), '{:+.0f}', 'median_ci95') if m.get('paired') else '–'} |")
    return out


def landing_rows(scenarios: list[dict[str, Any]]) -> list[str]:
    out = ["| scenario | trials with a landing | landing error, median [95 % CI] | model's aim (target to ball) | "
           "landed − aimed (robot_sim), median | field model alone, same trials | saccades per trial, median "
           "[95 % CI] (mean) | first saccade to ball / pointed / else |",
           "|---|---|---|---|---|---|---|---|"]
    for r in scenarios:
        m = (r.get("model_alone") or {}).get("landing_error_deg") or {}
        spt, w = r["saccades_per_trial"], r["winners"]
        diff = r.get("landed_minus_aimed_deg") or {}
        out.append(f"| {r['scenario']} | {r['landing_error_deg']['n']} of {r['trials']} | "
                   f"{_ci(r['landing_error_deg'], '{:.2f}°')} | {_ci(r.get('aim_error_deg'), '{:.2f}°')} | "
                   f"{'–' if diff.get('median') is None else format(diff['median'], '+.2f') + '°'} | "
                   f"{_ci(m.get('model'), '{:.2f}°')} | {_ci(spt, '{:g}')} ({spt['mean']:.2f}) | "
                   f"{w.get('ball', 0)} / {w.get('pointed place', 0)} / {w.get('elsewhere', 0)} |")
    return out


def cause_rows(landing: dict[str, Any]) -> list[str]:
    out = ["| ball | setting | saccades | target to ball, median [95 % CI] | 90th percentile | mean offset "
           "(az, el) | spread (az, el) | onset, median |", "|---|---|---|---|---|---|---|---|"]
    for r in landing["rows"]:
        b, s, e = r["bias_deg"], r["sd_deg"], r["error_deg"]
        out.append(f"| {r['protocol']} ({r['ball_deg'][0]:.1f}°, {r['ball_deg'][1]:.1f}°) | {r['setting']} | "
                   f"{r['saccades']} of {r['trials']} | {_ci(e, '{:.2f}°', 'median_ci95')} | "
                   f"{r['error_p90_deg']:.2f}° | {b[0]:+.2f}°, {b[1]:+.2f}° | {s[0]:.2f}°, {s[1]:.2f}° | "
                   f"{r['onset']['median']:.0f} |")
    return out


def noise_share(landing: dict[str, Any]) -> str:
    """One clause per ball: the median target error as shipped and with each field's noise off, from the rows."""
    parts = []
    for ball in dict.fromkeys(r["protocol"] for r in landing["rows"]):
        med = {r["setting"]: r["error_deg"]["median"] for r in landing["rows"] if r["protocol"] == ball}
        off = ", ".join(f"{k} {v:.2f}°" for k, v in med.items() if k != "as shipped")
        parts.append(f"{ball}: {med.get('as shipped', math.nan):.2f}° as shipped, {off}")
    return "; ".join(parts) + (" (medians; q_a is the attention field's noise, IOWA's 0.9, q_s the motor field's: "
                               "a field's noise moves its peak by a fraction of a sample, and a sample is 2°)")


def motion_rows(motion: dict[str, Any]) -> list[str]:
    out = ["| scenario | the hand's motion (hand_motion, steps 101-300) | onset, median [95 % CI] | "
           f"without a saccade | first saccades to the ball (within {motion['ball_tol_deg']:g}°) |",
           "|---|---|---|---|---|"]
    for r in motion["rows"]:
        o = r["onset"]
        out.append(f"| {r['scenario']} | {r['hand_motion_doc']} | {_ci(o, key='median_ci95')} | "
                   f"{o['censored']} of {o['n']} | {r['to_ball']} of {r['saccades']} |")
    return out


def render(summary: dict[str, Any], landing: dict[str, Any] | None, git: str, machine: str, command: str,
           load: tuple[str | None, str | None] = (None, None), motion: dict[str, Any] | None = None,
           figure: str | None = None, note: str = "") -> str:
    sc = summary["scenarios"]
    n = sorted({r["trials"] for r in sc})
    loads = " and ".join(f"{v} at the {k}" for k, v in zip(("start", "end"), load, strict=True) if v)
    loads = f"1-minute load {loads}; " if loads else ""
    out = [
        "# The paper's scenarios through the whole pipeline with the 2-D retina model",
        "",
        f"Written by `scripts/retina_experiment_results.py` from `{command}` ({', '.join(map(str, n))} trials a "
        f"scenario, seed {summary['seed']}, {summary['wall_s']:.0f} s wall; {loads}{machine}). {git}"
        f"{' (every run here: this one and the studies below)' if landing or motion else ''}. Every "
        "service its own process on a Zenoh router, each scenario in lock-step (robot_sim renders frame N+1 only "
        "after the fields integrated frame N), so trial k integrates the noise `default_rng([seed, k])` and the "
        "field model alone on trial k is the pipeline's trial k with the protocol's ideal inputs "
        "(experiment/deixis_experiment/model_alone.py). The ball at −2π/3, 80 px (−8.8°, −15.1°), pointing at "
        "it (congruent) or at −π/6 (incongruent).",
        "",
        "## Reaction times beside the paper's",
        "",
        "Onsets in model steps (1 step = 1 ms): the reset node's onset of each trial's first saccade. A trial "
        "without a saccade within the window (3,000 steps) is counted there (censored): in the median, its CI "
        "and the percentiles, and in the 'without a saccade' column; '+' marks a figure that falls on a "
        "censored trial. The CI is the median's order-statistic interval (distribution-free); the paired "
        "difference's is the sign test's.",
        "",
        *onset_rows(sc),
        "",
        f"Order congruent < object < incongruent (medians): {summary['order_congruent_object_incongruent']}."
        + (f" {note}" if note else ""),
        "",
        "## Where the first saccade landed, and how many saccades a trial made",
        "",
        "The landing error is SceneTruth's angle between gaze and ball once the eyes settled after the first "
        "saccade: the model's own, since robot_sim aims a 2-D command at its target (target_deg) with no snap to "
        "a seen object (the paper model keeps its snap). It splits into the model's aim (the command's target to "
        "the ball on the command's frame, in degrees of azimuth and elevation) and robot_sim's execution "
        "(landed − aimed). A trial without a saccade has no landing: it is left out of the landing columns (n "
        "says how many are in) and counts as 0 saccades. The field model alone's error is its target's "
        "distance from the ball on the same trials.",
        "",
        *landing_rows(sc),
    ]
    if landing is not None:
        out += [
            "",
            "## Where the landing error comes from",
            "",
            f"`python scripts/retina_landing.py --trials {landing['trials']} --json` (seed {landing['seed']}): the "
            "field model alone, the ball straight below the gaze (`below`, the paper model's blind direction) and "
            "at the paper's place (`object`), with the model's parameters as shipped and with each field's noise "
            "set to 0 (`--set`-style overrides; the model file is untouched). What the pipeline adds is the "
            "tables' landed − aimed and the gap to the same trials' field model alone; the read-out adds nothing "
            "(the target is the centroid of the motor field's output; tests/fields/test_figure_retina.py). What "
            "scatters is the model's aim, and which noise scatters it the rows say: " + noise_share(landing) + ".",
            "",
            *cause_rows(landing),
        ]
    if motion is not None:
        pipe = {r["scenario"]: r["onset"] for r in sc}
        said = "; ".join(f"{k} {_ci(v)}" for k, v in pipe.items() if k in {r["scenario"] for r in motion["rows"]})
        out += [
            "",
            "## The pointing scenarios and the hand's motion",
            "",
            f"`python scripts/retina_motion_drive.py --trials {motion['trials']} --json` (seed {motion['seed']}): the "
            "field model alone on each pointing scenario's protocol as it is (the hand's motion, `hand_motion` into "
            "the motion field m, at the hand's place while the hand moves: the fovea's centre, where the hand is "
            "read, as the live driver puts it), without it, and with it 17° out (where the hand is seen once the "
            "eyes are on the ball). Only m's output outside the fovea drives g and inhibits x, so a hand moving "
            "where the eyes look changes nothing and the same motion in the periphery disengages fixation. The "
            "pipeline's onsets above, for comparison: " + said + ". Trial k has the same noise in every row.",
            "",
            *motion_rows(motion),
        ]
    if figure:
        out += ["", f"![the ball straight below the gaze, the field model alone, trial 0]({figure})", "",
                f"`deixis fields simulate --model retina --protocol below --trials 1 --plot {figure}` (same "
                "commit): the ball straight below the gaze, each field as an azimuth × elevation image at steps "
                "100 and 300, at the onset (the fields the target, the red cross, was read from) and at the "
                "offset; the white ring is the object's input, the dashed circle the fovea."]
    out += ["", "Figures of one trial (not committed; the run's `--out`): `figure2_<scenario>.png`, each field's "
                "maximum over elevation per azimuth sample over time (what crosses the bus), and "
                "`figure2d_<scenario>.png`, the same trial's fields as images from the field model alone.", ""]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    a = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    a.add_argument("--experiment", type=Path, required=True, help="`deixis experiment --model retina --json` output")
    a.add_argument("--landing", type=Path, default=None, help="`scripts/retina_landing.py --json` output")
    a.add_argument("--figure", default=None, help="a PNG beside the results file to show (its relative link)")
    a.add_argument("--motion", type=Path, default=None, help="`scripts/retina_motion_drive.py --json` output")
    a.add_argument("--git-state", type=Path, default=None,
                   help="commit and `git status --porcelain` saved when the run started")
    a.add_argument("--load-start", default=None, help="the 1-minute load average when the run started")
    a.add_argument("--load-end", default=None, help="and when it ended")
    a.add_argument("--command", default="deixis experiment --model retina --json", help="the command that ran")
    a.add_argument("--note", default="", help="a paragraph after the reaction times (what the run showed)")
    a.add_argument("--out", type=Path, default=Path("docs/results/retina-experiment.md"))
    args = a.parse_args(argv)
    summary = json.loads(args.experiment.read_text())
    landing = json.loads(args.landing.read_text()) if args.landing else None
    motion = json.loads(args.motion.read_text()) if args.motion else None
    args.out.write_text(render(summary, landing, paired_results._git(args.git_state), paired_results._machine(),
                               args.command, (args.load_start, args.load_end), motion, args.figure, args.note))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
