"""The cueing study of models/cueing.toml (memory trace, sub-threshold pointing inputs, joint CMA-ES fit),
written from the commands' --json output into docs/results/cueing-memory.md. Run by hand after them:

    python -m deixis_lab.cueing.fit --generations 4 --popsize 6 --trials 12 --log fit.jsonl > fit.json
    deixis fields cueing --model cueing --age 5 --hand goes --trials 40 --seed 0 --json > c5_goes.json
    deixis fields simulate --model cueing --protocol-file services/fields/deixis_fields/models/paper.protocol.toml \\
        --protocol object --trials 100 --seed 0 --json > s_object.json
(the cueing runs at ages 5 and 7, the hand going and staying; the scenarios object, congruent, incongruent)
    deixis experiment --task cueing --age 7 --trials 4 --seed 0 --viewer off --json > pipeline_a7.json
(the task through the whole pipeline, the fields running the same model; its own commit and tree: pipeline_git.txt)
    python scripts/cueing_results.py --fit fit.json --fit-log fit.jsonl --cueing c5_goes.json ... \\
        --scenarios s_object.json ... [--pipeline pipeline_a7.json ...] [--git-state git.txt] [--note-file note.md]

The shipped file's inputs (and its closing note, what the run shows) are kept in docs/results/cueing-memory/:
`python scripts/cueing_results.py --from-dir docs/results/cueing-memory` writes it again.

Why a generator: the figures must be the runs' own, with the commit and the machine that made them, never typed
into a README. `--git-state`: a file with the commit and `git status --porcelain` taken when the runs started.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

from deixis_lab.cells import ci_cell

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))  # the sibling generator: its machine line

import pipeline_paired_results as paired_results  # type: ignore[import-not-found]  # noqa: E402

OUT = ROOT / "docs" / "results" / "cueing-memory.md"
PAPER = {"object": 551, "congruent": 284, "incongruent": 807}
sys.path.insert(0, str(ROOT / "services" / "fields"))


def _machine() -> str:
    return paired_results._machine()  # one machine line for every results file


def _git(state: Path | None) -> str:
    if state is not None:
        lines = state.read_text().splitlines()
        dirty = [ln.strip() for ln in lines[1:] if ln.strip()]
        text = f"commit {lines[0][:12]}"
        return text + (f", with uncommitted changes in the tree it ran on ({len(dirty)} files)" if dirty
                       else ", clean tree")
    head = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], capture_output=True, text=True, cwd=ROOT)
    return f"commit {head.stdout.strip()} (at writing; the runs' own state was not given)"


def cueing_table(run: dict[str, Any]) -> list[str]:
    """One design's table: per cue kind and SOA, latency and share congruent / incongruent, the paired effect."""
    by = {(c["kind"], c["soa"], c["congruent"]): c for c in run["cells"]}
    eff = {(e["kind"], e["soa"]): e for e in run["effects"]}
    out = ["| cue | SOA | congruent latency [95 % CI] | share to target % | incongruent latency [95 % CI] | "
           "share % | effect inc − con [95 % CI] | pairs | anticipations |", "|---|---|---|---|---|---|---|---|---|"]
    for kind, soa in dict.fromkeys((c["kind"], c["soa"]) for c in run["cells"]):
        con = by.get((kind, soa, True)) or by[(kind, soa, None)]
        inc = by.get((kind, soa, False))
        e = eff.get((kind, soa))
        antic = con["anticipations"] + (inc["anticipations"] if inc else 0)
        out.append(f"| {kind} | {soa} | {ci_cell(con['latency_median'], con['latency_ci95'])} | "
                   f"{ci_cell(con['share_to_target'], con['share_ci95'], scale=100)} | "
                   f"{ci_cell(inc['latency_median'], inc['latency_ci95']) if inc else ''} | "
                   f"{ci_cell(inc['share_to_target'], inc['share_ci95'], scale=100) if inc else ''} | "
                   f"{ci_cell(e['median'], e['ci95']) if e else ''} | {e['pairs'] if e else ''} | {antic} |")
    checks = "; ".join(f"SOA {s}: " + ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in c.items())
                       for s, c in run["pattern"].items())
    out += ["", f"Rohlfing et al.'s pattern (`cueing.pattern`: dynamic cues, static and against do not): {checks}."]
    return out


