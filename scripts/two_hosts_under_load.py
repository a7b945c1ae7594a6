"""The live loop on the two-namespace secured deployment under CPU hogs, watched from a plain client:
whether the fields shed a backlog instead of queueing it when the services share a network and loaded CPUs.

    .venv/bin/python scripts/two_hosts_under_load.py run --hogs 2 --seconds 120 --json run.json   # as root
    .venv/bin/python scripts/two_hosts_under_load.py write --out docs/results/two-hosts-under-load.md \\
        "LABEL=/tmp/two-hosts.json" ...

`run` builds the two "hosts" of tests/security (TwoHosts from its conftest: network namespaces joined by a
veth pair; needs root), makes the certificates, starts `hosts` CPU hogs (`python3 -c 'while True: pass'`) for
the whole run, then `deixis up` on each host as docs/secure-deploy.md says: A the router and robot_sim
(real-time clock, the congruent scenario, trials 0 = loop), B perception, features, gesture_nets and fields
(--no-router). Once every service answers the operator's info query it runs scripts/two_hosts_watch.py on
host B as the operator over TLS for `--seconds`, and stores its JSON with the commit, the machine, the load
averages and the hosts' log tails. `write` renders one or more such JSON files into a results file.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from deixis_lab import provenance

ROOT = Path(__file__).resolve().parents[1]
WATCH = str(ROOT / "scripts" / "two_hosts_watch.py")
DEIXIS = [sys.executable, "-m", "deixis_runtime.cli"]
ON_B = ("perception", "features", "gesture_nets", "fields")
SACCADE_KEY = "deixis/attention/saccade"
CAMERA_KEY = "deixis/camera/left"


def _harness():
    """tests/security/conftest.py, the two-host fixture's module (TwoHosts, available)."""
    sys.path.insert(0, str(ROOT / "tests" / "support"))  # its helpers' folder, on pytest's pythonpath there
    spec = importlib.util.spec_from_file_location("security_conftest", ROOT / "tests" / "security" / "conftest.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _load() -> list[float]:
    return [float(x) for x in Path("/proc/loadavg").read_text().split()[:3]]


def run(a: argparse.Namespace) -> int:
    from deixis_runtime.certs import make_certs
    from deixis_runtime.registry import service_names

    h = _harness()
    reason = h.available()
    if reason:
        print(reason, file=sys.stderr)
        return 2
    tmp = Path(tempfile.mkdtemp(prefix="two-hosts-"))
    hosts = h.TwoHosts()
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(a.hogs)]
    procs: dict[str, subprocess.Popen] = {}
    loads = {"start": _load()}
    try:
        certs = tmp / "certs"
        make_certs(certs, service_names(include_optional=True), router_hosts=(hosts.addr_a,))
        endpoint = f"tls/{hosts.addr_a}:7447"
        config = tmp / "deixis.toml"
        config.write_text('[bus]\nsecure = true\n[robot_sim]\nscenario = "congruent"\nclock = "realtime"\n'
                          'trials = 0\n')

        def up(ns: str, label: str, services: str, *extra: str) -> None:
            procs[label] = hosts.spawn(ns, [*DEIXIS, "up", "--config", str(config), "--certs", str(certs),
                                            "--listen", f"tcp/{hosts.addr_a}:7447", "--services", services,
                                            *extra], tmp / f"{label}.log")

        def alive() -> None:
            dead = {n: p.returncode for n, p in procs.items() if p.poll() is not None}
            if dead:
                raise RuntimeError(f"exited: {dead}; logs in {tmp}")

        def watch(seconds: float, every_s: float) -> dict:
            r = subprocess.run(hosts.argv(hosts.b, [sys.executable, WATCH, "--connect", endpoint, "--certs",
                                                    str(certs), "--identity", "operator", "--seconds",
                                                    str(seconds), "--every-s", str(every_s)]),
                               capture_output=True, text=True, timeout=seconds + 120)
            if r.returncode != 0:
                raise RuntimeError(f"watch failed: {r.stderr[-2000:]}")
            return json.loads(r.stdout.strip().splitlines()[-1])

        up(hosts.a, "host_a", "robot_sim")
        deadline = time.time() + 90
        while "listening on" not in (tmp / "host_a.log").read_text(errors="replace"):
            alive()
            if time.time() > deadline:
                raise RuntimeError("no router on host A")
            time.sleep(0.5)
        up(hosts.b, "host_b", ",".join(ON_B), "--no-router")
        t_up = time.time()
        deadline = t_up + 240
        while True:  # every service answers the operator and fields has answered frames
            alive()
            rows = watch(0.1, 1.0)["infos"][-1]["services"]
            if set(rows) >= {"robot_sim", *ON_B} and (rows["fields"].get("frames") or 0) > 0:
                break
            if time.time() > deadline:
                raise RuntimeError(f"not all services up after 240 s: {sorted(rows)}")
            time.sleep(2)
        ready_s = time.time() - t_up
        loads["watch_start"] = _load()
        out = watch(a.seconds, a.every_s)
        loads["watch_end"] = _load()
        alive()
    finally:
        h.stop_all(list(procs.values()), 20)
        for p in hogs:
            p.kill()
            p.wait()
        hosts.close()
    out.update(commit=_commit(), machine=_machine(), hogs=a.hogs, seconds=a.seconds, loadavg=loads,
               ready_s=ready_s, logs={n: (tmp / f"{n}.log").read_text(errors="replace")[-1500:] for n in procs})
    Path(a.json).write_text(json.dumps(out, indent=1))
    print(json.dumps(summary(out), indent=1))
    return 0


