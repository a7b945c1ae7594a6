"""`deixis bench live --json` runs side by side, into a results file with the commit and machine they ran on.

    python scripts/live_results.py --out docs/results/live-under-load.md --title "..." --note "..." \\
        "before (2 hogs)=old.json" "after (2 hogs)=new.json"

One row per run and phase: trials, trials whose eyes reached the ball, trials each stage saw, frames each stage
answered, saccades per trial, share of frames on the ball after the first fixation, final gaze error. Each run's
commit is its JSON's (`commit`), unless the label's run says otherwise with `@COMMIT` after the file name.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
from pathlib import Path

from deixis_lab import provenance


def _row(label: str, commit: str, phase: str, ph: dict) -> str:
    seen, answered = ph.get("trials_seen_by_stage", {}), ph.get("frames_answered_by_stage", {})
    err = ph.get("final_gaze_error_deg", {}).get("median")
    return (f"| {label} | {commit} | {phase} | {ph['trials']} | {ph.get('trials_reaching_the_ball', '–')} | "
            f"{seen.get('fields', '–')} of {seen.get('robot_sim', '–')} | "
            f"{answered.get('fields', '–')} of {answered.get('robot_sim', '–')} | "
            f"{ph['saccades_per_trial']['mean']:.2f} | {100 * ph['on_ball_share_after_first_fixation']:.1f} % | "
            f"{'–' if err is None else f'{err:.2f}°'} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", metavar="LABEL=FILE[@COMMIT]", help="a labelled `bench live --json` output")
    ap.add_argument("--out", required=True, help="the results file to write")
    ap.add_argument("--title", required=True, help="its heading")
    ap.add_argument("--note", default="", help="a paragraph on how the runs were made")
    a = ap.parse_args(argv)
    rows = []
    for spec in a.runs:
        label, _, rest = spec.partition("=")
        path, _, commit = rest.partition("@")
        data = json.loads(Path(path).read_text())
        for phase, ph in data["phases"].items():
            if ph.get("run", True):
                rows.append(_row(label, commit or data.get("commit", "?"), phase, ph))
    cpu = provenance.cpu()
    text = "\n".join([
        f"# {a.title}", "",
        f"Written by `scripts/live_results.py` from `deixis bench live --json` runs on {cpu}, {os.cpu_count()} "
        f"cores, Python {platform.python_version()}.", "", a.note, "",
        "| run | commit | phase | trials | eyes reached the ball | trials the fields saw | frames the fields "
        "answered | saccades per trial | on the ball after the first fixation | final gaze error, median |",
        "|---|---|---|---|---|---|---|---|---|---|", *rows, ""])
    Path(a.out).write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
