"""`deixis bench fields`: how fast the engine integrates the `paper` model, one trial and a batch.

Figures: single-trial steps/s, batched trial-steps/s (batch 1000), each in float64 (the default) and float32,
plus what bounds them, each measured alone on one core: the rate at which numpy draws normals (every
trial-step needs D fresh normals, one per unit and node), the noise blocks (draw + smoothing, which the engine
runs on a second thread), the kernel couplings of one batch step, and the machine's load average (the CPU is
shared, so the second thread only helps when a core is free). `--device cpu` (or cuda) adds the torch back end's
figures on that device, float64 and float32, with the numpy figures of the same run beside them.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from typing import Any

import numpy as np

from .engine import NOISE_CHUNK_STEPS, ROWS, Engine
from .protocol import Stimulus
from .spec import ModelSpec
from .torch_engine import torch_device
from .trial import make_engine

GOAL_SINGLE = 25_000
GOAL_BATCH = 250_000


def _stimuli() -> list[Stimulus]:
    return [Stimulus("object", -2 * math.pi / 3), Stimulus("edge", -math.pi / 6), Stimulus("flow", -math.pi / 6),
            Stimulus("gaze_drive", 0.0, 4.0)]


def _rate(model: ModelSpec, batch: int, steps: int, dtype: type, repeats: int, device: str = "numpy") -> float:
    """Best-of-`repeats` steps/s of an engine of `batch` trials (saccades on: the detector runs too)."""
    best = 0.0
    for r in range(repeats):
        eng = make_engine(model, [r] * batch, first_saccade=False, dtype=dtype, device=device)
        eng.set_stimuli(_stimuli())
        eng.step(NOISE_CHUNK_STEPS)
        t0 = time.perf_counter()
        eng.step(steps)
        best = max(best, steps / (time.perf_counter() - t0))
    return best


def bench(argv: list[str]) -> dict[str, Any]:
    ap = argparse.ArgumentParser(prog="deixis bench fields", description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="paper")
    ap.add_argument("--steps", type=int, default=2000, help="steps of the single-trial run")
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--batch-steps", type=int, default=48, help="steps of the batched run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--device", action="append", default=[],
                    help="also measure the torch back end on this device (cpu, cuda, cuda:N); repeatable")
    ap.add_argument("--torch-threads", type=int, default=1, help="torch's CPU threads for the torch figures")
    args = ap.parse_args(argv)
    for dev in args.device:
        try:
            torch_device(dev, args.torch_threads)
        except ValueError as exc:
            ap.error(f"--device: {exc}")
    model = ModelSpec.load(args.model)
    eng = Engine(model, [0])
    out: dict[str, Any] = {"model": model.name, "state_size_D": eng.D, "fft_length": eng.fft_len,
                           "batch": args.batch, "cpu_count": os.cpu_count(),
                           "load_average_1min": round(os.getloadavg()[0], 2),
                           "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "(unset)")}
    for name, dtype in (("float64", np.float64), ("float32", np.float32)):
        single = _rate(model, 1, args.steps, dtype, args.repeats)
        batched = _rate(model, args.batch, args.batch_steps, dtype, max(1, args.repeats - 1)) * args.batch
        out[name] = {"single_steps_per_s": round(single), "batch_trial_steps_per_s": round(batched)}
    for dev in args.device:
        import torch

        out[f"torch_{dev}"] = torch_figures = {"torch_threads": torch.get_num_threads()}
        for name, dtype in (("float64", np.float64), ("float32", np.float32)):
            single = _rate(model, 1, max(200, args.steps // 4), dtype, args.repeats, dev)
            batched = _rate(model, args.batch, args.batch_steps, dtype, max(1, args.repeats - 1), dev) * args.batch
            torch_figures[name] = {"single_steps_per_s": round(single), "batch_trial_steps_per_s": round(batched)}
    rng = np.random.default_rng(0)
    n = 2_000_000
    t0 = time.perf_counter()
    rng.standard_normal(n)
    normals = n / (time.perf_counter() - t0)
    big = Engine(model, list(range(args.batch)))
    noise = big.noise
    t0 = time.perf_counter()
    noise._fill(noise.raw, noise.block)
    noise_s = (time.perf_counter() - t0) / noise.C
    f = big.outputs()
    inp = np.zeros_like(f)
    t0 = time.perf_counter()
    for lo in range(0, args.batch, ROWS):
        big.kernel_couplings.add_to(f[lo:lo + ROWS], inp[lo:lo + ROWS])
    conv_s = time.perf_counter() - t0
    out["bounds"] = {
        "normals_per_s": round(normals),
        "rng_bound_trial_steps_per_s": round(normals / eng.D),
        "noise_blocks_ms_per_batch_step": round(noise_s * 1e3, 2),
        "noise_bound_trial_steps_per_s": round(args.batch / noise_s),
        "kernel_couplings_ms_per_batch_step": round(conv_s * 1e3, 2),
        "kernel_couplings_bound_trial_steps_per_s": round(args.batch / conv_s),
    }
    best64 = out["float64"]
    out["goals"] = {"single_steps_per_s": GOAL_SINGLE, "batch_trial_steps_per_s": GOAL_BATCH,
                    "single_met": best64["single_steps_per_s"] >= GOAL_SINGLE,
                    "batch_met": max(best64["batch_trial_steps_per_s"],
                                     out["float32"]["batch_trial_steps_per_s"]) >= GOAL_BATCH}
    return out
