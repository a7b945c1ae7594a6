"""The fields engine beside its measured normal-draw bound; batch 1 with its noise drawn ahead; the 2-D model's speed.

    deixis bench fields --json > bench.json
    deixis bench fields --model retina --json > retina.json
    python scripts/draw_bound_results.py --bench bench.json --retina retina.json --out docs/results/fields-draw-bound.md

From `deixis bench fields --json`: each rate with the bound of the same run (`*_draw_bound_*`: the step's
normal draws alone, as the engine makes them, one core) and its share of it, first as the bench's long runs,
then paired (`paired_*`: engine and bound alternated in short windows, the best of each, and the draws' share of
the engine's CPU time). Then, measured here, alternated --rounds times: trials of `paper`'s object scenario at
batch 1 as run_condition runs them (one engine reseeded for each trial, 25-step requests) with the noise drawn
ahead past each request (now), only within each request (before), and with a new engine per trial.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import time
from pathlib import Path

from deixis_lab import provenance


def _batch_one(trials: int, rounds: int) -> dict:
    from deixis_fields.noise import block as noise  # the module whose LOOKAHEAD_STEPS a new engine reads
    from deixis_fields.spec import ModelSpec, ProtocolSpec
    from deixis_fields.trial import TrialSetup, run_condition

    setup = TrialSetup(ModelSpec.load("paper"), ProtocolSpec.load("paper"), seed=0, batch=1)
    run_condition(setup, "object", 2)  # warm: numba's loops loaded
    ahead = noise.LOOKAHEAD_STEPS
    times: dict[str, list[float]] = {"ahead": [], "within": [], "engine_per_trial": []}
    onsets: dict[str, list[int]] = {}
    for r in range(rounds):
        for name in (list(times) if r % 2 == 0 else list(times)[::-1]):
            noise.LOOKAHEAD_STEPS = 0 if name == "within" else ahead
            t0 = time.perf_counter()
            if name == "engine_per_trial":
                res = [run_condition(setup, "object", 1, first=k) for k in range(trials)]
                onsets[name] = [int(x.onset[0]) for x in res]
            else:
                onsets[name] = run_condition(setup, "object", trials).onset.tolist()
            times[name].append(time.perf_counter() - t0)
    noise.LOOKAHEAD_STEPS = ahead
    return {"trials": trials, "rounds": rounds, "lookahead_steps": ahead,
            **{f"{k}_s": [round(x, 3) for x in v] for k, v in times.items()},
            "same_trials": onsets["ahead"] == onsets["within"] == onsets["engine_per_trial"],
            "ahead_over_within": round(min(times["within"]) / min(times["ahead"]), 3),
            "ahead_over_engine_per_trial": round(min(times["engine_per_trial"]) / min(times["ahead"]), 3),
            "load_average_1min": round(os.getloadavg()[0], 2)}


def _paired_rows(b: dict) -> list[str]:
    rows = []
    for name in ("float64", "float32"):
        for run, key in (("single, one request a window", "paired_single"), (f"batch {b['batch']}", "paired_batch")):
            f = b[name][key]
            rows.append(f"| {name} | {run} | {f['trial_steps_per_s']:,} | {f['draw_bound_trial_steps_per_s']:,} | "
                        f"{f['of_draw_bound']:.2f} | {f['noise_bound_trial_steps_per_s']:,} | "
                        f"{f['of_noise_bound']:.2f} | {f['cpu_us_per_trial_step']:.1f} / "
                        f"{f['draws_cpu_us_per_trial_step']:.1f} = {f['of_draw_bound_cpu']:.2f} |")
        f = b[name]["paired_single"]
        for req in (25, 33):
            for tail, how in (("", "drawn ahead"), ("_drawn_within_requests", "only within requests")):
                g = f[f"in_requests_of_{req}{tail}"]
                if g["lookahead_steps"]:
                    how += f" (drawn when needed {g.get('serial_switches', 0)} times: no free core)"
                rows.append(f"| {name} | single, requests of {req}, {how} | {g['trial_steps_per_s']:,} | | "
                            f"{g['of_draw_bound']:.2f} | | | {g['of_draw_bound_cpu']:.2f} |")
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bench", required=True, help="a `deixis bench fields --json` output")
    ap.add_argument("--retina", help="a `deixis bench fields --model retina --json` output")
    ap.add_argument("--out", required=True)
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--note", default="")
    ap.add_argument("--batch-one", help="the batch-1 figures this script printed before (JSON), not measured again")
    a = ap.parse_args(argv)
    b = json.loads(Path(a.bench).read_text())
    one = json.loads(Path(a.batch_one).read_text()) if a.batch_one else _batch_one(a.trials, a.rounds)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    cpu = provenance.cpu()
    rows = []
    for name in ("float64", "float32"):
        f = b[name]
        rows.append(f"| {b['noise_method']} (default), {name} | single | {f['single_steps_per_s']:,} | "
                    f"{f['single_draw_bound_steps_per_s']:,} | {f['single_of_draw_bound']:.2f} |")
        rows.append(f"| {b['noise_method']} (default), {name} | batch {b['batch']} | "
                    f"{f['batch_trial_steps_per_s']:,} | {f['batch_draw_bound_trial_steps_per_s']:,} | "
                    f"{f['batch_of_draw_bound']:.2f} |")
    for method, figs in b["noise_methods"].items():
        for model in ("paper", "iowa"):
            f = figs[model]
            rows.append(f"| {method}, {model}, float64 | single | {f['single_steps_per_s']:,} | "
                        f"{f['single_draw_bound_steps_per_s']:,} | {f['single_of_draw_bound']:.2f} |")
            rows.append(f"| {method}, {model}, float64 | batch {b['batch']} | {f['batch_trial_steps_per_s']:,} | "
                        f"{f['batch_draw_bound_trial_steps_per_s']:,} | {f['batch_of_draw_bound']:.2f} |")
    drawn = ", ".join(f"{m} {figs['noise_drawn_per_step_used']}" for m, figs in b["noise_methods"].items())
    lines = [
        "# The fields engine beside its normal-draw bound; batch 1 with its noise drawn ahead", "",
        f"Written by `scripts/draw_bound_results.py` from a `deixis bench fields --json` run and its own batch-1 "
        f"runs at commit {commit}, on {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}; the "
        f"bench's load average at its start: {b['load_average_1min']} (1 min), the batch-1 runs' at their end: "
        f"{one['load_average_1min']}.", "", a.note, "",
        "The bound: the step's normal draws alone, as the engine makes them (each trial's own generator filling "
        "its block of steps in the engine's own buffer, one core; `bench.py` `_draws`), in the same bench run as "
        "the rate beside it; in the paired table also the noise bound, the draws and their transforms (the "
        "convolved method's smoothing, the spectral one's synthesis: a whole noise block as the thread makes it).",
        "",
        "## Paired: the engine and its bound alternated in short windows", "",
        f"Each round times a window of the engine ({b['float64']['paired_single']['window_steps']} steps of a "
        f"single trial, {b['float64']['paired_batch']['window_steps']} of the batch) and then one block of the "
        f"bound's draws, {b['float64']['paired_single']['rounds']} rounds (the batch's "
        f"{b['float64']['paired_batch']['rounds']}); the best window of each. The last column is the load-free "
        "view: the engine's CPU time a trial-step (both threads, what it drew ahead included) against the "
        "draws' alone. On two free cores the wall-clock share can reach at most about twice it (the draws on "
        "one thread, the rest on the other).", "",
        "| dtype | run | engine (trial-steps/s) | draw bound | share | noise bound (draws + transforms) | share "
        "| CPU µs a trial-step: engine / draws = share |",
        "|---|---|---|---|---|---|---|---|", *_paired_rows(b), "",
        "## The bench's long runs (as before)", "",
        "| engine | run | rate (trial-steps/s) | draw bound (trial-steps/s) | share of the bound |",
        "|---|---|---|---|---|", *rows, "",
        f"Noise steps drawn per step integrated by a trial run as run_condition runs it (the lookahead's price: "
        f"what it drew past the trial's end, on the thread): {drawn}.", "",
        "## Batch 1 as run_condition runs it", "",
        f"`paper` object scenario, {one['trials']} trials, 25-step requests, alternated {one['rounds']} times: "
        f"the noise drawn ahead ({one['lookahead_steps']} steps past each request; now) "
        f"{min(one['ahead_s']):.2f} s at best ({', '.join(map(str, one['ahead_s']))}); drawn only within each "
        f"request {min(one['within_s']):.2f} s ({', '.join(map(str, one['within_s']))}): "
        f"**{one['ahead_over_within']:.2f}x**; a new engine per trial (drawn ahead) "
        f"{min(one['engine_per_trial_s']):.2f} s ({', '.join(map(str, one['engine_per_trial_s']))}): "
        f"{one['ahead_over_engine_per_trial']:.2f}x. The same trials: "
        f"{'yes' if one['same_trials'] else 'NO'}.", ""]
    if a.retina:
        r = json.loads(Path(a.retina).read_text())
        f = r["float64"]
        lines += ["## The 2-D retina model (`deixis bench fields --model retina --json`)", "",
                  f"Grid {r['grid'][0]} x {r['grid'][1]} at {r['degrees_per_sample']} deg a sample, D = "
                  f"{r['state_size_D']}; load average {r['load_average_1min']}: a single trial "
                  f"**{f['single_steps_per_s']:,} steps/s** at best (median {f['single_steps_per_s_median']:,}; "
                  f"{f['single_steps_per_cpu_s']:,} steps per CPU second), goal {r['goals']['single_steps_per_s']:,}: "
                  f"{'met' if r['goals']['single_met'] else 'NOT met'}; batch {f['batch']}: "
                  f"{f['batch_trial_steps_per_s']:,} trial-steps/s.", ""]
    Path(a.out).write_text("\n".join(lines))
    print(json.dumps(one))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