def _ctr(row: dict, key: str, kind: str) -> int:
    return (row.get("counters") or {}).get(key, {}).get(kind, 0)


def summary(d: dict) -> dict:
    """The figures: trials judged, first saccades to the ball, stale vs accepted, the fields' lag."""
    first, last = d["infos"][0]["services"], d["infos"][-1]["services"]
    sim0, sim1 = first.get("robot_sim", {}), last.get("robot_sim", {})
    f0, f1 = first.get("fields", {}), last.get("fields", {})
    rows = d["trials"]
    lags = [i["services"].get("robot_sim", {}).get("trial", 0) - i["services"].get("fields", {}).get("trial", 0)
            for i in d["infos"] if "robot_sim" in i["services"] and "fields" in i["services"]]

    def delta(a: dict, b: dict, key: str) -> int:
        return (b.get(key) or 0) - (a.get(key) or 0)

    return {
        "trials_judged": len(rows),
        "first_saccade_to_ball": sum(r["first_to_ball"] for r in rows),
        "trials_eyes_moved": sum(r["eye_movements"] > 0 for r in rows),
        "trials_ever_on_ball": sum(r["ever_on_ball"] for r in rows),
        "eye_movements": sum(r["eye_movements"] for r in rows),
        "first_landing_deg": [r["first_landing_deg"] for r in rows],
        "robot_sim_trials": delta(sim0, sim1, "trial"),
        "saccades_in_at_robot_sim": _ctr(sim1, SACCADE_KEY, "in") - _ctr(sim0, SACCADE_KEY, "in"),
        "stale": delta(sim0, sim1, "stale_saccades"),
        # robot_sim's motor counters (info `saccades`) start afresh with each trial, so the window's accepted
        # count is what reached it less what it dropped as stale; the eye movements the watcher saw confirm it
        "accepted": (_ctr(sim1, SACCADE_KEY, "in") - _ctr(sim0, SACCADE_KEY, "in")) - delta(sim0, sim1,
                                                                                            "stale_saccades"),
        "lag_trials": lags,
        "fields_trial_vs_robot_sim": [f1.get("trial"), sim1.get("trial")],
        "fields_frames": delta(f0, f1, "frames"),
        "camera_frames_sent": _ctr(sim1, CAMERA_KEY, "out") - _ctr(sim0, CAMERA_KEY, "out"),
        "shed_frames": delta(f0, f1, "shed_frames"),
        "input_timeouts": delta(f0, f1, "input_timeouts"),
        "skipped_steps": delta(f0, f1, "skipped_steps"),
        "fields_saccades": delta(f0, f1, "saccades"),
        "totals_at_end": {"fields": {k: f1.get(k) for k in ("frames", "shed_frames", "input_timeouts", "saccades",
                                                              "trial")},
                          "robot_sim": {"trial": sim1.get("trial"), "stale_saccades": sim1.get("stale_saccades"),
                                        "motor_this_trial": sim1.get("saccades")}},
    }


