"""The retina model on the two-object scene's timeline, no bus: does it hold the first object and follow the second?

Why this script: live (`deixis bench live --phases two_objects`) the eyes reached the first ball and often left it
for the second object about 1 s into the trial, while the hand still pointed at the first. A live run mixes the
model with the loop's lag, so this runs the model alone on the scene's timeline and puts the lag back as a
parameter: frames at 30 fps; each frame the engine integrates to the frame's time, then takes that frame's inputs
as retina_driver.py makes them (each object a 2-D Gaussian where it is seen from the current gaze, each network's
angle a ray from the head's straight-ahead point, the hand-motion input at that point while the flow network
reports a direction, or an older model file's motion_drive level);
at a saccade command p and ptr are remapped by its vector and every input is off until the eyes land `lag` s
after the command (the driver's suppression until landing), where they land on the motor field's own target.
Scored as the live bench (scoring.on_pointed_frames): the frames from the first on the first object to the end,
the retract (nothing pointed at) left out, frames in flight at the old gaze.
The timeline is the one a lock-step run of robot_sim's `two_objects` gave through the real front end (the fields'
DEBUG trace): the flow network from 0.1 to 0.3 s, the edge network from 0.167 s, both in the direction of the first
ball; nothing from 2.0 s (the hand pulls back); flow from 2.3 to 2.45 s and edge from 2.4 s to the end towards
the second ball. Positions are degrees from the head's straight-ahead line (the eye's view = world - gaze, the
small-angle form of what robot_sim renders).

    python scripts/retina_two_objects.py --lags 0.1,0.2,0.3,0.4 --trials 20 --json
    python scripts/retina_two_objects.py --first=-pi/2 --second=-pi/6 --lags 0.1 --trials 12 --json  # other scenes
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import platform
import re
import subprocess
import sys
import time
from typing import Any

import numpy as np

from deixis_fields.retina import polar_to_degrees
from deixis_fields.retina_engine import RetinaEngine
from deixis_fields.spec import ModelSpec, ProtocolSpec, Stimulus

log = logging.getLogger("retina_two_objects")

FIRST = polar_to_degrees(-2 * math.pi / 3, 80.0)  # the blue ball
SECOND = polar_to_degrees(-math.pi / 4, 80.0)  # the green one
FRAME_S = 1 / 30
ON_DEG = 5.0  # the live bench's "on the object" (scoring.ON_BALL_DEG)
SWITCH_S, HOLD2_S = 2.0, 2.5  # the hand turns at 2.0 s, holds the second object from 2.5 s (the scenario file)
RETRACT_S = 0.2  # while the hand pulls back nothing is pointed at (robot_sim's truth: phase "retract")


def pointing(t: float) -> tuple[tuple[float, float] | None, tuple[float, float] | None]:
    """(the edge ray's target, the flow ray's target) at time t (None: that network says nothing)."""
    if t < SWITCH_S:
        return (FIRST if t >= 0.167 else None), (FIRST if 0.1 <= t < 0.3 else None)
    return (SECOND if t >= 2.4 else None), (SECOND if 2.3 <= t < 2.45 else None)


def stimuli(gaze: tuple[float, float], t: float, c_motion: float,
            objects: tuple[tuple[float, float], ...] = (FIRST, SECOND)) -> list[Stimulus]:
    """One frame's inputs as retina_driver.py makes them, seen from `gaze` (degrees)."""
    out = [Stimulus("object", o[0] - gaze[0], 1.0, y=o[1] - gaze[1]) for o in objects]
    hand = (-gaze[0], -gaze[1])  # the features' fovea: the head's straight-ahead point in the eye's view
    edge, flow = pointing(t)
    for name, target in (("edge", edge), ("flow", flow)):
        if target is not None:
            d = math.atan2(target[1] - gaze[1] - hand[1], target[0] - gaze[0] - hand[0])
            out.append(Stimulus(name, hand[0], 1.0, y=hand[1], direction=d))
    if flow is not None and c_motion:
        out.append(Stimulus("motion_drive", 0.0, c_motion))
    if flow is not None:  # the hand where the flow network sees it move (a model without the input ignores it)
        out.append(Stimulus("hand_motion", hand[0], 1.0, y=hand[1]))
    return out