def pipeline_section(runs: list[dict[str, Any]], git: str) -> list[str]:
    """The task through the whole pipeline (`deixis experiment --task cueing --json`), beside the field model's
    own protocols on the same cells, trials and noise: what the robot's front end did to each cue."""
    if not runs:
        return []
    out = ["## The cueing task through the whole pipeline", "",
           f"`deixis experiment --task cueing --age A --trials N --seed S --json` ({git}): robot_sim renders each",
           "condition (a fixation mark at the hand, the cue, the target ball at 0.5 s + SOA, the hand going),",
           "perception, features and the shipped gesture networks read it, and the fields run the model above",
           "(`--model cueing`, the paper's live protocol file) in lock-step; half of a cell's trials cued left, half",
           "mirrored, trial k of a side with the field model's noise of trial k, so each pipeline cell has the field",
           "model's own cell (its idealised protocols) on the same trials beside it. Latency and share as above",
           "(the pipeline's first saccade goes to the target when its commanded angle is within 20° of the ball's).",
           ""]
    for run in sorted(runs, key=lambda r: str(r.get("age"))):
        pipe, model = run["pipeline"], run["field_model"]
        by_p = {(c["kind"], c["soa"], c["congruent"]): c for c in pipe["cells"]}
        by_m = {(c["kind"], c["soa"], c["congruent"]): c for c in model["cells"]}
        eff_p = {(e["kind"], e["soa"]): e for e in pipe["effects"]}
        eff_m = {(e["kind"], e["soa"]): e for e in model["effects"]}
        cue: dict[tuple[str, int], dict[str, int]] = {}
        for d in run["conditions"]:
            got = cue.setdefault((d["kind"], d["soa_ms"]), {"frames": 0, "edge": 0, "flow": 0, "edge_on": 0,
                                                              "flow_on": 0, "fix": 0, "fix_said": 0})
            c, f = d["gesture_nets"]["cue"], d["gesture_nets"]["fixation"]
            got["frames"] += c["frames"]
            got["edge"] += c["edge"]
            got["flow"] += c["flow"]
            got["edge_on"] += c["edge_on_cued_side"]
            got["flow_on"] += c["flow_on_motion_side"]
            got["fix"] += f["frames"]
            got["fix_said"] += f["edge"] + f["flow"]
        out += [f"### {run['age']} months, {run['model']} model, {run['trials_per_cell']} trials a cell, seed "
                f"{run['seed']} ({run['wall_s']:.0f} s)", "",
                "| cue | SOA | pipeline: congruent / incongruent latency | pipeline effect [95 % CI] (pairs) | "
                "field model: congruent / incongruent | its effect [95 % CI] (pairs) | to the target, pipeline / "
                "model | the nets during the cue: edge on the cued side / flow on the side moved to |",
                "|---|---|---|---|---|---|---|---|"]
        for kind, soa in dict.fromkeys((c["kind"], c["soa"]) for c in pipe["cells"]):
            keys = [(kind, soa, None)] if kind == "none" else [(kind, soa, True), (kind, soa, False)]

            def lat(by: dict[Any, Any], keys: list[Any] = keys) -> str:
                return " / ".join(ci_cell(by[k]["latency_median"], None) for k in keys if k in by)

            def share(by: dict[Any, Any], keys: list[Any] = keys) -> str:
                hits = sum(round(by[k]["share_to_target"] * by[k]["trials"]) for k in keys
                           if k in by and by[k]["share_to_target"] is not None)
                return f"{hits} of {sum(by[k]['trials'] for k in keys if k in by)}"

            def effect(eff: dict[Any, Any], key: tuple[str, int] = (kind, soa)) -> str:
                e = eff.get(key)
                return f"{ci_cell(e['median'], e['ci95'])} ({e['pairs']})" if e else "–"

            g = cue.get((kind, soa), {})
            n = max(g.get("frames", 0), 1)
            out.append(f"| {kind} | {soa} | {lat(by_p)} | {effect(eff_p)} | {lat(by_m)} | {effect(eff_m)} | "
                       f"{share(by_p)} / {share(by_m)} | {100 * g.get('edge_on', 0) / n:.0f} / "
                       f"{100 * g.get('flow_on', 0) / n:.0f} % of {g.get('frames', 0)} frames |")
        fix = sum(g["fix"] for g in cue.values())
        said = sum(g["fix_said"] for g in cue.values())
        checks = "; ".join(f"SOA {s}: " + ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in c.items())
                           for s, c in pipe["pattern"].items())
        checks_m = "; ".join(f"SOA {s}: " + ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in c.items())
                             for s, c in model["pattern"].items())
        out += ["", f"The networks said something on {said} of the {fix} fixation frames. Rohlfing et al.'s pattern "
                f"through the pipeline: {checks}; the field model alone on the same trials: {checks_m}.", ""]
    return out


