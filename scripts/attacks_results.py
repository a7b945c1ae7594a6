"""The outside checks, before and after, written from `deixis bench attacks --json` into
docs/results/outside-checks.md. Run by hand:

    ip netns add dxflood && ip -n dxflood link set lo up
    ip netns exec dxflood .venv/bin/python tests/security/flood_probe.py --guard 32 > FLOOD.json
    ip netns del dxflood
    MUJOCO_GL=egl .venv/bin/deixis bench attacks --flood-json FLOOD.json --json > RUN.json
    .venv/bin/python scripts/attacks_results.py RUN.json

Why a generator: the "after" figures must be the run's own, with the commit and machine that made it; the
"before" ones are the bench's BEFORE (measured by hand before the fixes).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "results" / "outside-checks.md"
sys.path.insert(0, str(Path(__file__).resolve().parent))  # the sibling generator: provenance

import pipeline_paired_results as paired_results  # type: ignore[import-not-found]  # noqa: E402


def _after(name: str, run: dict[str, Any]) -> str:
    r = run[name]
    if name == "forged_stamp":
        return f"fields' answers {r['answers_5s_before']} in the 5 s before, {r['answers_15s_after']} in the 15 s after"
    if name == "crash_payloads":
        sent = ", ".join(f"{k} ×{v}" for k, v in r["sent"].items())
        return (f"sent {sent}; died: {', '.join(r['died']) or 'none'}; {r['traceback_lines']} traceback lines "
                f"({r['log_lines']} log lines in all); viewer {r['viewer_rss_mb_before']} → "
                f"{r['viewer_rss_mb_after']} MB")
    if name == "viewer_doors":
        parts = [f"{k} port {v['port']} listening on {', '.join(v['listening_on']) or 'nothing'}"
                 for k, v in r.items() if k in ("data", "page") and v]
        return "; ".join(parts) or "no viewer info"
    if name == "supervisor_sigkill":
        return (f"{r['children']} children; left running: {len(r['left_running'])}; all gone in {r['gone_s']} s; "
                f"port free: {'yes' if r['port_free'] else 'no'}")
    if name == "flood":
        return (f"with scripts/flood-guard.sh (32 per address): {r['held']} held, {r['refused']} refused; a "
                f"legitimate session from another address opened in {r['legitimate_open_s']} s")
    return json.dumps(r)


def render(out: dict[str, Any], git: str, machine: str) -> str:
    run, held = out["run"], out["held"]
    rows = [f"| {name} | {out['before'][name]} | {_after(name, run)} | {'yes' if held[name] else '**no**'} |"
            for name in out["before"] if name in held]
    return "\n".join([
        "# The outside checks, before and after",
        "",
        "What: the attacks an outside tester ran on a live system (a plain Zenoh + msgpack client, importing nothing "
        "of deixis), rerun by `deixis bench attacks` on a whole `deixis up` (lab/deixis_lab/attacks/drills.py): "
        "one forged camera stamp, the payloads that once crashed or flooded a service, where the viewer's ports "
        "listen, `kill -9` of the supervisor, and the connection flood (its own probe, in a network namespace). "
        "The before column was measured by hand before the fixes (deixis_lab.attacks.bench.BEFORE).",
        "",
        f"Run: {git}; {machine}; load {run['load_average_start']} → {run['load_average_end']}, "
        f"{run['wall_s']:.0f} s. Written by scripts/attacks_results.py.",
        "",
        "| attack | before | after | holds |",
        "|---|---|---|---|",
        *rows,
        "",
        "Not rerun here: the secured profile's `replay` identity following a new run (it needs the secured fleet; "
        "tests/security/test_forged_stamps.py runs it in the default tier).",
        "",
    ])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="the JSON `deixis bench attacks --json` printed")
    ap.add_argument("--git-state", type=Path, default=None,
                    help="commit and `git status --porcelain` saved when the run started")
    ap.add_argument("--out", type=Path, default=OUT)
    a = ap.parse_args()
    out = json.loads(a.run.read_text())
    a.out.write_text(render(out, paired_results._git(a.git_state), paired_results._machine()))


if __name__ == "__main__":
    main()
