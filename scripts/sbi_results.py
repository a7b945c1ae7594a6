"""What the paper's three runs pin down, written from `deixis fields infer --json` outputs into
docs/results/sbi-paper-model.md. Run by hand after the inference runs:

    .venv/bin/deixis fields infer --simulations 2000 --cache single.jsonl --plot docs/results/sbi-single.png \\
        --json > single.json
    .venv/bin/deixis fields infer --summary distribution --trials 10 --simulations 200 --cache dist.jsonl \\
        --plot docs/results/sbi-distribution.png --json > dist.json
    .venv/bin/python scripts/sbi_results.py single.json dist.json [--git-state simulations=git.txt] [--notes N.md]

The first file is the main result (the paper's three onsets); every further one is a contrast (another budget,
or the distribution summary). Why a generator: the figures must be the runs' own, with the commit and the
machine that made them, never typed in by hand. `--git-state`: the commit and `git status --porcelain` taken
when the runs started, where they ran in a tree with uncommitted changes.
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))  # the sibling generator: its machine line

import pipeline_paired_results as paired_results  # type: ignore[import-not-found]  # noqa: E402

from deixis_lab import provenance  # noqa: E402

OUT = ROOT / "docs" / "results" / "sbi-paper-model.md"
WHAT = {"c_pa": "perception → attention gain", "tau_r": "pointing field's time constant",
        "a_pointing": "each pointing Gaussian's strength", "c_ra_exc": "pointing → attention excitation",
        "c_ra_gi": "pointing → attention global inhibition"}


def _machine() -> str:
    return paired_results._machine()  # one machine line for every results file


def _seconds(r: dict[str, Any]) -> str:
    s = r.get("seconds_per_simulation")
    return "time a simulation not kept" if s is None else f"{s:.2f} s a simulation"


def _label(r: dict[str, Any]) -> str:
    x = "one trial a scenario" if r["summary"] == "single" else \
        f"median, IQR, saccade share of {r['trials_per_scenario']} trials a scenario"
    return ("control, x shuffled across simulations: " if r.get("null") else "") + \
        f"{r['summary']}, {r['simulations']} simulations ({x})"


def _verdict(r: dict[str, Any], k: str) -> str:
    """On the lower of NPE's contraction and the rejection check's: a flow can contract where x says nothing."""
    c = min(r["posterior"][k]["contraction"], r.get("rejection_contraction", {}).get(k, 1.0))
    return "pinned" if c >= 0.5 else "free" if c < 0.2 else "partly"


def _table(r: dict[str, Any]) -> list[str]:
    out = ["| parameter | prior (log-uniform) | calibrated | posterior median | 90% interval | contraction at x_o "
           "| rejection at x_o | mean contraction, held out | held-out 90% coverage | verdict |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    rej = r.get("rejection_contraction", {})
    for k, d in r["posterior"].items():
        out.append(f"| `{k}` ({WHAT.get(k, '')}) | {d['prior'][0]:.4g}–{d['prior'][1]:.4g} | {r['calibrated'][k]:.4g} "
                   f"| {d['median']:.4g} | {d['q05']:.4g}–{d['q95']:.4g} | {d['contraction']:.2f} "
                   f"| {rej.get(k, float('nan')):.2f} | {r['held_out_contraction'][k]:.2f} "
                   f"| {r['held_out_coverage90'][k]:.2f} | {_verdict(r, k)} |")
    return out


def _pairs(r: dict[str, Any], at_least: float = 0.3) -> str:
    names, c = list(r["posterior"]), r["correlation_log"]
    pairs = [(abs(c[i][j]), names[i], names[j], c[i][j]) for i in range(len(names)) for j in range(i + 1, len(names))
             if abs(c[i][j]) >= at_least]
    if not pairs:
        return f"no pair of log-parameters correlates by |r| ≥ {at_least} in the posterior"
    return "; ".join(f"`{a}`–`{b}` r = {v:+.2f}" for _, a, b, v in sorted(pairs, reverse=True))


def render(runs: list[dict[str, Any]], git: str, machine: str, notes: str = "") -> str:
    main = runs[0]
    by = {v: [k for k in main["posterior"] if _verdict(main, k) == v] for v in ("pinned", "partly", "free")}
    out = [
        "# What the paper's three runs pin down: simulation-based inference of the paper model",
        "",
        "Written by `scripts/sbi_results.py` from `deixis fields infer --json` (services/fields/deixis_fields/"
        "inference.py: its docstring says why these parameters, this prior and this observation). Neural posterior "
        "estimation (sbi 0.28.0, a masked autoregressive flow) over the logs of five of the calibration's free "
        "parameters, each log-uniform within a factor of "
        f"{main['factor']:g} either way of its calibrated value; the IOWA elements and the other parameters as "
        "shipped. Contraction = 1 − posterior variance / prior variance in that log space (1: pinned to a point, "
        "0: the prior back). Verdicts, on the lower of NPE's contraction at x_o and the rejection check's: "
        "pinned ≥ 0.5 > partly ≥ 0.2 > free. 'Held out': the mean over simulations "
        "kept out of training, x drawn from the prior: what such data pin on average, not at one lucky x; "
        "'coverage': how often their true value fell in the 90% interval (≈ 0.9 where the posterior is honest, "
        "lower where it is over-confident). 'Rejection': the contraction of the nearest 5% of the simulations to x_o "
        "(z-scored x, no network), a cross-check that errs the other way (its wide acceptance region lets prior "
        "mass back in).",
        "",
        f"Runs: {git}; {machine}; written {datetime.datetime.now(datetime.UTC).strftime('%Y-%m-%d %H:%M UTC')}.",
        "",
        f"## The paper's three runs (x_o = {main['observed']['object']:g} / {main['observed']['congruent']:g} / "
        f"{main['observed']['incongruent']:g} steps)",
        "",
        f"{_label(main)}; command `{main.get('command')}`; {_seconds(main)} "
        f"(three trials) on this shared machine; {100 * (main['censored_share'] or 0):.1f}% of the simulated "
        "trials had no saccade in the window (censored at 3000).",
        "",
        *_table(main),
        "",
        f"Pinned by the three runs: {', '.join(f'`{k}`' for k in by['pinned']) or 'none'}; partly: "
        f"{', '.join(f'`{k}`' for k in by['partly']) or 'none'}; left free: "
        f"{', '.join(f'`{k}`' for k in by['free']) or 'none'}. Trade-offs in the posterior: {_pairs(main)}.",
        "",
        f"![pair plot, the paper's runs]({Path(main['plot']).name})" if main.get("plot") else "",
        "",
    ]
    if len(runs) > 1:
        names = list(main["posterior"])
        out += ["## Contrast: budget and what a distribution would pin down", "",
                "The distribution summary has no data: its x_o is the model itself at the calibrated values on "
                "trials no simulation drew (an identifiability check: what N trials a scenario would pin if the "
                "model were right). Compare the held-out columns (x drawn from the prior, not one x_o) before "
                "the x_o ones.", "",
                "| run | " + " | ".join(f"`{k}` at x_o / held out" for k in names) + " |",
                "|---|" + "---|" * len(names)]
        for r in runs:
            cells = [f"{r['posterior'][k]['contraction']:.2f} / {r['held_out_contraction'][k]:.2f}" for k in names]
            out.append(f"| {_label(r)} | " + " | ".join(cells) + " |")
        out.append("")
        for r in runs[1:]:
            out += [f"### {_label(r)}", "", f"Command `{r.get('command')}`; x_o {r['observed']}; "
                    f"{_seconds(r)}.", "", *_table(r), "",
                    f"Trade-offs: {_pairs(r)}.", ""]
            if r.get("plot"):
                out += [f"![pair plot, {r['summary']}]({Path(r['plot']).name})", ""]
    if notes:
        out += ["## Reading (the author's, at writing)", "", notes.strip(), ""]
    return "\n".join(out).rstrip() + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path, help="`deixis fields infer --json` outputs, the main one first")
    ap.add_argument("--git-state", action="append", default=[], metavar="[LABEL=]FILE",
                    help="the commit and `git status --porcelain` a step ran at (repeatable: simulations=A "
                         "training=B)")
    ap.add_argument("--notes", type=Path, default=None, help="a markdown file: the author's reading, verbatim")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    runs = [json.loads(p.read_text()) for p in args.runs]
    states = [s.partition("=") if "=" in s else ("", "", s) for s in args.git_state]
    git = "; ".join(f"{label + ' at ' if label else ''}{_git(Path(f))}" for label, _, f in states) or _git(None)
    notes = args.notes.read_text() if args.notes else ""
    args.out.write_text(render(runs, git, _machine(), notes))
    print(args.out)


def _git(state: Path | None) -> str:
    """The commit a run ran at; of its tree's uncommitted files those of the fields package by name (they could
    change its numbers)."""
    return provenance.commit(state, name_under="services/fields/")


if __name__ == "__main__":
    main()