def _spread(xs: list) -> str:
    got = sorted(x for x in xs if x is not None)
    if not got:
        return "none (no movement settled)"
    return f"median {got[len(got) // 2]:.2f} deg, max {got[-1]:.2f} deg ({len(xs) - len(got)} without one)"


def write(a: argparse.Namespace) -> int:
    lines = []
    runs = []
    for spec in a.runs:
        label, _, path = spec.partition("=")
        d = json.loads(Path(path).read_text())
        runs.append((label, d, summary(d)))
    d0 = runs[0][1]
    lines += [f"# {a.title}", "",
              f"Written by `scripts/two_hosts_under_load.py write` from `scripts/two_hosts_under_load.py run` "
              f"outputs; machine: {d0['machine']}.", "", a.note, "",
              "| run | commit | hogs | load avg (1 min) at watch start / end | watched | trials judged | first "
              "saccade to the ball | trials the eyes moved | saccades at robot_sim: stale / not stale | fields' lag "
              "(trials behind robot_sim, per info query) | fields: frames answered of sent, shed, input timeouts |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, d, s in runs:
        la = d["loadavg"]
        n = s["trials_judged"]
        share = f"{s['first_saccade_to_ball']} of {n}" + (f" ({100 * s['first_saccade_to_ball'] / n:.0f} %)"
                                                           if n else "")
        lines.append(
            f"| {label} | {d['commit']} | {d['hogs']} | {la['watch_start'][0]:.1f} / {la['watch_end'][0]:.1f} | "
            f"{d['end_t'] - d['start_t']:.0f} s | {n} | {share} | {s['trials_eyes_moved']} of {n} | "
            f"{s['stale']} / {s['accepted']} | {min(s['lag_trials'], default='–')}-{max(s['lag_trials'], default='–')}"
            f" | {s['fields_frames']} of {s['camera_frames_sent']}, {s['shed_frames']}, {s['input_timeouts']} |")
    lines += ["", "Per run (the watcher's window; counters are differences between the first and last info "
              "query):", ""]
    for label, d, s in runs:
        lines += [f"- **{label}**: robot_sim began {s['robot_sim_trials']} trials; {s['saccades_in_at_robot_sim']} "
                  f"saccades reached it ({s['stale']} stale, {s['accepted']} not stale, so handed to motor control); "
                  f"the fields sent {s['fields_saccades']}; eye movements "
                  f"{s['eye_movements']}; trials ever settled on the ball {s['trials_ever_on_ball']} of "
                  f"{s['trials_judged']}; first landing error {_spread(s['first_landing_deg'])}; lag per query "
                  f"{s['lag_trials']}; skipped steps {s['skipped_steps']}; totals at the end {s['totals_at_end']}; "
                  f"services ready {d['ready_s']:.0f} s after host B's `deixis up`; load averages {d['loadavg']}."]
    Path(a.out).write_text("\n".join(lines) + "\n")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--hogs", type=int, default=2)
    r.add_argument("--seconds", type=float, default=120.0)
    r.add_argument("--every-s", type=float, default=15.0)
    r.add_argument("--json", required=True)
    w = sub.add_parser("write")
    w.add_argument("runs", nargs="+", metavar="LABEL=FILE")
    w.add_argument("--out", required=True)
    w.add_argument("--title", default="The live loop on two hosts, secured, under CPU hogs")
    w.add_argument("--note", default="")
    a = p.parse_args(argv)
    return run(a) if a.cmd == "run" else write(a)


def _commit() -> str:
    return provenance.commit()


def _machine() -> str:
    return provenance.machine()


if __name__ == "__main__":
    raise SystemExit(main())
