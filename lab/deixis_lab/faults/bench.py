"""`deixis bench faults`: the fault drills against a running `deixis up`, quiet and beside CPU hogs.

Why a bench: the recovery and shutdown goals (a crash back to liveliness within 3 s, a router restart within
5 s, Ctrl-C within 5 s and no SIGKILL, RSS growth under 5 % over 10 minutes) only mean something measured the
same way on every machine, including a loaded one. `--hogs N` runs the drills beside N busy processes. Each
crash is timed three ways: back alive (a new process holds the session's token), back ready (its ready token:
it has warmed up and answers) and its output flowing again; alive without ready is what a healthcheck would
have called healthy too early.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

from deixis_lab.faults.drills import fuzz, kill_router, kill_service, soak, stop_cont
from deixis_lab.faults.probe import cpu_hogs, running

GOALS = {"crash_liveliness_s": 3.0, "router_pipeline_s": 5.0, "shutdown_s": 5.0, "rss_growth_pct": 5.0}
SERVICES = ("robot_sim", "perception", "features", "gesture_nets", "fields", "viewer")


def drills(hogs: int, soak_s: float, services: tuple[str, ...] = SERVICES, do_fuzz: bool = True
           ) -> dict[str, Any]:
    """One system: fuzz, SIGKILL of each service, of the router, SIGSTOP/SIGCONT, a soak, then Ctrl-C."""
    out: dict[str, Any] = {"hogs": hogs, "load_average_start": round(os.getloadavg()[0], 2)}
    budget = 600.0 + soak_s
    with cpu_hogs(hogs, budget), running(services) as (system, probe):
        if do_fuzz:
            out["fuzz"] = fuzz(system, probe)
        out["crash"] = {n: kill_service(system, probe, n) for n in services}
        out["router"] = kill_router(system, probe, set(services))
        out["stop_cont"] = stop_cont(system, probe, "gesture_nets" if "gesture_nets" in services else services[0])
        if soak_s > 0:
            out["soak"] = soak(system, soak_s)
        out["load_average_end"] = round(os.getloadavg()[0], 2)
        out["shutdown"] = system.stop()
    return out


def verdict(run: dict[str, Any]) -> dict[str, bool]:
    """Each goal, met or not, for one run of `drills`."""
    crash = [c["liveliness_s"] for c in run["crash"].values()]
    v = {"crash_liveliness": all(x is not None and x <= GOALS["crash_liveliness_s"] for x in crash),
         "router_pipeline": (run["router"]["pipeline_s"] or 1e9) <= GOALS["router_pipeline_s"],
         "shutdown": run["shutdown"]["shutdown_s"] <= GOALS["shutdown_s"] and not run["shutdown"]["sigkilled"],
         "stop_cont_answers": run["stop_cont"]["answers_s"] is not None}
    if "fuzz" in run:
        v["fuzz_all_counted"] = not run["fuzz"]["short"] and not run["fuzz"]["died"]
    if "soak" in run:
        growth = [p["growth_pct"] for p in run["soak"]["processes"].values() if p["growth_pct"] is not None]
        v["rss_growth"] = all(g < GOALS["rss_growth_pct"] for g in growth)
    return v


def bench(argv: list[str]) -> dict[str, Any]:
    p = argparse.ArgumentParser(prog="deixis bench faults")
    p.add_argument("--hogs", default="0,8", help="CPU hogs beside the system, one run per entry (default 0,8)")
    p.add_argument("--soak-s", type=float, default=60.0, help="soak length per run (the goal is read over 600)")
    p.add_argument("--services", default=",".join(SERVICES),
                   help="the services the drills start and kill, comma-separated (default: all of the live loop)")
    p.add_argument("--no-fuzz", action="store_true", help="skip the malformed-payload drill (fuzz)")
    args = p.parse_args(argv)
    runs = []
    for n in (int(h) for h in args.hogs.split(",") if h):
        t0 = time.monotonic()
        run = drills(n, args.soak_s, tuple(args.services.split(",")), not args.no_fuzz)
        run["wall_s"] = round(time.monotonic() - t0, 1)
        run["goals_met"] = verdict(run)
        runs.append(run)
    return {"goals": GOALS, "runs": runs}
