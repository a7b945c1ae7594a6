"""`deixis bench live`: the robot as a user runs it, looping in real time, judged from a separate bus client.

Why: the lock-step experiment scores trials that end after the first saccade in the scene the model was tuned
on; a user's `deixis up` loops for minutes, makes many saccades and meets other scenes. This starts the same
services as `deixis up` (each `deixis service NAME` in its own process, on a router of its own), robot_sim
looping a scenario in real time, and observes only what crosses the bus: per trial every saccade, where the
eyes were on every frame (SceneTruth.gaze_to_ball_deg), and which trials each stage answered. Phases, each
with every service started afresh (so trial ids restart at 0 in all of them):

- `scenario`: the scenario as shipped (default congruent);
- `ball_elsewhere`: the same with the ball at another image angle and distance (robot_sim's overrides);
- `two_objects`: run when robot_sim has a scenario of that name (the share of frames on the object pointed
  at now, the time from the second hold to the next saccade); otherwise the output says it was not run;
- `places` (asked for by name): the scenario with the ball at each of `PLACES` in turn, the other services
  kept running and robot_sim started afresh per place, each place's share of frames on the ball.

`--models paper,retina` runs the phases once per fields model (`fields.model`), every figure under its model.

The trial in progress when a phase stops is left out. The scoring rules and tolerances are scoring.RULES.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

from deixis_experiment import scoring
from deixis_experiment.launcher import ProcessLauncher, ServiceFailed, processes, wait_live
from deixis_experiment.observer import Observer, TrialRecord
from deixis_experiment.paper import ON_POINTED_GOAL, TWO_OBJECTS
from deixis_experiment.runner import STAGES
from deixis_experiment.stats import describe
from deixis_proto import ACK, EDGES, FLOW, GAZE, OBJECTS, POINTING, SACCADE, TRUTH, Topic
from deixis_runtime.polling import free_port, wait_for

log = logging.getLogger("deixis.bench.live")
# which message type shows that a stage answered a trial's frames
STAGE_TYPES = {"robot_sim": "SceneTruth", "perception": "Objects", "features": "EdgeFeatures",
               "gesture_nets": "PointingEstimate", "fields": "StepAck"}
PHASES = ("scenario", "ball_elsewhere", TWO_OBJECTS, "places")
DEFAULT_PHASES = ("scenario", "ball_elsewhere", TWO_OBJECTS)
# the places phase's ball positions, as (right, down) pixels from the image centre of a 240-px-high image
# (robot_sim scales its distances with the height): over the table, the image's lower half, straight below the
# gaze at three distances (the last 30 px from the bottom edge), 30 px from the left and right edges, the
# paper's place and its mirror image, and places between
PLACES_PX = ((0.0, 80.0), (0.0, 40.0), (0.0, 89.5), (-129.5, 40.0), (129.5, 40.0), (-40.0, 69.3), (40.0, 69.3),
             (-60.0, 60.0), (60.0, 60.0), (-100.0, 20.0), (100.0, 20.0), (-100.0, 80.0), (100.0, 80.0),
             (30.0, 30.0))
GOALS = {"on_ball_share": 0.9, "final_error_deg": 5.0, "on_pointed_share": ON_POINTED_GOAL}


def parse(argv: list[str]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="deixis bench live", description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="wall time robot_sim runs in each phase")
    ap.add_argument("--scenario", default="congruent", help="robot_sim's scenario to loop")
    ap.add_argument("--fps", type=float, default=30.0, help="robot_sim's frame rate (real time)")
    ap.add_argument("--ball-angle-rad", type=float, default=-1.2, help="ball_elsewhere: the ball's image angle")
    ap.add_argument("--ball-distance-px", type=float, default=120.0,
                    help="ball_elsewhere: the ball's distance from the image centre")
    ap.add_argument("--phases", default=",".join(DEFAULT_PHASES),
                    help=f"comma-separated subset of {', '.join(PHASES)} (the scenario itself is --scenario)")
    ap.add_argument("--viewer", action="store_true", help="run the viewer too (on free ports), as `deixis up` does")
    ap.add_argument("--set", action="append", default=[], metavar="SERVICE.KEY=VALUE", help="a service setting")
    ap.add_argument("--logs", default=None, help="folder for the services' logs (default: a temporary one)")
    ap.add_argument("--models", default="", help="comma-separated fields models (paper, retina) to run the phases "
                                                 "for, one after the other (default: the one fields.model says)")
    ap.add_argument("--place-seconds", type=float, default=20.0, help="places: wall time robot_sim runs per place")
    a = ap.parse_args(argv)
    unknown = [p for p in a.phases.split(",") if p and p not in PHASES]
    if unknown:  # a misspelt phase ran nothing and printed an empty result
        ap.error(f"--phases: no phase {', '.join(map(repr, unknown))} (phases: {', '.join(PHASES)}; the scenario "
                 f"the first one loops is --scenario)")
    return a


def bench(argv: list[str]) -> dict[str, Any]:
    from deixis_experiment.cli import parse_settings

    a = parse(argv)
    settings = parse_settings(a.set)
    logs = Path(a.logs) if a.logs else Path(tempfile.mkdtemp(prefix="deixis-live-"))
    models = [m for m in a.models.split(",") if m]
    if models:  # every phase once per model, each under its own logs
        runs = {m: _bench(a, {**settings, "fields": {**settings.get("fields", {}), "model": m}}, logs / m)
                for m in models}
        first = runs[models[0]]
        return {**{k: v for k, v in first.items() if k not in ("phases", "logs")},
                "models": {m: {"phases": r["phases"], "logs": r["logs"]} for m, r in runs.items()}}
    return _bench(a, settings, logs)


def _bench(a: argparse.Namespace, settings: dict[str, dict[str, Any]], logs: Path) -> dict[str, Any]:
    sim = {"clock": "realtime", "frame_rate_hz": a.fps, "trials": 0, **settings.get("robot_sim", {})}
    wanted = [p for p in a.phases.split(",") if p]
    phases: dict[str, Any] = {}
    if "scenario" in wanted:
        phases["scenario"] = run_phase("scenario", {**sim, "scenario": a.scenario}, a, settings, logs)
    if "ball_elsewhere" in wanted:
        moved = {**sim, "scenario": a.scenario, "ball_angle_rad": a.ball_angle_rad,
                 "ball_distance_px": a.ball_distance_px}
        phases["ball_elsewhere"] = run_phase("ball_elsewhere", moved, a, settings, logs)
    if TWO_OBJECTS in wanted:
        from deixis_robot_sim.scenario import BUILTIN

        if TWO_OBJECTS in BUILTIN:
            # perception's defaults, as `deixis up` gives them: told no colours, it sees both balls
            phases[TWO_OBJECTS] = run_phase(TWO_OBJECTS, {**sim, "scenario": TWO_OBJECTS}, a, settings, logs)
        else:
            phases[TWO_OBJECTS] = {"run": False, "why": f"robot_sim has no scenario named {TWO_OBJECTS!r} "
                                                        f"(built-in: {', '.join(BUILTIN)})"}
    if "places" in wanted:
        phases["places"] = run_places({**sim, "scenario": a.scenario}, a, settings, logs)
    return {"commit": commit(), "seconds_per_phase": a.seconds, "fps": a.fps, "scenario": a.scenario,
            "goals": {"on_ball_share_after_first_fixation": f">= {GOALS['on_ball_share']:.0%} of the frames "
                                                            "(pooled over the trials)",
                      "final_gaze_error_deg": f"median <= {GOALS['final_error_deg']:g}",
                      "trials_seen_by_each_stage": "all equal",
                      "on_pointed_share (two_objects)": f">= {GOALS['on_pointed_share']:.0%}"},
            "rules": scoring.RULES, "phases": phases, "logs": str(logs)}


def run_phase(name: str, sim: dict[str, Any], a: argparse.Namespace, settings: dict[str, dict[str, Any]],
              logs: Path) -> dict[str, Any]:
    """Every service afresh, robot_sim looping for `a.seconds`, then the figures of the complete trials."""
    obs = Observer()
    try:
        with processes(logs / name, "bench-live") as (launcher, bus):
            topics: tuple[Topic[Any], ...] = (TRUTH, GAZE, SACCADE, ACK, OBJECTS, EDGES, FLOW, POINTING)
            for topic in topics:
                bus.subscribe(topic, obs.add)
            stages = [*STAGES, "fields"]
            for stage in stages:
                launcher.start(stage, settings.get(stage, {}))
            if a.viewer:
                launcher.start("viewer", {"grpc_port": free_port(), "web_port": free_port(),
                                          **settings.get("viewer", {})})
            wait_live(bus, stages, 120, launcher)
            launcher.start("robot_sim", sim)
            wait_live(bus, ["robot_sim"], 60, launcher)
            t0, load0 = time.monotonic(), os.getloadavg()[0]
            wait_for(lambda: _failed(launcher) or time.monotonic() - t0 >= a.seconds, a.seconds + 5,
                     interval_s=0.2, what=f"{a.seconds:g} s of the {name} phase")
            wall_s = time.monotonic() - t0
            launcher.stop("robot_sim")
            _drain(obs)
    except ServiceFailed as e:
        return {"run": False, "why": f"a service failed: {e}"}
    out = figures(obs, sim)
    out["wall_s"] = wall_s
    out["load_avg_1m"] = [load0, os.getloadavg()[0]]  # the machine's load at the phase's start and end
    return out


def place_of(right_px: float, down_px: float) -> tuple[float, float]:
    """A ball place as robot_sim's (ball_angle_rad, ball_distance_px): the image angle (y up) and distance."""
    return math.atan2(-down_px, right_px), math.hypot(right_px, down_px)


