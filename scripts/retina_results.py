"""The retina model on the paper's scenarios, and its speed. Run by hand; writes docs/results/retina-calibration.md.

Why this measurement: the 2-D model (services/fields/deixis_fields/models/retina.toml), with IOWA's elements at
their published parameters, must put each of the paper's single runs (551, 284 and 807 steps) between the 10th
and 90th percentile of 300 trials of the model alone, in the paper's order, and a single trial must run at
>= 3,000 steps/s. Both are read from the commands a user runs, their --json output:

    deixis fields simulate --model retina --protocol NAME --trials 300 --seed 0 --json   # the three scenes
    deixis bench fields --model retina --json

    .venv/bin/python scripts/retina_results.py                 # runs them, prints the table, rewrites the file
    # the same seed under other OpenBLAS kernels, by hand (the variable set by the shell, never by code):
    R=scripts/retina_results.py; .venv/bin/python $R --state /tmp/rs-unset.npz
    for ct in Haswell SkylakeX Sandybridge Nehalem; do
        OPENBLAS_CORETYPE=$ct .venv/bin/python $R --state /tmp/rs-$ct.npz
    done
    .venv/bin/python $R --determinism /tmp/rs-unset.npz /tmp/rs-{Haswell,SkylakeX,Sandybridge,Nehalem}.npz
    .venv/bin/python scripts/retina_results.py --places 10   # the object over the image, both models (N trials a
                                                             # place): docs/results/retina-places.md and .png
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from deixis_lab.provenance import head as _commit
from deixis_lab.provenance import machine as _machine

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "results" / "retina-calibration.md"
PLACES = ROOT / "docs" / "results" / "retina-places.md"
DEIXIS = str(Path(sys.executable).parent / "deixis")
PAPER = {"object": 551, "congruent": 284, "incongruent": 807}


CACHE: Path | None = None  # --cache DIR: each command's output kept there and read back on a rerun


def _json(args: list[str]) -> dict[str, Any]:
    """A command's --json output (one object, on one line or indented)."""
    kept = CACHE / ("_".join(a.strip("-").replace("/", "_") for a in args) + ".json") if CACHE else None
    if kept is not None and kept.exists():
        return json.loads(kept.read_text())
    out = subprocess.run([DEIXIS, *args], check=True, capture_output=True, text=True, cwd=ROOT).stdout
    data: dict[str, Any] = json.loads(out)
    if kept is not None:
        kept.parent.mkdir(parents=True, exist_ok=True)
        kept.write_text(json.dumps(data))
    return data


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--state", default=None, help="instead: run the determinism trials, save their state here")
    ap.add_argument("--determinism", nargs="+", default=None,
                    help="--state files, the first the reference: add their comparison to the written file")
    ap.add_argument("--places", type=int, default=0, metavar="N",
                    help="instead: the place sweep of both models, N trials a place")
    ap.add_argument("--cache", default=None, help="keep each command's output in this folder, reuse it on a rerun")
    args = ap.parse_args()
    global CACHE
    CACHE = Path(args.cache) if args.cache else None
    if args.places:
        places(args.places, args.seed)
        return
    if args.state:
        _state(Path(args.state))
        return
    if args.determinism and OUT.exists():  # the by-hand check added to the written file, nothing rerun
        head = OUT.read_text().split("\n## The same seed under other OpenBLAS kernels")[0].rstrip("\n")
        OUT.write_text(head + "\n" + "\n".join(_determinism([Path(p) for p in args.determinism])) + "\n")
        return
    load0 = os.getloadavg()[0]
    runs = {name: _json(["fields", "simulate", "--model", "retina", "--protocol", name, "--trials",
                         str(args.trials), "--seed", str(args.seed), "--json", "--no-progress"]) for name in PAPER}
    bench = _json(["bench", "fields", "--model", "retina", "--json", "--repeats", "5", "--batch", "64"])
    rows, inside = [], []
    for name, paper in PAPER.items():
        o, s = runs[name]["onset"], runs[name]
        ok = o["q10"] <= paper <= o["q90"]
        inside.append(ok)
        rows.append(f"| {name} | {paper} | {o['q10']:.0f} | {o['q25']:.0f} | {o['median']:.0f} "
                    f"[{o['median_ci95'][0]:.0f}, {o['median_ci95'][1]:.0f}] | {o['q75']:.0f} | {o['q90']:.0f} | "
                    f"{'yes' if ok else 'NO'} | {s['saccades']}/{s['trials']} | {100 * s['share_near_target']:.0f} % |")
    med = {n: runs[n]["onset"]["median"] for n in PAPER}
    order = med["congruent"] < med["object"] < med["incongruent"]
    f = bench["float64"]
    text = [
        "# The retina model on the paper's scenarios",
        "",
        f"Written by scripts/retina_results.py on {datetime.date.today()}, commit {_commit()}, on {_machine()}; "
        f"load average {load0:.1f} at the start"
        f"{' (of writing: the runs came from --cache; the speed below has its own)' if CACHE else ''} "
        "(the 2 cores are shared with other engineers' jobs).",
        "",
        "The 2-D model (services/fields/deixis_fields/models/retina.toml: p, ptr, a, s over azimuth × elevation at "
        "2° a sample, the IOWA-C nodes at 10 months, every IOWA element at its published τ, h, β and noise) in the "
        "paper's three scenes: the ball at −2π/3, 80 px from the image centre = (−8.8°, −15.1°); pointing rays "
        "from the fovea's centre at −2π/3 (congruent) or −π/6 (incongruent), with the paper protocol's timing "
        "(retina.protocol.toml). The new parts' numbers (p, ptr, their projections into a) are the calibrated ones; "
        "the calibration moved one, c_ra (ptr → a) from 4 to 7 (at 4 the congruent 10th percentile was 299 and "
        "the incongruent 90th 721, 60 trials); p's lateral interaction is the paper model's (a surround, c_pp_inh 10 "
        "at 2.5 times the excitation's width, and c_pp_gi 0.02), so that every seen object keeps a peak (a remapped "
        "peak then survives a saccade's blind time beside another object's: scripts/retina_two_objects.py). The "
        "hand-motion field m and its habituation node hab (a new movement outside the fovea drives g and "
        "inhibits x; services/fields/README.md) are in every run: the pointing scenes carry the hand's motion "
        "at the fovea's centre while the hand moves (steps 101-300), where the hand is read, so m's peripheral "
        "output is nearly 0 and the scenes' onsets are the model's without it (scripts/retina_motion_drive.py: "
        "docs/results/retina-experiment.md); its numbers were set on the two-object timeline "
        "(docs/results/retina-live.md), not on these scenes.",
        "",
        f"    deixis fields simulate --model retina --protocol NAME --trials {args.trials} --seed {args.seed} --json",
        "",
        "| scenario | paper's run | 10th | 25th | median [95 % CI] | 75th | 90th | paper's run inside 10th-90th | "
        "saccades | landing within 4° (azimuth) of the ball |",
        "|---|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        f"Every paper run inside its 10th-90th percentiles: {'yes' if all(inside) else 'NO'}. The order "
        f"(congruent < object < incongruent medians: {med['congruent']:.0f} < {med['object']:.0f} < "
        f"{med['incongruent']:.0f}): {'holds' if order else 'DOES NOT HOLD'}. Onsets in steps (1 step = 1 ms), "
        "trials without a saccade by 3,000 counted there (censored).",
        "",
        "## Speed",
        "",
        "    deixis bench fields --model retina --json --repeats 5 --batch 64",
        "",
        f"A single trial: {f['single_steps_per_s']:,} steps/s (best of 5; median {f['single_steps_per_s_median']:,}), "
        f"{f['single_steps_per_cpu_s']:,} steps per CPU-second (both threads: the step and the noise drawn ahead); "
        f"a batch of {f['batch']}: {f['batch_trial_steps_per_s']:,} trial-steps/s; goal 3,000 steps/s: "
        f"{'met' if bench['goals']['single_met'] else 'not met'} at load average {bench['load_average_1min']} "
        f"on {bench['cpu_count']} cores. Grid {bench['grid'][0]} × {bench['grid'][1]}, "
        f"{bench['state_size_D']:,} state values and as many normals a trial-step.",
        "",
        "```json",
        json.dumps(bench),
        "```",
    ]
    OUT.write_text("\n".join(text) + "\n")
    print("\n".join(text))