def render(fit: dict[str, Any], fit_rows: list[dict[str, Any]], runs: list[dict[str, Any]],
           scenarios: list[dict[str, Any]], git: str, machine: str, note: str,
           pipeline: list[dict[str, Any]] | None = None, pipeline_git: str = "", pipeline_note: str = "") -> str:
    from deixis_lab.cueing.study import BERTENTHAL_2014, CueEffect, bertenthal

    trials = sorted({r["trials"] for r in runs})
    seeds = sorted({r["seed"] for r in runs})
    gens = max((r["generation"] for r in fit_rows), default=0)
    wall = sum(r.get("wall_s", 0.0) for r in fit_rows)
    out = [
        "# Cueing from the fields' own dynamics: a memory trace and sub-threshold pointing inputs",
        "",
        f"Written by scripts/cueing_results.py from the commands' --json output; {git}; {machine}.",
        "",
        "The model is `models/cueing.toml`: the paper model with the edge and flow inputs each below the pointing",
        "field's threshold (only their coincidence ignites a peak in `ptr`) and a memory trace over `ptr`",
        "(COSIVINA's MemoryTrace: built where f(ptr) > 0.5, decayed elsewhere while `ptr` holds a peak, held while",
        "it holds none) fed back into `ptr` as a preshape (`c_mem`). The held-input transforms (`--gate-edge-ms`,",
        "`--trace-ms`) play no part: where the hand goes, the cue outlasts it only through the trace.",
        "",
        "## The fit (`python -m deixis_lab.cueing.fit`, CMA-ES)",
        "",
        f"{len(fit_rows)} candidates: the start, then {gens} generations of CMA-ES, each candidate on "
        f"{fit.get('trials', '?')} trials a scenario and a cueing cell (seed {fit.get('seed', '?')}: the same noise "
        f"for every candidate); {wall / 60:.0f} minutes of candidate time on the machine above. Small on purpose "
        "(the 2 CPUs are shared",
        "with other engineers' jobs): the fit's trials a cell are few, so its losses are noisy and its end is a",
        "candidate, re-measured below on other seeds and more trials.",
        "",
        f"Loss at the end {fit['loss']:.3f} (scenarios {fit['scenario_loss']:.3f}, cueing {fit['cue_loss']:.3f}, "
        f"target alone {fit.get('latency_loss') or 0:.3f}, structure {fit.get('structure_loss') or 0:.3f}); start "
        f"{fit_rows[0]['loss']:.3f}." if fit_rows else "",
        "",
        "| parameter | start | fitted |",
        "|---|---|---|",
    ]
    start = fit_rows[0]["params"] if fit_rows else {}
    out += [f"| {k} | {start.get(k, float('nan')):.4g} | {v:.4g} |" for k, v in fit["params"].items()]
    peaks = fit.get("peaks") or {}
    if peaks:
        out += ["", "The pointing field's highest activation with noise off at the fitted point (structure_loss "
                "asks < −0.5 alone, > 0.5 together): " + ", ".join(f"{k} {v:.2f}" for k, v in peaks.items()) + "."]
    out += ["", "## The paper's three scenarios (10 months)", "",
            "| scenario | paper | median onset [95 % CI] | trials (saccades) | share near the ball |",
            "|---|---|---|---|---|"]
    for s in scenarios:
        o = s["onset"]
        out.append(f"| {s['protocol']} | {PAPER.get(s['protocol'], '–')} | {ci_cell(o['median'], o['median_ci95'])} | "
                   f"{s['trials']} ({s['saccades']}) | {s['share_near_target'] * 100:.0f} % |")
    if scenarios:
        out += ["", f"(`deixis fields simulate --model cueing --protocol-file .../paper.protocol.toml`, seed "
                f"{scenarios[0]['seed']}, {scenarios[0]['noise_method']} noise.)"]
    out += ["", "## The cueing table (the fitted model)", "",
            f"`deixis fields cueing --model cueing --age A --hand H --trials {'/'.join(map(str, trials))} --seed "
            f"{'/'.join(map(str, seeds))} --json`; latency = first saccade onset − target onset (steps = ms), of",
            "first saccades that land on the target; share = of first saccades after the target; effect =",
            "incongruent − congruent latency, paired trial by trial (the same noise), median with its",
            "order-statistic 95 % CI; anticipations = first saccades before the target (both cells).", ""]
    effects: dict[str, list[CueEffect]] = {}
    for run in sorted(runs, key=lambda r: (r["age"], r["hand"])):
        out += [f"### {run['age']} months, the hand {run['hand']}", ""]
        out += cueing_table(run)
        out.append("")
        if run["hand"] == "goes":
            effects[run["age"]] = [CueEffect(e["kind"], e["soa"], e["pairs"],
                                             math.nan if e["median"] is None else e["median"],
                                             tuple(math.nan if c is None else c for c in e["ci95"]),  # type: ignore[arg-type]
                                             math.nan if e["difference_of_medians"] is None
                                             else e["difference_of_medians"]) for e in run["effects"]]
    rows = bertenthal(effects)
    out += ["## Bertenthal, Boyer & Harding (2014): the model's prediction beside the published pattern", "",
            "Bertenthal, B. I., Boyer, T. W., & Harding, S. (2014). When do infants begin to follow a point?",
            "Developmental Psychology, 50(8), 2036–2048, doi:10.1037/a0037152. Found: the abstract (ERIC",
            "EJ1051731, the publisher's and Georgia Southern's pages). 4- and 6-month-olds, spatial cueing,",
            "Experiment 1 at SOA 500 ms, Experiment 2 at 100 ms: the younger infants shifted attention the cued way",
            "for a pointing gesture (and for a same-shaped foil) at both SOAs; the older ones only for the pointing",
            "gesture, and only at 100 ms. **The published latencies and effect sizes were not found**, so the",
            "comparison is of that pattern alone. Design assumed: the model's cueing protocols (the hand goes as the",
            "target comes, the target 60° left or right), the infants' 4 and 6 months as the model's 5 and 7",
            "(as for Rohlfing et al.'s 4.5 and 6.5), the gesture as the model's `dynamic` cue; `static` beside it",
            "in case the gesture was a still hand. The foil has no counterpart in the model (it has no shape",
            "channel). The model was not fitted to this study: the prediction is the jointly fitted model's.", "",
            "| infants | model | SOA | cue | published: cues | model effect [95 % CI] (pairs) | model cues | agrees |",
            "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['infants_months']} mo | {r['model_months']} mo | {r['soa']} | {r['kind']} | "
                   f"{'yes' if r['published_cues'] else 'no'} | {ci_cell(r['effect'], r['ci95'])} ({r['pairs']}) | "
                   f"{'yes' if r['model_cues'] else 'no'} | {'yes' if r['agrees'] else '**no**'} |")
    n_dyn = [r for r in rows if r["kind"] == "dynamic"]
    published = ", ".join(f"{a} mo SOA {s}: " + ("cues" if v else "no cue") for (a, s), v in BERTENTHAL_2014.items())
    out += ["", f"`dynamic` agrees with the published pattern in {sum(r['agrees'] for r in n_dyn)} of "
            f"{len(n_dyn)} (age, SOA) cells (published: {published})."]
    if note:
        out += ["", note]
    out += ["", *pipeline_section(pipeline or [], pipeline_git)]
    if pipeline_note:
        out += ["", pipeline_note]
    return "\n".join(out).rstrip("\n").replace("\n\n\n", "\n\n") + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--from-dir", type=Path, default=None,
                    help="take every input from this folder: fit.json, fit.jsonl, c*.json, s_*.json, git.txt, note.md")
    ap.add_argument("--fit", type=Path, help="cueing_fit's summary JSON (its stdout)")
    ap.add_argument("--fit-log", type=Path, help="cueing_fit's --log JSONL")
    ap.add_argument("--cueing", nargs="+", default=[], type=Path, help="`deixis fields cueing --json` outputs")
    ap.add_argument("--scenarios", nargs="*", default=[], type=Path, help="`deixis fields simulate --json` outputs")
    ap.add_argument("--pipeline", nargs="*", default=[], type=Path,
                    help="`deixis experiment --task cueing --json` outputs (the task through the whole pipeline)")
    ap.add_argument("--pipeline-git-state", type=Path, default=None, help="the pipeline runs' commit and tree")
    ap.add_argument("--pipeline-note-file", type=Path, default=None, help="what the pipeline runs show, markdown")
    ap.add_argument("--git-state", type=Path, default=None)
    ap.add_argument("--note-file", type=Path, default=None, help="a closing section (what the run shows), markdown")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    if args.from_dir is not None:
        d = args.from_dir
        args.fit, args.fit_log = d / "fit.json", d / "fit.jsonl"
        args.cueing, args.scenarios = sorted(d.glob("c*.json")), sorted(d.glob("s_*.json"))
        args.git_state = d / "git.txt" if (d / "git.txt").exists() else None
        args.note_file = d / "note.md" if (d / "note.md").exists() else None
        args.pipeline = sorted(d.glob("pipeline_a*.json"))
        args.pipeline_git_state = d / "pipeline_git.txt" if (d / "pipeline_git.txt").exists() else None
        args.pipeline_note_file = d / "pipeline_note.md" if (d / "pipeline_note.md").exists() else None
    if args.fit is None or args.fit_log is None or not args.cueing:
        ap.error("--fit, --fit-log and --cueing are needed (or --from-dir)")
    fit = json.loads(args.fit.read_text())
    rows = [json.loads(ln) for ln in args.fit_log.read_text().splitlines() if ln.strip()]
    runs = [json.loads(p.read_text()) for p in args.cueing]
    scen = [json.loads(p.read_text()) for p in args.scenarios]
    note = args.note_file.read_text().strip() if args.note_file else ""
    pipeline = [json.loads(p.read_text()) for p in args.pipeline]
    pipeline_git = _git(args.pipeline_git_state) if pipeline else ""
    pipeline_note = args.pipeline_note_file.read_text().strip() if args.pipeline_note_file else ""
    args.out.write_text(render(fit, rows, runs, scen, _git(args.git_state), _machine(), note, pipeline, pipeline_git,
                               pipeline_note))
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
