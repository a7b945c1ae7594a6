"""What limits the edge net on unseen actors, written from `deixis gestures limits --save` into
docs/results/gesture-limits.md. Run by hand after the runs:

    .venv/bin/deixis gestures limits --data PARTS... --unseen PARTS... --edge-arch grid --angle-loss 0.5 \\
        --batch-size 128 --patience 15 --variant '{}' --variant '{"data_share": 0.5}' ... --save A.json
    .venv/bin/python scripts/gesture_limits_results.py --runs A.json B.json ... --git-state GIT.txt \\
        [--note-file NOTE.md]

The inputs are kept in docs/results/gesture-limits/: `--from-dir docs/results/gesture-limits` writes it again
(run_*.json the first round; round2_run_*.json, round2_git.txt, round2_note.md, round2_flow.json and
round2_scenes.json, round2_mirror*.json, round2_eval_SET_HELDOUT.json the second, whose variants are chosen
on --validation actors).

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

import gesture_front_end_results as front  # type: ignore[import-not-found]  # noqa: E402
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
    aug = [f"{label} {c[key]:g}" for key, label in (("aug_gain_log_std", "gain"), ("aug_noise_std", "noise"),
                                                    ("aug_rf_dropout", "field dropout"), ("aug_shift", "shift"))
           if c.get(key)]
    if aug:
        extra.append("augmented: " + ", ".join(aug))
    if c.get("val_split", "gesture") != "gesture":
        extra.append(f"validation split by {c['val_split']}")
    if c.get("seed", 0):
        extra.append(f"seed {c['seed']}")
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


def _parts(run: dict[str, Any]) -> str:
    return " ".join(Path(p).name for p in run["data"])


def chosen_table(runs: list[dict[str, Any]]) -> list[str]:
    """The second round: each variant scored on validation actors (the choices), and on the unseen (test)
    actors only where that run was the chosen variants' one reading of them."""
    out = ["| edge net | training parts (actors, gestures) | validation: hold median | its nets alone | "
           "mean of the first 2 .. | unseen (test): hold median | mean | in octant | its nets alone | "
           "training gestures: hold median | epochs (best) | seconds |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for run in runs:
        for r in run["variants"]:
            net = r["nets"][0]
            v = r.get("ensemble_validation") or net.get("validation")
            u = r.get("ensemble_unseen") or net.get("unseen")
            t = r.get("ensemble_train") or net["train"]
            alone = ", ".join(f"{n['validation']['median_deg']:.2f}°" for n in r["nets"]) if r["ensemble"] > 1 \
                else ""
            fewer = ", ".join(f"{e['validation']['median_deg']:.2f}°" for e in r.get("ensemble_of", []))
            u_alone = ", ".join(f"{n['unseen']['median_deg']:.2f}°" for n in r["nets"]) \
                if u and r["ensemble"] > 1 else ""
            epochs = ", ".join(f"{n['epochs']} ({n['best_epoch']})" for n in r["nets"])
            test = (f"{u['median_deg']:.2f}° | {u['mean_deg']:.1f}° | {u['octant_pct']:.0f} % | {u_alone}" if u
                    else "not read | | | ")
            out.append(f"| {_name(r)} | {_parts(run)} ({r['train_actors']}, {r['train_gestures']}) | "
                       f"{v['median_deg']:.2f}° | {alone} | {fewer} | {test} | {t['median_deg']:.2f}° | {epochs} | "
                       f"{r['seconds']:.0f} |")
    return out


def render(runs: list[dict[str, Any]], git: str, machine: str, note: str,
           chosen: list[dict[str, Any]] | None = None, chosen_git: str = "", chosen_note: str = "",
           scenes: dict[str, Any] | None = None, flow: dict[str, Any] | None = None,
           mirror: list[dict[str, Any]] | None = None, evals: dict[str, dict[str, Any]] | None = None) -> str:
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
    if chosen:
        val = chosen[0].get("validation") or []
        out += ["", "## Second round: the features, the kinds of actor and the ensemble, chosen on validation actors",
                "", f"{len(chosen)} runs of `deixis gestures limits --validation ... --save`; {chosen_git}.", "",
                "Each variant is chosen on validation actors "
                f"({', '.join(Path(p).name for p in val)}: actors no training part holds, drawn as the training "
                "actors are); the unseen (test) actors of the table above are read once per chosen variant, in "
                "the run whose row shows them. Same recipe as above (grid 32 ch, 128 hidden, angle loss 0.5, "
                "batch 128, patience 15), each row changing what its name says.", ""]
        out += chosen_table(chosen)
        for m_run in mirror or []:
            out += ["", "The mirror-mean read-out (`mirror_mean`: each frame read as it is and mirrored, the two codes "
                    "averaged; no training) on the validation actors "
                    f"({', '.join(m_run['data'])}), the nets kept by the runs above (scripts/gesture_mirror_mean.py):",
                    "", "| net (run folder / variant / net) | what it changed | hold median, plain | mirror-mean |",
                    "|---|---|---|---|"]
            base = {"aug_gain_log_std": 0.0, "aug_noise_std": 0.0, "aug_rf_dropout": 0.0, "aug_shift": 0.0,
                    "val_split": "gesture"}
            for r in m_run["nets"]:
                changed = ", ".join(f"{k} {v}" for k, v in r["variant"].items() if k in base and v != base[k])
                out.append(f"| {r['net']} | {changed or 'nothing'} | {r['plain']['median_deg']:.2f}° | "
                           f"{r['mirror_mean']['median_deg']:.2f}° |")
            if "mean_of_all" in m_run:
                m = m_run["mean_of_all"]
                out.append(f"| the mean of all {m['nets']} | | {m['plain']['median_deg']:.2f}° | "
                           f"{m['mirror_mean']['median_deg']:.2f}° |")
        scored = [s for run in chosen for s in run.get("scored", [])]
        if scored:
            out += ["", "Trained weight sets read on the held-out sets (`limits --score`, no training):", "",
                    "| weight set | edge net | weights | set | hold median | mean | in octant | its members alone |",
                    "|---|---|---|---|---|---|---|---|"]
            for s in scored:
                spec = s["spec"]
                kind = (f"grid {spec['channels']} ch, {spec['hidden']} hidden" if spec["arch"] == "grid"
                        else "paper 196-49-8") + (f", mean of {spec['members']}" if spec.get("members", 1) > 1 else "")
                kind += ", read mirrored too (members alone: plain)" if spec.get("mirror_mean") else ""
                for name, v in s["whole"].items():
                    alone = ", ".join(f"{m[name]['median_deg']:.2f}°" for m in s.get("members", []))
                    out.append(f"| {Path(s['weights']).name} | {kind} | {s['parameters']:,} | {name} | "
                               f"{v['median_deg']:.2f}° | {v['mean_deg']:.1f}° | {v['octant_pct']:.0f} % | {alone} |")
        if flow:
            out += ["", f"The flow net on hold frames (scripts/gesture_flow_on_hold.py; {flow['weights']} flow net, "
                    f"the edge net {Path(flow['edge']).parent.name}/{Path(flow['edge']).name} of the first row above, "
                    f"validation actors {', '.join(flow['data'])}): of {flow['hold_frames']} hold frames it says "
                    f"something on {flow['flow_said']} (median strength {flow['flow_strength_median']:.2f} against "
                    f"its threshold {flow['flow_threshold']:.2f}: a held hand does not move), "
                    + (f"{flow['flow_where_said']['median_deg']:.1f}° off there (the edge net "
                       f"{flow['edge_where_flow_said']['median_deg']:.1f}°); " if flow["flow_said"] else "")
                    + f"the mean of both codes where both speak reads the hold frames at "
                    f"{flow['mean_code_where_both']['median_deg']:.2f}° median, the edge net alone "
                    f"{flow['edge_alone']['median_deg']:.2f}°. Combining the two readings cannot lower the hold "
                    "error: on a hold, only the edge net is there."]
        if evals:
            kinds = ("nobody", "rest", "poised", "saccade", "ball")
            out += ["", "Whether the weight sets say \"gesture\" where they should (`deixis gestures evaluate "
                    "--weights SET --data PARTS`: the edge net's threshold is calibrated on the training set's "
                    "quiet frames, the flow net and its threshold are the paper set's): hold frames said, and false "
                    "gestures per kind of frame where nobody points (goal ≤ 5 % each).", "",
                    "| weight set · held-out set | hold frames said | hold said: median | "
                    + " / ".join(kinds) + " |", "|---|---|---|---|"]
            for name, e in sorted(evals.items()):
                a = e["all"]
                fg = " / ".join(f"{a['false_gesture'][k]['said_pct']:.1f}" for k in kinds)
                out.append(f"| {name} | {a['detect']['hold_said_gesture_pct']:.0f} % | "
                           f"{a['edge']['hold_said']['median_deg']:.2f}° | {fg} % |")
        if scenes:
            out += ["", "The paper's own congruent and incongruent gestures read frame by frame (`deixis gestures "
                    f"scenes`, {scenes['seconds']:.0f} s; weights " + ", ".join(f"{k}: {v}" for k, v in
                                                                              scenes["weights"].items()) +
                    "; trial 0 of seed " + f"{scenes['seed']} and {scenes['varied']} varied scenes, as in "
                    "[gesture-front-end.md](gesture-front-end.md)): errors of the edge net's angle against the "
                    "pointed place, degrees.", ""]
            out += front._scene_rows(scenes)
        if chosen_note:
            out += ["", chosen_note]
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--runs", nargs="*", type=Path, default=[], help="`deixis gestures limits --save` files")
    ap.add_argument("--from-dir", type=Path, default=None, help="runs *.json, git.txt and note.md from a folder")
    ap.add_argument("--git-state", type=Path, default=None)
    ap.add_argument("--note-file", type=Path, default=None)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    chosen: list[dict[str, Any]] = []
    chosen_git = chosen_note = ""
    scenes: dict[str, Any] | None = None
    flow: dict[str, Any] | None = None
    mirror: list[dict[str, Any]] = []
    evals: dict[str, dict[str, Any]] = {}
    if args.from_dir is not None:
        args.runs = sorted(args.from_dir.glob("run_*.json"))
        args.git_state = args.from_dir / "git.txt" if (args.from_dir / "git.txt").exists() else None
        args.note_file = args.from_dir / "note.md" if (args.from_dir / "note.md").exists() else None
        chosen = [json.loads(p.read_text()) for p in sorted(args.from_dir.glob("round2_run_*.json"))]
        if (args.from_dir / "round2_git.txt").exists():
            chosen_git = paired._git(args.from_dir / "round2_git.txt")
        if (args.from_dir / "round2_scenes.json").exists():
            scenes = json.loads((args.from_dir / "round2_scenes.json").read_text())
        if (args.from_dir / "round2_flow.json").exists():
            flow = json.loads((args.from_dir / "round2_flow.json").read_text())
        mirror = [json.loads(p.read_text()) for p in sorted(args.from_dir.glob("round2_mirror*.json"))]
        evals = {p.stem.removeprefix("round2_eval_").replace("_", " · "): json.loads(p.read_text())
                 for p in sorted(args.from_dir.glob("round2_eval_*.json"))}
        if (args.from_dir / "round2_note.md").exists():
            chosen_note = (args.from_dir / "round2_note.md").read_text().strip()
    if not args.runs:
        ap.error("--runs or --from-dir is needed")
    runs = [json.loads(p.read_text()) for p in args.runs]
    note = args.note_file.read_text().strip() if args.note_file else ""
    args.out.write_text(render(runs, paired._git(args.git_state), paired._machine(), note, chosen, chosen_git,
                               chosen_note, scenes, flow, mirror, evals))
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
