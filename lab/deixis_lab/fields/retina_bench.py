"""`deixis bench fields --model retina`: how fast the 2-D engine integrates, one trial and a batch.

Why its own figures: the 1-D bench's breakdown (FFT length, noise methods, float32, the torch back end) is the
1-D engine's; the 2-D engine has one path (float64, the compiled loop of retina_step.py with its noise drawn on
a second thread), so the figures are the single-trial rate (best and median of --repeats fresh trials after a
warm-up, the paper's incongruent inputs held, saccades on) against the live goal (3x real time), the batched
rate, and what a step draws; with the machine's load, since the CPU is shared.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from typing import Any

import numpy as np

from deixis_fields.retina import polar_to_degrees
from deixis_fields.retina_engine import RetinaEngine
from deixis_fields.spec import ModelSpec, Stimulus

GOAL_SINGLE = 3_000  # a single trial at 3x real time, so it keeps up live with room (1,000 steps/s at 1 ms a step)
WARM_UP_S = 1.0


def _stimuli() -> list[Stimulus]:
    """The incongruent scene: the ball, both pointing rays to -pi/6, the gaze drive."""
    x, y = polar_to_degrees(-2 * math.pi / 3, 80.0)
    return [Stimulus("object", x, 1.0, y=y), Stimulus("edge", 0.0, 1.0, direction=-math.pi / 6),
            Stimulus("flow", 0.0, 1.0, direction=-math.pi / 6), Stimulus("gaze_drive", 0.0, 4.0)]


def _rates(model: ModelSpec, batch: int, steps: int, repeats: int) -> tuple[list[float], list[float]]:
    """steps/s of `repeats` fresh engines of `batch` trials (the detector runs, no trial stops), by the wall
    clock and by the process's CPU time (both threads: what the work costs where the CPU is shared)."""
    wall, cpu = [], []
    for r in range(repeats):
        eng = RetinaEngine(model, [r] * batch, first_saccade=False)
        eng.set_stimuli(_stimuli())
        eng.step(8)
        t0, c0 = time.perf_counter(), time.process_time()
        eng.step(steps)
        wall.append(steps / (time.perf_counter() - t0))
        cpu.append(steps / max(time.process_time() - c0, 1e-9))
    return wall, cpu


def bench_retina(model: ModelSpec, args: argparse.Namespace) -> dict[str, Any]:
    """The figures (see the module docstring); `args`: bench.py's (steps, batch, batch_steps, repeats)."""
    eng = RetinaEngine(model, [0], first_saccade=False)
    eng.set_stimuli(_stimuli())
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < WARM_UP_S:  # numba loads its cache; the first second runs slow
        eng.step(200)
    singles, singles_cpu = _rates(model, 1, args.steps, args.repeats)
    batch = max(1, min(args.batch, 256))
    batched = max(_rates(model, batch, args.batch_steps, max(1, args.repeats // 2))[0]) * batch
    g = eng.grid
    return {"model": model.name, "engine": "retina (compiled, float64)", "grid": [g.nx, g.ny],
            "degrees_per_sample": g.step, "state_size_D": eng.D, "normals_per_trial_step": eng.D,
            "cpu_count": os.cpu_count(), "load_average_1min": round(os.getloadavg()[0], 2),
            "float64": {"single_steps_per_s": round(max(singles)),
                        "single_steps_per_s_median": round(float(np.median(singles))),
                        "single_steps_per_cpu_s": round(max(singles_cpu)),
                        "batch": batch, "batch_trial_steps_per_s": round(batched)},
            "goals": {"single_steps_per_s": GOAL_SINGLE, "single_met": max(singles) >= GOAL_SINGLE}}
