"""`deixis bench attacks`: the outside tester's attacks rerun on a live `deixis up`, each beside what it found.

Why `BEFORE` is written down: the figures the attacks first produced were measured by hand, before the fixes,
and cannot be measured again from the code as it is now. They are the "before" column of
docs/results/outside-checks.md (scripts/attacks_results.py); the run is the "after" one. The flood has its own
probe (a netfilter rule needs a network namespace of its own: tests/security/flood_probe.py), so its row here is
read from that probe's JSON when `--flood-json` gives one.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

from deixis_lab.attacks.drills import crash_payloads, forged_stamp, supervisor_sigkill, viewer_doors
from deixis_lab.faults.bench import SERVICES
from deixis_lab.faults.probe import running

BEFORE = {
    "forged_stamp": "fields' answers 97 in the 5 s before, 0 in the 15 s after, and for good",
    "crash_payloads": "the viewer died on seq 2**64-1 and on a 1e308 rad saccade (10 restarts in the fuzz); "
                      "features logged 3,224 traceback lines in 16 s on 8x6 frames; 100,000 objects accepted "
                      "(viewer +164 MB)",
    "viewer_doors": "page on 0.0.0.0; the data port re-served the secured bus (16.9 MB saved in 10 s by an "
                    "anonymous client)",
    "supervisor_sigkill": "the router and six services ran on under PID 1, holding the port; the next `deixis up` "
                          "refused to start",
    "flood": "400 plain TCP connections locked new secured sessions out from 10 s to 49 s",
}


def verdict(run: dict[str, Any]) -> dict[str, bool]:
    """Each attack: held or not."""
    crash = run["crash_payloads"]
    grew = (crash["viewer_rss_mb_after"] or 0) - (crash["viewer_rss_mb_before"] or 0)
    v = {"forged_stamp": run["forged_stamp"]["held"],
         "crash_payloads": not crash["died"] and crash["traceback_lines"] == 0 and grew < 50,
         "viewer_doors": run["viewer_doors"]["loopback_only"],
         "supervisor_sigkill": not run["supervisor_sigkill"]["left_running"]
         and run["supervisor_sigkill"]["port_free"]}
    if "flood" in run:
        v["flood"] = (run["flood"].get("legitimate_open_s") or 1e9) <= 5.0
    return v


def bench(argv: list[str]) -> dict[str, Any]:
    p = argparse.ArgumentParser(prog="deixis bench attacks", description=__doc__.splitlines()[0])
    p.add_argument("--flood-json", type=Path, default=None,
                   help="the JSON line tests/security/flood_probe.py printed (run in a namespace of its own)")
    args = p.parse_args(argv)
    t0 = time.monotonic()
    run: dict[str, Any] = {"load_average_start": round(os.getloadavg()[0], 2)}
    with running(SERVICES) as (system, probe):
        run["forged_stamp"] = forged_stamp(probe)
        run["crash_payloads"] = crash_payloads(system, probe)
        run["viewer_doors"] = viewer_doors(probe)
    run["supervisor_sigkill"] = supervisor_sigkill(("robot_sim", "perception", "features"))
    if args.flood_json is not None:
        try:
            run["flood"] = json.loads(args.flood_json.read_text().strip().splitlines()[-1])
        except (OSError, ValueError, IndexError) as exc:
            raise SystemExit(f"deixis bench attacks: --flood-json {args.flood_json}: {exc}") from None
    run["load_average_end"] = round(os.getloadavg()[0], 2)
    run["wall_s"] = round(time.monotonic() - t0, 1)
    return {"before": BEFORE, "run": run, "held": verdict(run)}