def _state(path: Path) -> None:
    """8 trials of the incongruent scene, 700 steps (the stimuli of steps 1, 101, 301 in turn, saccades not
    stopping a trial): their final states and saccade events, with this process's OPENBLAS_CORETYPE."""
    import numpy as np

    from deixis_fields.retina_engine import RetinaEngine
    from deixis_fields.spec import ModelSpec, ProtocolSpec

    protocols = ProtocolSpec.load("retina")
    cond = protocols.condition("incongruent")
    eng = RetinaEngine(ModelSpec.load("retina"), [0] * 8, list(range(8)), protocols.saccade(), False)
    for t0, t1 in ((1, 101), (101, 301), (301, 701)):
        eng.set_stimuli(cond.active(t0))
        eng.step(t1 - t0)
    events = np.array([(e.trial, e.onset, e.offset or -1, e.landing, getattr(e, "landing_y", np.nan))
                       for e in eng.events])
    np.savez(path, U=eng.U, V=eng.V, events=events.reshape(-1, 5),
             coretype=os.environ.get("OPENBLAS_CORETYPE", "(unset)"))


def _determinism(paths: list[Path]) -> list[str]:
    """The by-hand check's section: each --state file against the first."""
    import numpy as np

    runs = [np.load(p) for p in paths]
    ref = runs[0]
    rows = [f"| {r['coretype']} | {np.array_equal(r['U'], ref['U']) and np.array_equal(r['V'], ref['V'])} | "
            f"{np.array_equal(r['events'], ref['events'])} | {len(r['events'])} |" for r in runs]
    return ["", "## The same seed under other OpenBLAS kernels", "",
            "By hand (tests and code never set OPENBLAS_*; the commands are this script's docstring): 8 trials of "
            "the incongruent scene, 700 steps (the stimuli of steps 1, 101 and 301 in turn, saccades not "
            "stopping a trial), each in a fresh process under an OPENBLAS_CORETYPE; every state bit and every "
            "saccade event compared with the run with the variable unset. The retina engine has no BLAS call "
            "and no FFT (separable convolutions in fixed-order loops, exp by a polynomial of multiplies and "
            "adds), so nothing in it can depend on the BLAS kernel.",
            "", "| OPENBLAS_CORETYPE | states bit-identical | saccade events identical | events |", "|---|---|---|---|",
            *rows]