def run_places(sim: dict[str, Any], a: argparse.Namespace, settings: dict[str, dict[str, Any]],
               logs: Path) -> dict[str, Any]:
    """The scenario with the ball at each of PLACES_PX: the stages and fields started once, robot_sim afresh per
    place for `a.place_seconds` (a new run of robot_sim starts the fields' trial afresh), each place scored on
    its complete trials as a phase is."""
    holder = {"obs": Observer()}
    rows = []
    try:
        with processes(logs / "places", "bench-live") as (launcher, bus):
            topics: tuple[Topic[Any], ...] = (TRUTH, GAZE, SACCADE, ACK, OBJECTS, EDGES, FLOW, POINTING)
            for topic in topics:
                bus.subscribe(topic, lambda m: holder["obs"].add(m))
            stages = [*STAGES, "fields"]
            for stage in stages:
                launcher.start(stage, settings.get(stage, {}))
            wait_live(bus, stages, 120, launcher)
            for right, down in PLACES_PX:
                angle, distance = place_of(right, down)
                here = {**sim, "ball_angle_rad": angle, "ball_distance_px": distance}
                holder["obs"] = obs = Observer()
                launcher.start("robot_sim", here)
                wait_live(bus, ["robot_sim"], 60, launcher)
                end, load0 = time.monotonic() + a.place_seconds, os.getloadavg()[0]
                wait_for(lambda end=end: _failed(launcher) or time.monotonic() >= end,  # type: ignore[misc]
                         a.place_seconds + 5, interval_s=0.2, what=f"{a.place_seconds:g} s at a place")
                launcher.stop("robot_sim")
                _drain(obs)
                fig = figures(obs, here)
                rows.append({"px_from_centre": [right, down], "ball_angle_rad": angle, "ball_distance_px": distance,
                             "load_avg_1m": [load0, os.getloadavg()[0]],
                             **{k: fig[k] for k in ("trials", "trials_reaching_the_ball",
                                                    "on_ball_share_after_first_fixation",
                                                    "on_ball_frames_after_first_fixation", "on_ball_goal_met",
                                                    "saccades_per_trial", "final_gaze_error_deg",
                                                    "first_landing_error_deg")}})
    except ServiceFailed as e:
        return {"run": False, "why": f"a service failed: {e}", "places": rows}
    met = [r["on_ball_goal_met"] for r in rows]
    return {"run": True, "seconds_per_place": a.place_seconds, "places": rows, "places_meeting_goal": sum(met),
            "places_scored": len(met), "on_ball_goal": GOALS["on_ball_share"]}


