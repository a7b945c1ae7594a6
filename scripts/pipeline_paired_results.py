"""The paired reproduction table, written from a `deixis experiment` run's summary.json into
docs/results/pipeline-paired.md. Run by hand after the experiment:

    MUJOCO_GL=egl .venv/bin/deixis experiment --trials 50 --seed 0 --viewer off --out RUN
    .venv/bin/python scripts/pipeline_paired_results.py RUN/summary.json [--git-state RUN/git.txt]

Several summaries (each with its --git-state, in order) are merged: runs of one seed that share the scenarios
out, e.g. a run stopped after two scenarios and a `--scenarios incongruent` run of the same seed and trials.

Why a generator: the figures must be the run's own, with the commit and the machine that made them, never
typed into a README by hand. `--git-state`: a file with the commit and `git status --porcelain` taken when the
run started (the tree it ran on), where the run was made in a tree with uncommitted changes.
"""

from __future__ import annotations

import argparse
import datetime
import json
from pathlib import Path
from typing import Any

from deixis_lab import provenance
from deixis_lab.cells import summary_cell

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "results" / "pipeline-paired.md"
PARTS = (("perception_angle", "P − O: perception's object angle"),
         ("gesture_angles", "O − T: the gesture networks' pointing angles"),
         ("front_end_timing", "T − M: the front end's timing and strengths"))


def _mc(d: dict[str, Any] | None) -> str:
    """'median [lo, hi]' (deixis_lab.cells), signed where the summary is a difference (it says `positive`)."""
    return summary_cell(d, "{:+.0f}" if d and "positive" in d else "{:.0f}")


def _iqr(o: dict[str, Any] | None) -> str:
    if not o or o.get("q25") is None:
        return "–"
    return f"{o['q25']:.0f}–{o['q75']:.0f} ({o['q75'] - o['q25']:.0f})"


def _range(o: dict[str, Any] | None) -> str:
    return "–" if not o or o.get("min") is None else f"{o['min']:.0f}–{o['max']:.0f}"


def _mostly(p: dict[str, Any]) -> str:
    """The part with the largest median, and whether the paired difference it explains is shown at all."""
    why = p.get("explained_by") or {}
    name = dict(PARTS).get(why.get("component", ""), "–").split(":")[0]
    ci = (p.get("difference", {}).get("pipeline_minus_model") or {}).get("median_ci95") or [None, None]
    shown = None not in ci and (ci[0] > 0 or ci[1] < 0)
    if not why.get("median"):
        return "– (every part's median is 0)"
    return name if shown else f"{name} (no paired difference shown: its CI holds 0)"


