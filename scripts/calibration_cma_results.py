"""Two calibration logs side by side (CMA-ES against the (1+1)-ES it replaced), into a results file.

    python scripts/calibration_cma_results.py --out docs/results/calibration-cma.md --note "..." \\
        "(1+1)-ES=es.jsonl" "CMA-ES=cma.jsonl"

Each log is `python -m deixis_lab.fields.calibration --log FILE` (one JSON line per scored candidate, the start
first). Rows: the best loss so far after a number of evaluations; then, per log, the evaluations it took to
reach the loss that every log reached (the worst of their final bests), its final best and that candidate's
scenario medians. The commit and machine are this checkout's and this machine's unless --commit says otherwise.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
from pathlib import Path

from deixis_lab import provenance

CHECKPOINTS = (1, 5, 10, 15, 20, 25, 30, 35, 40, 45, 50, 60, 80, 100)
THRESHOLDS = (0.5, 0.3, 0.2, 0.1, 0.07, 0.05, 0.03, 0.02, 0.01)


def _best_so_far(lines: list[dict]) -> list[float]:
    out, best = [], math.inf
    for x in lines:
        best = min(best, x["loss"])
        out.append(best)
    return out


def _validate(runs: dict[str, list[dict]], trials: int, seed: int, ray: str | None) -> dict[str, str]:
    """Each fit's best candidate scored on fresh noise (another seed, more trials): loss and medians."""
    from deixis_fields.executor import Executor
    from deixis_fields.spec import ModelSpec, ProtocolSpec
    from deixis_lab.fields.calibration import evaluate_many, loss

    models = []
    for lines in runs.values():
        m = ModelSpec.load("paper")
        for k, v in min(lines, key=lambda x: x["loss"])["params"].items():
            m.set_param(k, v)
        models.append(m)
    with Executor(ray) as ex:
        scores = evaluate_many(models, ProtocolSpec.load("paper"), trials, seed, ex, chunk=max(1, trials // 2))
    return {label: f"{loss(s):.4f}, " + " / ".join(f"{s[k]['median']:.0f}" for k in ("object", "congruent",
                                                                                      "incongruent"))
            for label, s in zip(runs, scores, strict=True)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("logs", nargs="+", metavar="LABEL=FILE")
    ap.add_argument("--out", required=True)
    ap.add_argument("--note", default="")
    ap.add_argument("--commit", default=None)
    ap.add_argument("--validate", type=int, default=0, metavar="TRIALS",
                    help="also score each fit's best on TRIALS fresh trials a scenario (seed --validate-seed)")
    ap.add_argument("--validate-seed", type=int, default=7)
    ap.add_argument("--ray", nargs="?", const="local", default=None, help="validate on Ray (executor.py)")
    a = ap.parse_args(argv)
    runs = {}
    for spec in a.logs:
        label, _, path = spec.partition("=")
        runs[label] = [json.loads(x) for x in Path(path).read_text().splitlines() if x.strip()]
    curves = {k: _best_so_far(v) for k, v in runs.items()}
    target = max(c[-1] for c in curves.values())
    commit = a.commit or subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                        text=True).stdout.strip()
    cpu = provenance.cpu()
    longest = max(len(c) for c in curves.values())
    points = [n for n in CHECKPOINTS if n <= longest] + ([longest] if longest not in CHECKPOINTS else [])
    head = "| evaluations | " + " | ".join(runs) + " |"
    rows = [f"| {n} | " + " | ".join(f"{c[n - 1]:.4f}" if n <= len(c) else "–" for c in curves.values()) + " |"
            for n in points]
    fresh: dict[str, str] = {}
    if a.validate:
        fresh = _validate(runs, a.validate, a.validate_seed, a.ray)
    summary = []
    for label, lines in runs.items():
        c = curves[label]
        reach = next(i + 1 for i, v in enumerate(c) if v <= target)
        best = min(lines, key=lambda x: x["loss"])
        med = " / ".join(f"{best['scores'][k]['median']:.0f}" for k in ("object", "congruent", "incongruent"))
        params = ", ".join(f"{k} {v:.3g}" for k, v in best["params"].items())
        summary.append(f"| {label} | {len(lines)} | {reach} | {c[-1]:.4f} | {med} | {fresh.get(label, '–')} | "
                       f"{params} |")

    def rounds(lines: list[dict], i: int) -> int:
        """Rounds of scoring up to evaluation i: a generation's candidates score at once (on the executor)."""
        return int(lines[i].get("generation", lines[i]["iter"]))

    reached = []
    for t in THRESHOLDS:
        cells = []
        for label, c in curves.items():
            i = next((i for i, v in enumerate(c) if v <= t), None)
            cells.append("not reached" if i is None else f"{i + 1} ({rounds(runs[label], i)})")
        reached.append(f"| ≤ {t} | " + " | ".join(cells) + " |")
    start = next(iter(runs.values()))[0]
    text = "\n".join([
        "# The calibration by CMA-ES against the (1+1)-ES", "",
        f"Written by `scripts/calibration_cma_results.py` from the fits' JSON-lines logs at commit {commit}, on "
        f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}.", "", a.note, "",
        f"The start (the same for every fit): loss {start['loss']:.4f}, medians "
        + " / ".join(f"{start['scores'][k]['median']:.0f}" for k in ("object", "congruent", "incongruent"))
        + " (object / congruent / incongruent; the paper's 551 / 284 / 807).", "",
        "Best loss so far after each number of evaluations (one evaluation: one candidate's three scenarios):", "",
        head, "|---|" + "---|" * len(runs), *rows, "",
        "Evaluations each fit took to first reach a loss (in brackets: rounds of scoring after the start, where "
        "a generation's candidates score at once, as they do on the executor with as many CPUs; the (1+1)-ES "
        "scores one candidate a round):", "",
        "| loss | " + " | ".join(runs) + " |", "|---|" + "---|" * len(runs), *reached, "",
        f"Evaluations to reach loss {target:.4f} (the worst of the final bests, so every fit reached it):", "",
        "| fit | evaluations run | evaluations to reach it | final best loss | its medians (object / congruent / "
        f"incongruent) | on fresh noise: loss, medians ({a.validate} trials a scenario, seed {a.validate_seed}) | "
        "its parameters |", "|---|---|---|---|---|---|---|", *summary, ""])
    Path(a.out).write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