def _failed(launcher: ProcessLauncher) -> bool:
    dead = launcher.failed()
    if dead:
        raise ServiceFailed("; ".join(f"{k} exited: {v}" for k, v in dead.items()))
    return False


def _drain(obs: Observer, quiet_s: float = 0.5, timeout_s: float = 5.0) -> None:
    """robot_sim has stopped: let the stages answer its last frames, until nothing new arrived for `quiet_s`
    (in real time a stage may skip frames, so "every frame answered" is not a condition to wait for)."""
    last: list[Any] = [None, time.monotonic()]

    def quiet() -> bool:
        now, counts = time.monotonic(), obs.seen()
        if counts != last[0]:
            last[:] = [counts, now]
        return now - last[1] >= quiet_s

    try:
        wait_for(quiet, timeout_s, interval_s=0.1, what="the stages' last answers")
    except TimeoutError:
        log.warning("messages still arriving %.1f s after robot_sim stopped", timeout_s)


def figures(obs: Observer, sim: dict[str, Any]) -> dict[str, Any]:
    """The phase's figures over its complete trials (the last trial seen, cut off by the stop, is left out)."""
    all_trials = [t for t in obs.snapshot() if t.frames]
    trials = all_trials[:-1]
    rows = [_row(t) for t in trials]
    counts = [scoring.on_ball_frames(t) for t in trials]
    on, after = sum(c[0] for c in counts), sum(c[1] for c in counts)
    pooled = on / after if after else None
    finals = [r["final_error_deg"] for r in rows]
    final = describe(finals)
    out: dict[str, Any] = {
        "run": True, "robot_sim": {k: v for k, v in sim.items() if k not in ("clock", "trials")},
        "trials": len(trials), "trials_left_out": len(all_trials) - len(trials),
        "frames": sum(t.frames for t in trials),
        "saccades_per_trial": describe([r["saccades"] for r in rows]),
        "saccades_the_eyes_made_per_trial": describe([r["saccades_moved"] for r in rows]),
        "trials_reaching_the_ball": sum(r["first_fixation_seq"] is not None for r in rows),
        "on_ball_share_after_first_fixation": pooled,
        "on_ball_frames_after_first_fixation": [on, after],
        "on_ball_share_per_trial": describe([r["on_ball_share"] for r in rows]),
        "on_ball_goal_met": pooled is not None and pooled >= GOALS["on_ball_share"],
        "final_gaze_error_deg": final,
        "final_error_goal_met": final["median"] is not None and final["median"] <= GOALS["final_error_deg"],
        "first_landing_error_deg": describe([r["first_landing_error_deg"] for r in rows]),
        "every_landing_error_deg": describe([e for r in rows for e in r["landing_errors_deg"]]),
        **stage_agreement(obs, [t.index for t in trials]),
        "per_trial": rows,
    }
    if sim.get("scenario") == TWO_OBJECTS:
        out.update(scoring.two_object_figures(trials))
    return out


