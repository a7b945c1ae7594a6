"""The paired reproduction table, written from a `deixis experiment` run's summary.json into
docs/results/pipeline-paired.md. Run by hand after the experiment:

    MUJOCO_GL=egl .venv/bin/deixis experiment --trials 50 --seed 0 --viewer off --out RUN
    .venv/bin/python scripts/pipeline_paired_results.py RUN/summary.json [--git-state RUN/git.txt]

Why a generator: the figures must be the run's own, with the commit and the machine that made them, never
typed into a README by hand. `--git-state`: a file with the commit and `git status --porcelain` taken when the
run started (the tree it ran on), where the run was made in a tree with uncommitted changes.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "results" / "pipeline-paired.md"
PARTS = (("perception_angle", "P − O: perception's object angle"),
         ("gesture_angles", "O − T: the gesture networks' pointing angles"),
         ("front_end_timing", "T − M: the front end's timing and strengths"))


def _mc(d: dict[str, Any] | None) -> str:
    """'median [lo, hi]' with '+' where it lies on censored trials; '–' where there is none."""
    if not d or d.get("median") is None:
        return "–"
    text = f"{d['median']:+.0f}" if "positive" in d else f"{d['median']:.0f}"
    text += "+" if d.get("median_censored") else ""
    ci = d.get("median_ci95") or d.get("ci95")
    if ci and ci[0] is not None:
        lo, hi = (f"{c:+.0f}" if "positive" in d else f"{c:.0f}" for c in ci)
        text += f" [{lo}, {hi}{'+' if d.get('ci_upper_censored') else ''}]"
    return text


def _mostly(p: dict[str, Any]) -> str:
    """The part with the largest median, and whether the paired difference it explains is shown at all."""
    why = p.get("explained_by") or {}
    name = dict(PARTS).get(why.get("component", ""), "–").split(":")[0]
    ci = (p.get("difference", {}).get("pipeline_minus_model") or {}).get("median_ci95") or [None, None]
    shown = None not in ci and (ci[0] > 0 or ci[1] < 0)
    if not why.get("median"):
        return "– (every part's median is 0)"
    return name if shown else f"{name} (no paired difference shown: its CI holds 0)"


def _machine() -> str:
    cpu = next((ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
                if ln.startswith("model name")), platform.processor() or "unknown CPU") \
        if Path("/proc/cpuinfo").exists() else platform.processor()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{platform.system()} {platform.machine()}, {cpu}, {os.cpu_count()} cores (load {load:.1f} at writing)"


def _git(state: Path | None) -> str:
    if state is not None:
        lines = state.read_text().splitlines()
        dirty = [ln.strip() for ln in lines[1:] if ln.strip()]
        text = f"commit {lines[0][:12]}"
        return text + (f", with uncommitted changes in the tree it ran on ({len(dirty)} files: "
                       f"{', '.join(d.split()[-1] for d in dirty)})" if dirty else ", clean tree")
    head = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], capture_output=True, text=True, cwd=ROOT)
    return f"commit {head.stdout.strip()} (at writing; the run's own state was not given)"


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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("summary", type=Path, help="the run's summary.json")
    ap.add_argument("--git-state", type=Path, default=None,
                    help="commit and `git status --porcelain` saved when the run started")
    ap.add_argument("--command", default=None, help="the command that made the run (default: from its figures)")
    ap.add_argument("--out", type=Path, default=OUT, help=f"where to write (default {OUT.relative_to(ROOT)})")
    a = ap.parse_args(argv)
    summary = json.loads(a.summary.read_text())
    command = a.command or (f"deixis experiment --trials {summary['trials']} --seed {summary['seed']} "
                            "--viewer off --out RUN")
    a.out.write_text(render(summary, _git(a.git_state), _machine(), command))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
