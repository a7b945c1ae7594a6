"""A sweep on one Ray node against the same sweep on two, in one run; then the results file from its JSON.

    python scripts/ray_sweeps.py measure --json docs/results/ray-sweeps.json      # root: network namespaces
    python scripts/ray_sweeps.py measure --json pass2.json --two-first --no-local --reference pass1.json
    python scripts/ray_sweeps.py write pass1.json pass2.json --out docs/results/ray-sweeps.md

`measure` makes two hosts (network namespaces on a veth pair, tests/support/ray_nodes.py), starts a Ray head with
1 CPU in the first, runs `deixis fields sweep --json --ray HEAD` (24 cells x 100 trials by default) from there,
adds a worker node with 1 CPU in the second and runs it again; the same sweep without Ray in this process first,
as the reference the two must equal. For each run: its wall time, the machine's busy CPU share meanwhile (from
/proc/stat: what the other users of these cores took too), the tasks each node ran.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from deixis_lab import provenance

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "support"))


def _cpu_times() -> tuple[int, int]:
    vals = [int(v) for v in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    idle = vals[3] + vals[4]
    return sum(vals) - idle, sum(vals)


def _run(argv: list[str]) -> dict:
    busy0, total0 = _cpu_times()
    t0 = time.perf_counter()
    r = subprocess.run(argv, capture_output=True, text=True, timeout=3600)
    wall = time.perf_counter() - t0
    busy1, total1 = _cpu_times()
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({r.returncode}):\n{r.stderr[-3000:]}")
    out = json.loads(r.stdout)
    return {"wall_s": round(wall, 2), "machine_busy_share": round((busy1 - busy0) / max(1, total1 - total0), 3),
            "loadavg_after": os.getloadavg()[0], "executor": out.get("executor"), "cells": out["cells"],
            "argv": argv}


def measure(a: argparse.Namespace) -> int:
    from ray_nodes import RayNodes, available

    reason = available()
    if reason:
        raise SystemExit(f"ray_sweeps: {reason}")
    sweep = [sys.executable, "-m", "deixis_runtime.cli", "fields", "sweep", "--trials", str(a.trials),
             "--seed", str(a.seed), "--json", "--no-progress"]
    if a.objects:
        sweep.append(f"--objects={a.objects}")
    if a.pointing:
        sweep.append(f"--pointing={a.pointing}")
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=ROOT).stdout.strip()
    runs: dict[str, dict] = {}
    if not a.no_local:
        print("local (no Ray) ...", file=sys.stderr, flush=True)
        runs["local, no Ray"] = _run(sweep)
    with RayNodes(cpus=1) as nodes:
        ray = [*sweep, "--ray", nodes.address, "--chunk", str(a.chunk)]

        def one() -> None:
            print("1 node x 1 CPU ...", file=sys.stderr, flush=True)
            runs["1 node x 1 CPU"] = _run(nodes.argv(nodes.a, ray))

        def two() -> None:
            print("2 nodes x 1 CPU ...", file=sys.stderr, flush=True)
            runs["2 nodes x 1 CPU"] = _run(nodes.argv(nodes.a, ray))

        if a.two_first:  # the other order, so that a load that changes over the run favours neither
            nodes.add_worker()
            two()
            nodes.remove_worker()
            one()
        else:
            one()
            nodes.add_worker()
            two()
    ref = runs["local, no Ray"]["cells"] if "local, no Ray" in runs else json.loads(Path(a.reference).read_text())[
        "runs"]["local, no Ray"]["cells"] if a.reference else None
    for r in runs.values():
        r["equals_local"] = None if ref is None else r["cells"] == ref
    cpu = provenance.cpu()
    result = {"commit": commit, "machine": f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}",
              "trials": a.trials, "cells": len(runs["1 node x 1 CPU"]["cells"]), "chunk": a.chunk, "seed": a.seed,
              "order": "2 nodes, then 1" if a.two_first else "1 node, then 2", "runs": runs,
              "speedup_2_vs_1_node": round(runs["1 node x 1 CPU"]["wall_s"] / runs["2 nodes x 1 CPU"]["wall_s"], 3)}
    Path(a.json).write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "runs"}), flush=True)
    return 0


def write(a: argparse.Namespace) -> int:
    passes = [json.loads(Path(p).read_text()) for p in a.json]
    d = passes[0]
    rows = []
    for i, p in enumerate(passes, 1):
        for label, r in p["runs"].items():
            ex = r.get("executor") or {}
            by = ", ".join(f"{ip}: {n}" for ip, n in sorted(ex.get("tasks_by_node", {}).items())) or "this process"
            rate = p["cells"] * p["trials"] / r["wall_s"]
            same = {True: "yes", False: "NO", None: "not checked"}[r["equals_local"]]
            order = p.get("order", "1 node, then 2")
            rows.append(f"| {i} ({order}) | {p['commit']} | {label} | {r['wall_s']:.1f} | {rate:.2f} | "
                        f"{100 * r['machine_busy_share']:.0f} % | {r['loadavg_after']:.1f} | {by} | {same} |")
    speedups = [p["speedup_2_vs_1_node"] for p in passes]
    text = "\n".join([
        "# A sweep on two Ray nodes against one", "",
        f"Written by `scripts/ray_sweeps.py write` from `scripts/ray_sweeps.py measure` (the `deixis fields sweep "
        f"--json` outputs of each pass, in one run a pass) on {d['machine']}.", "",
        f"The sweep: `deixis fields sweep` with its default grid, {d['cells']} cells x {d['trials']} trials, seed "
        f"{d['seed']}, chunks of {d['chunk']} trials (a Ray task each). The two nodes are two network namespaces "
        "joined by a veth pair (tests/support/ray_nodes.py): a Ray head with `--num-cpus 1` in the first, the "
        "driver beside it; a worker with `--num-cpus 1` joins from the second namespace for the 2-node run (and "
        "is stopped before the 1-node run in a pass that runs two nodes first).", "",
        "| pass | commit | run | wall s | trials/s | machine busy meanwhile | load after | chunks run per node | "
        "equals the local sweep |", "|---|---|---|---|---|---|---|---|---|", *rows, "",
        "**Two nodes against one** (the 1-node wall time over the 2-node one): "
        + ", ".join(f"pass {i}: {x:.2f}x" for i, x in enumerate(speedups, 1))
        + (f"; geometric mean {float(np.prod(speedups)) ** (1 / len(speedups)):.2f}x." if len(speedups) > 1 else "."),
        "", a.note, ""])
    Path(a.out).write_text(text)
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("measure", help="run the sweeps (root)")
    m.add_argument("--json", required=True, help="where to write the runs")
    m.add_argument("--trials", type=int, default=100)
    m.add_argument("--seed", type=int, default=0)
    m.add_argument("--chunk", type=int, default=50)
    m.add_argument("--reference", default=None, help="with --no-local: an earlier measure JSON whose local run "
                                                     "the runs must equal")
    m.add_argument("--two-first", action="store_true", help="two nodes first, then one (the worker stopped)")
    m.add_argument("--no-local", action="store_true", help="no reference run without Ray")
    m.add_argument("--objects", default=None, help="the sweep's --objects (default: its own grid)")
    m.add_argument("--pointing", default=None, help="the sweep's --pointing (default: its own grid)")
    m.set_defaults(func=measure)
    w = sub.add_parser("write", help="the results file from measure's JSON")
    w.add_argument("json", nargs="+", help="measure's JSON, one per pass")
    w.add_argument("--out", required=True)
    w.add_argument("--note", default="", help="a paragraph on what the numbers can and cannot show")
    w.set_defaults(func=write)
    a = ap.parse_args(argv)
    return int(a.func(a))


if __name__ == "__main__":
    raise SystemExit(main())