def places(trials: int, seed: int) -> None:
    """`deixis fields sweep --grid-px 40 --model paper,retina`: the picture and a short md around it."""
    load0 = os.getloadavg()[0]
    png = PLACES.with_suffix(".png")
    out = _json(["fields", "sweep", "--grid-px", "40", "--model", "paper,retina", "--trials", str(trials),
                 "--seed", str(seed), "--json", "--no-progress", "--plot", str(png)])

    def line(model: str, pick: Any) -> str:
        cells = [c for c in out["models"][model] if c is not None and pick(c)]
        sacc, n = sum(c["saccades"] for c in cells), sum(c["trials"] for c in cells)
        return f"{sacc}/{n} trials ({100 * sacc / max(n, 1):.0f} %) over {len(cells)} place{'s' * (len(cells) != 1)}"

    def below(c: dict) -> bool:  # straight below the gaze, outside the fovea (40 px = 8.9 degrees and more)
        return c["x_px"] == 0 and c["y_px"] <= -60

    def foveal(c: dict) -> bool:
        return c["x_px"] == 0 and abs(c["y_px"]) == 20

    def off_axis(c: dict) -> bool:
        return c["x_px"] != 0 and c["y_px"] < 0

    errs = [c["landing_error_deg"] for c in out["models"]["retina"] if c is not None and c["landing_error_deg"]]
    text = [
        "# The object over the image: the paper model's blind direction and the retina model's fovea",
        "",
        f"Written by scripts/retina_results.py --places on {datetime.date.today()}, commit {_commit()}, on "
        f"{_machine()}; load average {load0:.1f} at the start (shared cores).",
        "",
        f"    deixis fields sweep --grid-px 40 --model paper,retina --trials {trials} --seed {seed} --json "
        "--plot retina-places.png",
        "",
        "One object, nobody pointing (each model's `object` protocol, its timing kept), at every 40 px of "
        "robot_sim's 320 × 240 image (rows 20 px off the horizontal midline, columns at whole steps, x = 0 among "
        f"them), {trials} trials a place, trials 0..{trials - 1} of seed {seed} at every place. The paper model "
        "reads a place as its image angle around the centre and only has the lower half (its space is ]−π, 0[: "
        "grey above); the retina model reads it in degrees of visual angle.",
        "",
        "![saccade share and median onset per place](retina-places.png)",
        "",
        "| first saccades | paper | retina |", "|---|---|---|",
        f"| straight below the gaze, 60 and 100 px out (13-21°) | {line('paper', below)} | "
        f"{line('retina', below)} |",
        f"| below the midline, off the centre column | {line('paper', off_axis)} | {line('retina', off_axis)} |",
        f"| above the midline | outside its space | {line('retina', lambda c: c['y_px'] > 0)} |",
        f"| within 20 px of the centre column and midline (the fovea, 4.5°) | {line('paper', foveal)} | "
        f"{line('retina', foveal)} |",
        "",
        "The paper model's column below the centre is its fovea direction (−π/2): no saccade however far out the "
        "object is. In the retina model that column is like any other; only the places inside its foveal disk "
        "(a few degrees of eccentricity) are no target. Retina landing error (median per place, over the places "
        f"with saccades): {min(errs):.1f} to {max(errs):.1f}°, the centroid of f(s) at onset on a 2° grid."
        if errs else "",
        "",
        "```json",
        json.dumps(out),
        "```",
    ]
    PLACES.write_text("\n".join(text) + "\n")
    print("\n".join(text[:20]))


if __name__ == "__main__":
    main()