def render(summary: dict[str, Any], git: str, machine: str, command: str) -> str:
    rows = [r for r in summary["scenarios"] if (r.get("paired") or {}).get("paired")]
    n = sorted({r["paired"]["trials"] for r in rows})
    out = [
        "# The pipeline paired with the field model",
        "",
        f"Written by scripts/pipeline_paired_results.py from `{command}` "
        f"({'/'.join(map(str, n))} trials per scenario, seed {summary['seed']}, {summary['noise_method']} noise; "
        f"{summary['wall_s']:.0f} s wall). {git}; {machine}. "
        + (f"A partial run: interrupted in {summary.get('interrupted_in')}. " if summary.get("partial") else "")
        + ("Fewer than the ≥ 200 trials per scenario that the paired table's goal asks for." if min(n) < 200
           else ""),
        "",
        *([f"Each trial's scene varied within its scenario (`--vary-scene`, level {summary['vary_scene']:g}: "
           "robot_sim's variation.py, trial k's draw from `default_rng([seed, k, stream])`, independent of the "
           "fields' noise): camera noise, the person's arm and timing, the ball a few px; docs/results/"
           "scene-variation.md shows what it changes. The field model's trials are the same as without it (the "
           "scene is no input of the model).", ""] if summary.get("vary_scene") else []),
        "Pipeline trial k integrates the noise of the field model's trial k (`default_rng([seed, k])`), so each "
        "pipeline trial is paired with the model's on the scenario's protocol (`deixis fields simulate`). Onsets "
        "in model steps (1 step = 1 ms); a trial without a saccade by the window is counted at the window "
        "(censored; the count is shown, '+' marks a figure that lies on such trials). Medians with their "
        "distribution-free 95 % CI (order statistics of Binomial(n, ½)); the paired difference's CI is the sign "
        "test's (order statistics of the differences).",
        "",
        "| scenario | paper (one run) | n | pipeline | no saccade | field model, same trials | no saccade | "
        "pipeline − model, paired | pairs with a censored side | paper's run as percentile: pipeline / model |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        p = r["paired"]
        on, d, pct = p["onset"], p["difference"], p.get("paper_percentile", {})
        pp = " / ".join(f"{pct[k]['percentile']:.0f}" if k in pct else "–" for k in ("pipeline", "model"))
        out.append(f"| {r['scenario']} | {r['paper_onset_step']} | {p['trials']} | {_mc(on['pipeline'])} | "
                   f"{on['pipeline']['censored']} | {_mc(on.get('model'))} | "
                   f"{(on.get('model') or {}).get('censored', '–')} | {_mc(d.get('pipeline_minus_model'))} | "
                   f"{(d.get('pipeline_minus_model') or {}).get('censored_pairs', '–')} | {pp} |")
    out += [
        "",
        "The distributions' spread: quartiles q25–q75 (width) and range of each side, and the paired differences' "
        "signs (pipeline later / same step / earlier than the model on the same trial). The field model's spread "
        "is its noise alone" + (", so a pipeline spread beyond it is the scene's variation read through the front "
                                "end." if summary.get("vary_scene") else "; with one scene per scenario the "
                                "pipeline's is that noise too."),
        "",
        "| scenario | pipeline: IQR (width) | range | field model: IQR (width) | range | +/0/− |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        p = r["paired"]
        on, d = p["onset"], (p["difference"].get("pipeline_minus_model") or {})
        out.append(f"| {r['scenario']} | {_iqr(on['pipeline'])} | {_range(on['pipeline'])} | "
                   f"{_iqr(on.get('model'))} | {_range(on.get('model'))} | "
                   f"{d.get('positive', '–')}/{d.get('zero', '–')}/{d.get('negative', '–')} |")
    out += [
        "",
        "Which stage explains the difference: each trial's recorded inputs (what the fields service integrated) "
        "replayed through the engine alone with the same noise, O with the object's angle set to the scene's "
        "truth, T with every angle set to it (ball; the pointed place), so P − M = (P − O) + (O − T) + (T − M) "
        "trial by trial. Medians of the paired parts [sign-test CI]; a replay past the pipeline's first "
        "saccade holds the last inputs before it (the scene had stopped moving; else the trial is left out).",
        "",
        "| scenario | " + " | ".join(name for _, name in PARTS) + " | mostly | replays (all angles true) |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        p = r["paired"]
        d = p["difference"]
        how = ", ".join(f"{k} {v}" for k, v in sorted(p.get("replays", {}).get("all_true", {}).items()))
        out.append(f"| {r['scenario']} | " + " | ".join(_mc(d.get(k)) for k, _ in PARTS)
                   + f" | {_mostly(p)} | {how} |")
    out += ["", "Replay check (each trial's record through the engine alone gives the bus run's onset): "
            + "; ".join(f"{r['scenario']} {r['replay']['same_onset']}/{r['replay']['checked']}"
                        for r in rows if r.get("replay")) + ".",
            "", f"Written {datetime.date.today().isoformat()}.", ""]
    return "\n".join(out)


SCENARIO_ORDER = ("object", "congruent", "incongruent")


def merge(summaries: list[dict[str, Any]]) -> dict[str, Any]:
    """One summary from runs of the same seed, trials, noise and scene variation that share the scenarios out
    (e.g. a run stopped after two scenarios and a `--scenarios incongruent` run): each scenario from the first
    run that finished it, in the paper's order; wall times added. Trial k of a scenario is the same trial in
    any run of the seed (its noise is `default_rng([seed, k])`), so the rows are those one run would give."""
    first = summaries[0]
    for other in summaries[1:]:
        for key in ("seed", "trials", "vary_scene", "ball_angle_rad", "point_angle_rad"):
            if other.get(key) != first.get(key):
                raise SystemExit(f"the runs differ in {key}: {first.get(key)!r} and {other.get(key)!r}")
    rows: dict[str, dict[str, Any]] = {}
    for summ in summaries:
        for r in summ["scenarios"]:
            rows.setdefault(r["scenario"], r)
    order = sorted(rows, key=lambda n: SCENARIO_ORDER.index(n) if n in SCENARIO_ORDER else len(SCENARIO_ORDER))
    missing = [n for n in SCENARIO_ORDER if n not in rows]
    noise = next((s["noise_method"] for s in summaries if s.get("noise_method")), first.get("noise_method"))
    return {**first, "scenarios": [rows[n] for n in order], "wall_s": sum(s["wall_s"] for s in summaries),
            "noise_method": noise, "partial": bool(missing),
            "interrupted_in": missing[0] if missing else None}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("summary", type=Path, nargs="+",
                    help="the run's summary.json; several: runs of one seed that share the scenarios out (merge)")
    ap.add_argument("--git-state", type=Path, default=None, action="append",
                    help="commit and `git status --porcelain` saved when the run started (one per summary)")
    ap.add_argument("--command", default=None, help="the command that made the run (default: from its figures)")
    ap.add_argument("--out", type=Path, default=OUT, help=f"where to write (default {OUT.relative_to(ROOT)})")
    a = ap.parse_args(argv)
    runs = [json.loads(p.read_text()) for p in a.summary]
    summary = merge(runs) if len(runs) > 1 else runs[0]
    states = a.git_state or []
    if len(runs) > 1:
        git = "; ".join(f"{'/'.join(r['scenario'] for r in run['scenarios']) or 'no scenario'} "
                        f"({run['wall_s']:.0f} s): {_git(states[i] if i < len(states) else None)}"
                        for i, run in enumerate(runs))
    else:
        git = _git(states[0] if states else None)
    vary = summary.get("vary_scene") or 0
    command = a.command or (f"deixis experiment --trials {summary['trials']} --seed {summary['seed']} --viewer off"
                            + (" --vary-scene" + ("" if vary == 1 else f" {vary:g}") if vary else "") + " --out RUN")
    a.out.write_text(render(summary, git, _machine(), command))
    return 0


def _machine() -> str:
    return provenance.machine(load=True)


def _git(state: Path | None) -> str:
    return provenance.commit(state, name_under="")


if __name__ == "__main__":
    raise SystemExit(main())