def _row(t: TrialRecord) -> dict[str, Any]:
    """The trial's summary (the experiment's per-trial figures), with the live bench's additions."""
    r = t.summary()
    s = r["saccade_list"]
    return {**{k: r[k] for k in ("trial", "frames", "saccades", "first_fixation_seq", "on_ball_share",
                                 "final_error_deg")},
            "saccades_moved": sum(x["landed_seq"] is not None for x in s),
            "first_landing_error_deg": r["landing_error_deg"],
            "landing_errors_deg": [x["landing_error_deg"] for x in s if x["landing_error_deg"] is not None],
            "winners": [x["winner"] for x in s]}


def stage_agreement(obs: Observer, trials: list[int]) -> dict[str, Any]:
    """How many of the complete trials each stage answered at least one frame of; all equal is the goal."""
    seen = obs.seen()
    per = {stage: sorted(set(seen.get(kind, {})) & set(trials)) for stage, kind in STAGE_TYPES.items()}
    return {"trials_seen_by_stage": {k: len(v) for k, v in per.items()},
            "stages_agree": len({tuple(v) for v in per.values()}) == 1,
            "frames_answered_by_stage": {stage: sum(n for k, n in seen.get(kind, {}).items() if k in trials)
                                         for stage, kind in STAGE_TYPES.items()}}


def commit() -> str | None:
    """The checkout's commit (with `-dirty` when it has changes), so figures name what they measured."""
    try:
        return subprocess.run(["git", "describe", "--always", "--dirty"], capture_output=True, text=True,
                              cwd=Path(__file__).parent, timeout=5).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None
