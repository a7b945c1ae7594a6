"""What limits the edge net on unseen actors, written from `deixis gestures limits --save` into
docs/results/gesture-limits.md. Run by hand after the runs:

    .venv/bin/deixis gestures limits --data PARTS... --unseen PARTS... --edge-arch grid --angle-loss 0.5 \\
        --batch-size 128 --patience 15 --variant '{}' --variant '{"data_share": 0.5}' ... --save A.json
    .venv/bin/python scripts/gesture_limits_results.py --runs A.json B.json ... --git-state GIT.txt \\
        [--note-file NOTE.md]

The inputs are kept in docs/results/gesture-limits/: `--from-dir docs/results/gesture-limits` writes it again.

Why a generator: the figures must be the runs' own, with the commit and the machine, never typed into a README.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

import pipeline_paired_results as paired  # type: ignore[import-not-found]  # noqa: E402

OUT = ROOT / "docs" / "results" / "gesture-limits.md"


def _name(row: dict[str, Any]) -> str:
    c = row["config"]
    arch = (f"grid {c['grid_channels']} ch, {c['grid_hidden']} hidden" if c["edge_arch"] == "grid"
            else "paper 196-49-8")
    extra = []
    if c["edge_arch"] == "grid":
        extra.append(f"angle loss {c['angle_loss']:g}")
    extra.append(f"patience {c['patience']}")
    if row["ensemble"] > 1:
        extra.append(f"mean of {row['ensemble']} seeds")
    return f"{arch} ({', '.join(extra)})"


def table(rows: list[dict[str, Any]]) -> list[str]:
    out = ["| edge net | training actors (gestures) | weights | unseen: hold median | mean | in octant | "
           "its training gestures: hold median | mean | gap (unseen − training median) | epochs (best) | seconds |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        net = r["nets"][0]
        u, t = r.get("ensemble_unseen") or net["unseen"], r.get("ensemble_train") or net["train"]
        epochs = ", ".join(f"{n['epochs']} ({n['best_epoch']})" for n in r["nets"])
        out.append(f"| {_name(r)} | {r['train_actors']} ({r['train_gestures']}) | {r['parameters']:,} | "
                   f"{u['median_deg']:.2f}° | {u['mean_deg']:.1f}° | {u['octant_pct']:.0f} % | "
                   f"{t['median_deg']:.2f}° | {t['mean_deg']:.1f}° | {u['median_deg'] - t['median_deg']:+.2f}° | "
                   f"{epochs} | {r['seconds']:.0f} |")
        if r["ensemble"] > 1:
            singles = ", ".join(f"{n['unseen']['median_deg']:.2f}°" for n in r["nets"])
            out.append(f"| ↳ its {r['ensemble']} nets alone | | | {singles} | | | | | | | |")
    return out


def render(runs: list[dict[str, Any]], git: str, machine: str, note: str) -> str:
    rows = [r for run in runs for r in run["variants"]]
    unseen = runs[0]["unseen"] if runs else []
    out = ["# What limits the edge net on unseen actors", "",
           f"Written by scripts/gesture_limits_results.py from `deixis gestures limits --save` ({len(runs)} runs); "
           f"{git}; {machine}.", "",
           "Each edge net is trained on the training parts (whole actors; the validation split, early stopping "
           "and mirror images as `deixis gestures train`), then its hold-frame error is measured twice: on its own "
           "training gestures and on actors it never saw "
           f"({', '.join(Path(p).name for p in unseen)}: the 32-actor pilot set of "
           "[gesture-front-end.md](gesture-front-end.md)). Circular error of the decoded angle against the "
           "label (the fingertip → target image angle), in degrees, frames of every hold. The goal is a hold "
           "median ≤ 5° on unseen actors. A net whose unseen error is close to its training error cannot fit "
           "what it sees (more of the same actors will not help; a larger net or other features may); a net "
           "far better on its training gestures lacks actors.", ""]
    out += table(rows)
    if note:
        out += ["", note]
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--runs", nargs="*", type=Path, default=[], help="`deixis gestures limits --save` files")
    ap.add_argument("--from-dir", type=Path, default=None, help="runs *.json, git.txt and note.md from a folder")
    ap.add_argument("--git-state", type=Path, default=None)
    ap.add_argument("--note-file", type=Path, default=None)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    if args.from_dir is not None:
        args.runs = sorted(args.from_dir.glob("run_*.json"))
        args.git_state = args.from_dir / "git.txt" if (args.from_dir / "git.txt").exists() else None
        args.note_file = args.from_dir / "note.md" if (args.from_dir / "note.md").exists() else None
    if not args.runs:
        ap.error("--runs or --from-dir is needed")
    runs = [json.loads(p.read_text()) for p in args.runs]
    note = args.note_file.read_text().strip() if args.note_file else ""
    args.out.write_text(render(runs, paired._git(args.git_state), paired._machine(), note))
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
