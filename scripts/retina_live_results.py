"""`deixis bench live --json --models paper,retina --phases scenario,two_objects,places` runs into a results file.

    python scripts/retina_live_results.py "first=run1.json" "second=run2.json" --out docs/results/retina-live.md \\
        --note "..." --alone "before=alone-before.json" --alone "now=alone-now.json"

Every figure of the live goals for the 2-D model beside the paper model's, from one run: congruent (share of
frames on the ball after the first fixation, final gaze error, saccades per trial), the ball at each place
(share on it), two_objects (share on the object pointed at now, second gesture followed), each with the
machine's 1-minute load average at the start and end of its window, the run's commit and the machine. `--alone`:
`scripts/retina_two_objects.py --json` runs (the model alone on the two-object timeline, a landing lag put back),
the evidence for the mechanism that a loaded live run cannot give.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
from pathlib import Path
from typing import Any

from deixis_lab import provenance

GOALS = {"congruent_on_ball": 0.95, "final_error_deg": 2.0, "saccades_per_trial": 1.1, "place_on_ball": 0.90,
         "two_objects_on_pointed": 0.85, "second_gesture_followed": 0.95}


def pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.1f} %"


def load(ph: dict[str, Any]) -> str:
    lo = ph.get("load_avg_1m")
    return "–" if not lo else f"{lo[0]:.0f}–{lo[1]:.0f}"


def mark(ok: bool | None) -> str:
    return "–" if ok is None else ("yes" if ok else "**no**")


def model_rows(run: str, name: str, phases: dict[str, Any]) -> list[str]:
    out = []
    sc = phases.get("scenario", {})
    if sc.get("run"):
        on = sc["on_ball_share_after_first_fixation"]
        err = sc["final_gaze_error_deg"]["median"]
        sac = sc["saccades_per_trial"]["mean"]
        out += [f"| {run} | {name} | congruent: frames on the ball after the first fixation | {pct(on)} | ≥ 95 % | "
                f"{mark(None if on is None else on >= GOALS['congruent_on_ball'])} | {sc['trials']} | {load(sc)} |",
                f"| {run} | {name} | congruent: final gaze error (median) | "
                f"{'–' if err is None else f'{err:.2f}°'} | ≤ 2° | "
                f"{mark(None if err is None else err <= GOALS['final_error_deg'])} | {sc['trials']} | {load(sc)} |",
                f"| {run} | {name} | congruent: saccades per trial (mean) | "
                f"{'–' if sac is None else f'{sac:.2f}'} | ≤ 1.1 | "
                f"{mark(None if sac is None else sac <= GOALS['saccades_per_trial'])} | {sc['trials']} | "
                f"{load(sc)} |"]
    two = phases.get("two_objects", {})
    if two.get("run"):
        on = two.get("on_pointed_share")
        n = two["trials"]
        followed = two.get("followed_second_gesture")
        share = followed / n if n and followed is not None else None
        out += [f"| {run} | {name} | two_objects: frames on the object pointed at now | {pct(on)} | ≥ 85 % | "
                f"{mark(None if on is None else on >= GOALS['two_objects_on_pointed'])} | {n} | {load(two)} |",
                f"| {run} | {name} | two_objects: second gesture followed | {followed} of {n} ({pct(share)}) | "
                f"≥ 95 % | "
                f"{mark(None if share is None else share >= GOALS['second_gesture_followed'])} | {n} | "
                f"{load(two)} |"]
    return out


def place_rows(run: str, name: str, phases: dict[str, Any]) -> list[str]:
    pl = phases.get("places", {})
    rows = []
    for r in pl.get("places", []):
        on = r["on_ball_share_after_first_fixation"]
        err = r["final_gaze_error_deg"]["median"]
        right, down = r["px_from_centre"]
        rows.append(f"| {run} | {name} | ({right:g}, {down:g}) | {r['trials']} | {r['trials_reaching_the_ball']} | "
                    f"{pct(on)} | "
                    f"{mark(None if on is None else on >= GOALS['place_on_ball'])} | "
                    f"{r['saccades_per_trial']['mean'] if r['saccades_per_trial']['mean'] is not None else '–'} | "
                    f"{'–' if err is None else f'{err:.2f}°'} | {load(r)} |")
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", metavar="LABEL=FILE", help="a labelled `deixis bench live --json --models ...` "
                                                                  "output")
    ap.add_argument("--out", required=True, help="the results file to write")
    ap.add_argument("--note", default="", help="a paragraph on how the run was made")
    ap.add_argument("--alone", action="append", default=[], metavar="LABEL=FILE",
                    help="a labelled `scripts/retina_two_objects.py --json` output (the model alone)")
    ap.add_argument("--alone-note", default="", help="a paragraph on the model-alone runs")
    a = ap.parse_args(argv)
    runs = {label: json.loads(Path(path).read_text()) for label, _, path in (r.partition("=") for r in a.runs)}
    cpu = provenance.cpu()
    goals = ["| run | model | figure | measured | goal | met | trials | load (1 min, start–end) |",
             "|---|---|---|---|---|---|---|---|"]
    places = ["| run | model | ball (right, down px from the centre) | trials | reached | on the ball | ≥ 90 % | "
              "saccades/trial | final error | load |", "|---|---|---|---|---|---|---|---|---|---|"]
    summary, made = [], []
    for label, data in runs.items():
        models = data["models"]
        made.append(f"{label}: `--models {','.join(models)}` at commit {data.get('commit', '?')}, "
                    f"{data.get('seconds_per_phase', '?')} s per phase, phases "
                    f"{', '.join(next(iter(models.values()))['phases'])}")
        for name, run in models.items():
            goals += model_rows(label, name, run["phases"])
            places += place_rows(label, name, run["phases"])
            summary += run_summary(label, name, run, data)
    text = "\n".join([
        "# The retina model live, beside the paper model", "",
        f"Written by `scripts/retina_live_results.py` from `deixis bench live --json` runs on {cpu}, "
        f"{os.cpu_count()} cores, Python {platform.python_version()} ({'; '.join(made)}); robot_sim at 30 fps in "
        "real time, judged from the bench's own bus client (SceneTruth's gaze to the ball, every SaccadeCommand). "
        "The load column is the machine's 1-minute load average at the start and end of each figure's window: "
        "figures measured at a load far above the core count are pessimistic (real time sheds frames, and a 2-D "
        "step costs more than a 1-D one).", "",
        a.note, "",
        "## The goals", "", *goals, "",
        "## The ball at each place (scenario congruent)", "",
        "The places are pixels from the image centre of a 240-px-high image (robot_sim scales them with the "
        "height): straight below the gaze at 40, 80 and 89.5 px (the last 30 px from the bottom edge), 30 px from "
        "the left and the right edge, the paper's place (-2pi/3, 80 px) and its mirror image, and places between; "
        "robot_sim started afresh at each, the other services kept running.", "",
        *places, "", *summary, "",
        *alone_section([(label, json.loads(Path(path).read_text()))
                        for label, _, path in (r.partition("=") for r in a.alone)], a.alone_note),
    ])
    Path(a.out).write_text(text)
    return 0


def alone_section(runs: list[tuple[str, dict[str, Any]]], note: str) -> list[str]:
    """The model alone on the two-object timeline: per model file and landing lag, the trials that left the first
    ball before the hand turned, the share on the object pointed at now, the second gesture followed."""
    if not runs:
        return []
    rows = ["| run | model file | commit | landing lag | trials | left the pointed ball early | on the object pointed "
            "at now | second gesture followed | saccades/trial | second saccade (median s) | load |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, d in runs:
        lo = d.get("load_avg_1m") or [None, None]
        for lag, r in d["lags"].items():
            second = sorted(c["t_s"] for t in r["per_trial"] for c in t["commands"][1:2])
            med = f"{second[len(second) // 2]:.2f}" if second else "–"
            rows.append(f"| {label} | {d.get('model', 'retina')} | {d.get('commit', '?')} | {lag} s | {r['trials']} | "
                        f"{r['left_first_early']} | {pct(r['on_pointed_share'])} | {r['followed']} of {r['trials']} | "
                        f"{r['saccades_per_trial']:.2f} | {med} | "
                        f"{'–' if lo[0] is None else f'{lo[0]:.0f}–{lo[1]:.0f}'} |")
    return ["## The model alone on the two-object timeline", "",
            "    python scripts/retina_two_objects.py --model FILE --lags 0.1,0.4 --trials N --json", "",
            note, "", *rows, ""]


def run_summary(label: str, name: str, run: dict[str, Any], data: dict[str, Any]) -> list[str]:
    """The pace robot_sim kept in each phase, and how many places met the goal."""
    out = []
    for ph_name in ("scenario", "two_objects"):
        ph = run["phases"].get(ph_name, {})
        if ph.get("run") and ph.get("wall_s"):
            pace = ph["frames"] / float(data.get("fps", 30.0)) / ph["wall_s"]
            out.append(f"- {label}, {name}, {ph_name}: robot_sim's sim time ran at {pace:.2f} of real time "
                       f"({ph['frames']} frames of complete trials in {ph['wall_s']:.0f} s)")
    pl = run["phases"].get("places", {})
    if pl.get("places"):
        met = sum(bool(r["on_ball_goal_met"]) for r in pl["places"])
        out.append(f"- {label}, {name}: {met} of {len(pl['places'])} places at ≥ 90 % on the ball")
    return out


if __name__ == "__main__":
    raise SystemExit(main())