def trial(model: ModelSpec, seed: int, k: int, lag_s: float, duration_s: float = 4.0,
          trace: bool = False) -> dict[str, Any]:
    """One trial: the frames, the commands and where the eyes were on each frame."""
    eng = RetinaEngine(model, [seed], [k], ProtocolSpec.load("retina").saccade(), first_saccade=False)
    c_motion = float(model.params().get("c_motion_g", 0.0)) if "motion_drive" in eng.inputs_spec else 0.0
    gaze, flight_until, pending = (0.0, 0.0), None, (0.0, 0.0)
    bg = [Stimulus("gaze_drive", 0.0, 4.0)]
    commands: list[dict[str, Any]] = []
    # t, gaze error to the object pointed at now (None: none; the eyes' frames in flight count, at the old gaze,
    # as the live bench counts every frame), to the first object
    frames: list[tuple[float, float | None, float]] = []
    rows = []
    for n in range(round(duration_s / FRAME_S) + 1):
        t = n * FRAME_S
        step = round(t * 1000)
        onsets = [e for e in eng.step(step - eng.t) if e.offset is None] if step > eng.t else []
        if flight_until is not None and t >= flight_until - 1e-9:
            gaze, flight_until = (gaze[0] + pending[0], gaze[1] + pending[1]), None
        for e in onsets:
            v = (float(e.landing), float(getattr(e, "landing_y", 0.0)))
            eng.remap(["p", "ptr"], v[0], v[1])
            commands.append({"t_s": t, "onset_step": e.onset, "target_deg": v})
            pending, flight_until = v, t + lag_s
        seen = [] if flight_until is not None else stimuli(gaze, t, c_motion, (FIRST, SECOND))
        eng.set_stimuli(bg + [s for s in seen if s.input in eng.inputs_spec])
        pointed = FIRST if t < SWITCH_S else None if t < SWITCH_S + RETRACT_S else SECOND
        frames.append((t, math.dist(gaze, pointed) if pointed else None, math.dist(gaze, FIRST)))
        if trace:
            v = 1 / (1 + np.exp(-eng.betaN * eng.V[0]))
            extra = {f"sum_{f}": round(float((1 / (1 + np.exp(-eng.betaF[i] * eng.U[0, i]))).sum()), 2)
                     for i, f in enumerate(eng.fields) if f == "m"}
            rows.append({"t": round(t, 3), **{k2: round(float(x), 2) for k2, x in zip(eng.nodes, v, strict=True)},
                         **extra,
                         "gaze": [round(gaze[0], 1), round(gaze[1], 1)], "moving": flight_until is not None})
    first = next((i for i, f in enumerate(frames) if f[2] <= ON_DEG), None)
    after = [f for f in frames[first:] if f[1] is not None] if first is not None else []
    left = next((f[0] for f in after if f[0] < SWITCH_S and f[2] > ON_DEG), None)
    out = {"trial": k, "lag_s": lag_s, "commands": commands,
           "on_pointed": [sum(f[1] <= ON_DEG for f in after), len(after)],
           "left_first_s": left,
           "followed": any(c["t_s"] >= HOLD2_S - 1e-9 for c in commands),
           "final_error_deg": frames[-1][1] if frames else None}
    if trace:
        out["trace"] = rows
    return out


def angle(text: str) -> float:
    """An image angle: radians, or a multiple of pi as a user writes it ("-pi/2", "-2*pi/3", "0.25pi")."""
    m = re.fullmatch(r"(-?)(\d*\.?\d*)\*?pi(?:/(\d+(?:\.\d+)?))?", text.replace(" ", ""))
    if m is None:
        return float(text)
    return (-1.0 if m[1] else 1.0) * (float(m[2]) if m[2] else 1.0) * math.pi / (float(m[3]) if m[3] else 1.0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lags", default="0.1,0.2,0.3,0.4", help="seconds from a command to the eyes' landing")
    ap.add_argument("--trials", type=int, default=10, help="trials per lag")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--model", default="retina", help="a model name or file (e.g. an earlier retina.toml)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="a model parameter")
    ap.add_argument("--trace", action="store_true", help="the nodes frame by frame (trial 0 of each lag)")
    ap.add_argument("--json", action="store_true", help="one JSON object on stdout")
    ap.add_argument("--first", default=None, metavar="ANGLE", help="the first object's image angle at 80 px (a "
                    "scene the scenario file does not have, e.g. -pi/2: the same timeline; default -2pi/3)")
    ap.add_argument("--second", default=None, metavar="ANGLE", help="the second object's (default -pi/4)")
    a = ap.parse_args(argv)
    global FIRST, SECOND
    for name, text in (("FIRST", a.first), ("SECOND", a.second)):
        if text is not None:
            globals()[name] = polar_to_degrees(angle(text), 80.0)
    logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stderr)
    model = ModelSpec.load(a.model)
    for kv in a.set:
        name, value = kv.split("=", 1)
        model.set_param(name, float(value))
    t0, load0 = time.monotonic(), os.getloadavg()[0]
    lags = {}
    for lag in [float(x) for x in a.lags.split(",")]:
        rows = [trial(model, a.seed, k, lag, trace=a.trace and k == 0) for k in range(a.trials)]
        on = sum(r["on_pointed"][0] for r in rows)
        tot = sum(r["on_pointed"][1] for r in rows)
        lags[f"{lag:g}"] = {
            "on_pointed_share": on / tot if tot else None,
            "followed": sum(r["followed"] for r in rows), "trials": len(rows),
            "left_first_early": sum(r["left_first_s"] is not None for r in rows),
            "saccades_per_trial": float(np.mean([len(r["commands"]) for r in rows])),
            "per_trial": rows}
        log.info("lag %.2f s: on the pointed object %.1f %%, followed %d/%d, left the first early %d, %.2f "
                 "saccades/trial", lag, 100 * (on / tot if tot else 0), lags[f"{lag:g}"]["followed"], len(rows),
                 lags[f"{lag:g}"]["left_first_early"], lags[f"{lag:g}"]["saccades_per_trial"])
    commit = subprocess.run(["git", "describe", "--always", "--dirty"], capture_output=True, text=True).stdout.strip()
    out = {"commit": commit, "machine": f"{platform.processor() or platform.machine()}, Python "
           f"{platform.python_version()}", "seed": a.seed, "model": a.model, "set": a.set,
           "objects_deg": [list(FIRST), list(SECOND)],
           "load_avg_1m": [load0, os.getloadavg()[0]], "wall_s": time.monotonic() - t0,
           "lags": lags}
    if a.json:
        json.dump(out, sys.stdout)
        sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
