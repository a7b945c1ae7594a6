"""`deixis bench fields`: how fast the engine integrates the `paper` model, one trial and a batch.

Figures: single-trial steps/s (the best and the median of --repeats fresh trials, after a 1-s warm-up) and batched
trial-steps/s (batch 1000), each in float64 (the default) and float32, with the default noise method (`step`:
"compiled" where the step runs the numba back end's loops, else "numpy"; `backend`: its name); then, per noise
method ("convolved", the default, and "spectral", the faster synthesis from 2.5x fewer normals) in the same run, so
that they compare as ratios on a shared machine: the `paper` and `iowa` models' single and batched rates (float64)
and what bounds them, each measured alone on one core: the draw (numpy's normals/s over the normals a trial-step
needs; beside every rate, `*_draw_bound_*`: the step's draws alone, each trial's generator filling its block in the
engine's buffer as the engine draws it, and the rate as a share of that, `*_of_draw_bound`), the noise blocks (draw
+ smoothing or synthesis, which the engine runs on a second thread), the kernel couplings of one batch step (the
transforms and the spectral product) and the rest of the step; and how much noise a stopping trial draws per step it
integrates (the lookahead's price: what it draws past the trial's end, on the thread). `paired_single` and
`paired_batch` set the engine beside its draw bound alternated in short windows (`_paired`: the ratio within one run
that a shared machine's load does not tilt), a single trial also in requests of 25 and 33 steps (run_condition's, a
live frame's) with the noise drawn ahead past each request and, beside it, only within it. The machine's load
average is printed too (the CPU is shared, so the second thread only helps when a core is free). `--device cpu` (or
cuda) adds the torch back end's figures on that device, float64 and float32, with the numpy figures of the same run
beside them."""

from __future__ import annotations

import argparse
import math
import os
import time
from typing import Any

import numpy as np

from deixis_fields import noise as noise_mod
from deixis_fields.builder import build
from deixis_fields.noise import NOISE_METHODS
from deixis_fields.noise import block as noise_block
from deixis_fields.simulator import ROWS, Simulator
from deixis_fields.simulator.backends.numpy_backend import Couple
from deixis_fields.simulator.backends.torch_backend import torch_device
from deixis_fields.spec import ModelSpec, ProtocolSpec, Stimulus
from deixis_fields.trial import make_engine

GOAL_SINGLE = 25_000
NOISE_CHUNK_STEPS = 8  # steps taken before timing: the noise's first block drawn, the loops loaded
GOAL_BATCH = 250_000
WARM_UP_S = 1.0


def _sim(model: ModelSpec, seeds: list[int], saccade: Any = None, first_saccade: bool = True,
         dtype: type = np.float64, noise_method: str | None = None) -> Simulator:
    """A simulator of the built model on the default back end (numba where installed)."""
    return Simulator(build(model, dtype=dtype, saccade=saccade, noise_method=noise_method), seeds,
                     first_saccade=first_saccade)


def _stimuli(model: ModelSpec) -> list[Stimulus]:
    """A target and the gaze drive: for `paper` the incongruent inputs, for `iowa` its visual target."""
    if "object" in model.data.get("inputs", {}):
        return [Stimulus("object", -2 * math.pi / 3), Stimulus("edge", -math.pi / 6),
                Stimulus("flow", -math.pi / 6), Stimulus("gaze_drive", 0.0, 4.0)]
    return [Stimulus("visual", 110.0, 1.0, 46), Stimulus("gaze_drive", 0.0, 4.0)]


def _rates(model: ModelSpec, batch: int, steps: int, dtype: type, repeats: int, device: str = "numpy",
           noise_method: str | None = None) -> list[float]:
    """steps/s of `repeats` fresh engines of `batch` trials (saccades on: the detector runs too)."""
    rates = []
    for r in range(repeats):
        eng = (_sim(model, [r] * batch, first_saccade=False, dtype=dtype, noise_method=noise_method)
               if noise_method else make_engine(model, [r] * batch, first_saccade=False, dtype=dtype, device=device))
        eng.set_stimuli(_stimuli(model))
        eng.step(NOISE_CHUNK_STEPS)
        t0 = time.perf_counter()
        eng.step(steps)
        rates.append(steps / (time.perf_counter() - t0))
    return rates


def _rate(model: ModelSpec, batch: int, steps: int, dtype: type, repeats: int, device: str = "numpy",
          noise_method: str | None = None) -> float:
    """Best-of-`repeats` steps/s (the least disturbed run: this machine is shared)."""
    return max(_rates(model, batch, steps, dtype, repeats, device, noise_method))


def _warm_up(model: ModelSpec, seconds: float = WARM_UP_S) -> None:
    """Step a trial for a while before timing: the first second of a process measured 20-25 % slow here
    (the headline figure, measured first, came out below the same engine's per-method figures)."""
    eng = _sim(model, [0], first_saccade=False)
    eng.set_stimuli(_stimuli(model))
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        eng.step(200)


def _draws(noise: Any) -> float:
    """Seconds of one block's normal draws alone, as the engine makes them (BlockNoise._fill_trials without the
    smoothing or synthesis): each trial's own generator fills C steps x Z normals into the engine's buffer."""
    raw, steps = noise.raw, noise.C
    t0 = time.perf_counter()
    for i, rng in enumerate(noise.rngs):
        rng.standard_normal((steps, noise.Z), dtype=noise.raw_dtype, out=raw[i, :steps])
    return (time.perf_counter() - t0) / steps


def _paired(model: ModelSpec, batch: int, dtype: type, steps: int, rounds: int,
            requests: tuple[int, ...] = (), lookahead: tuple[int, ...] = (noise_mod.LOOKAHEAD_STEPS,),
            noise_method: str | None = None) -> dict[str, Any]:
    """The engine and its draw bound alternated in short windows, the best window of each (trial-steps/s).

    Why: on a shared machine a long run and a short kernel are not measured under the same load (the bound's
    few ms find an unpreempted slice far more easily than a 2000-step run does), so their ratio says more about
    the load than about the engine. Here each round times `steps` steps of the engine (in one request, and in
    requests of each of `requests` steps, as run_condition's 25 and a live frame's 33, with each `lookahead`)
    and then one block of the bound's draws (the engine's noise thread idle meanwhile); the best of `rounds`
    of each is the rate when the machine gives it both cores, so `of_draw_bound` compares like with like."""
    def engine(la: int) -> Simulator:
        eng = _sim(model, list(range(batch)), first_saccade=False, dtype=dtype, noise_method=noise_method)
        eng.noise.lookahead = la
        eng.set_stimuli(_stimuli(model))
        eng.step(NOISE_CHUNK_STEPS)
        return eng

    runs = {(req, la): engine(la) for req in (steps, *requests) for la in (lookahead if req != steps else
                                                                          lookahead[:1])}
    ref = engine(0)
    ref.noise._wait()
    best, cpu = dict.fromkeys(runs, math.inf), dict.fromkeys(runs, math.inf)
    bound = bound_cpu = noise_s = math.inf
    for _ in range(rounds):
        for (req, la), eng in runs.items():
            n = max(1, steps // req) * req
            t0, c0 = time.perf_counter(), time.process_time()
            for _ in range(n // req):
                eng.step(req)
            eng.noise._wait()  # the CPU time of what it drew ahead is counted (the wall clock: not waited for)
            best[req, la] = min(best[req, la], (time.perf_counter() - t0) / n)
            cpu[req, la] = min(cpu[req, la], (time.process_time() - c0) / n)
            c0 = time.process_time()
            bound = min(bound, _draws(ref.noise))
            bound_cpu = min(bound_cpu, (time.process_time() - c0) / ref.noise.C)
            t0 = time.perf_counter()  # the draws and their transforms (smoothing or synthesis): a whole block
            ref.noise._fill(ref.noise.raw, ref.noise.block, ref.noise.C)
            noise_s = min(noise_s, (time.perf_counter() - t0) / ref.noise.C)
    main = steps, lookahead[0]
    out: dict[str, Any] = {"trial_steps_per_s": round(batch / best[main]),
                           "draw_bound_trial_steps_per_s": round(batch / bound),
                           "of_draw_bound": round(bound / best[main], 3),
                           "noise_bound_trial_steps_per_s": round(batch / noise_s),  # draws + transforms
                           "of_noise_bound": round(noise_s / best[main], 3),
                           # the load-free view: the draws' share of the engine's CPU time (both threads); on
                           # two free cores the wall-clock share can reach at most twice this
                           "cpu_us_per_trial_step": round(cpu[main] / batch * 1e6, 2),
                           "draws_cpu_us_per_trial_step": round(bound_cpu / batch * 1e6, 2),
                           "of_draw_bound_cpu": round(bound_cpu / cpu[main], 3),
                           "window_steps": steps, "rounds": rounds,
                           # how often drawing ahead was found to run serially (no free core; noise/block.py)
                           "serial_switches": runs[main].noise.serial_switches}
    for (req, la), t in best.items():
        if req != steps:
            key = f"in_requests_of_{req}" + ("" if la == lookahead[0] else f"_lookahead_{la}" if la else
                                               "_drawn_within_requests")
            out[key] = {"trial_steps_per_s": round(batch / t), "of_draw_bound": round(bound / t, 3),
                        "of_draw_bound_cpu": round(bound_cpu / cpu[req, la], 3), "lookahead_steps": la,
                        "serial_switches": runs[req, la].noise.serial_switches}
    return out


def bench(argv: list[str]) -> dict[str, Any]:
    ap = argparse.ArgumentParser(prog="deixis bench fields", description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="paper", help="a shipped model (iowa, paper) or a model file")
    ap.add_argument("--steps", type=int, default=2000, help="steps of the single-trial run")
    ap.add_argument("--batch", type=int, default=1000, help="trials integrated together in the batched run")
    ap.add_argument("--batch-steps", type=int, default=48, help="steps of the batched run")
    ap.add_argument("--repeats", type=int, default=5, help="single-trial runs (best and median); batches half")
    ap.add_argument("--paired-steps", type=int, default=None,
                    help="steps of one window of the paired single-trial figures (engine and bound alternated; "
                         "default: 500, at most --steps)")
    ap.add_argument("--paired-rounds", type=int, default=None,
                    help="windows of each paired figure (default: 4 x --repeats; the batch's a quarter)")
    ap.add_argument("--device", action="append", default=[],
                    help="also measure the torch back end on this device (cpu, cuda, cuda:N); repeatable")
    ap.add_argument("--torch-threads", type=int, default=1, help="torch's CPU threads for the torch figures")
    ap.add_argument("--device-batches", default="",
                    help="with --device: only the torch back end's batched rates at these batch sizes (comma-"
                         "separated, e.g. 1000,10000,100000), each with the host's noise draw rate at that batch, "
                         "and the numpy engine's batch beside the first (scripts/gpu-bench.sh)")
    args = ap.parse_args(argv)
    for dev in args.device:
        try:
            torch_device(dev, args.torch_threads)
        except ValueError as exc:
            ap.error(f"--device: {exc}")
    try:
        device_batches = [int(b) for b in args.device_batches.split(",") if b.strip()]
    except ValueError:
        ap.error(f"--device-batches: not a list of integers: {args.device_batches!r}")
    if device_batches and (not args.device or min(device_batches) < 1):
        ap.error("--device-batches needs --device and batch sizes >= 1")
    args.paired_steps = args.paired_steps or min(500, args.steps)
    args.paired_rounds = args.paired_rounds or 4 * args.repeats
    model = ModelSpec.load(args.model)
    if device_batches:
        return _device_batches(model, args.device, device_batches, args.batch_steps)
    if model.data["space"].get("samples_y"):  # a 2-D model: its own engine's figures (deixis_lab.fields.retina_bench)
        from deixis_lab.fields.retina_bench import bench_retina

        return bench_retina(model, args)
    eng = _sim(model, [0])
    out: dict[str, Any] = {"model": model.name, "noise_method": eng.noise_method, "state_size_D": eng.D,
                           "fft_length": eng.model.fft_len,
                           "step": "compiled" if eng.backend.name == "numba" else "numpy", "backend": eng.backend.name,
                           "batch": args.batch, "cpu_count": os.cpu_count(),
                           "load_average_1min": round(os.getloadavg()[0], 2),
                           "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "(unset)")}
    _warm_up(model)
    for name, dtype in (("float64", np.float64), ("float32", np.float32)):
        singles = _rates(model, 1, args.steps, dtype, args.repeats)
        batched = _rate(model, args.batch, args.batch_steps, dtype, max(1, args.repeats // 2)) * args.batch
        single_bound = _draw_bound(model, 1, dtype)
        batch_bound = _draw_bound(model, args.batch, dtype)
        out[name] = {"single_steps_per_s": round(max(singles)),
                     "single_steps_per_s_median": round(float(np.median(singles))),
                     "single_draw_bound_steps_per_s": round(single_bound),
                     "single_of_draw_bound": round(max(singles) / single_bound, 3),
                     "batch_trial_steps_per_s": round(batched),
                     "batch_draw_bound_trial_steps_per_s": round(batch_bound),
                     "batch_of_draw_bound": round(batched / batch_bound, 3),
                     "paired_single": _paired(model, 1, dtype, args.paired_steps, args.paired_rounds,
                                              requests=(25, 33), lookahead=(noise_mod.LOOKAHEAD_STEPS, 0)),
                     "paired_batch": _paired(model, args.batch, dtype, noise_mod.block_steps(args.batch, eng.D),
                                             max(2, args.paired_rounds // 4))}  # a window: one noise block
    for dev in args.device:
        import torch

        torch_figures: dict[str, Any] = {"torch_threads": torch.get_num_threads()}
        out[f"torch_{dev}"] = torch_figures
        for name, dtype in (("float64", np.float64), ("float32", np.float32)):
            single = _rate(model, 1, max(200, args.steps // 4), dtype, args.repeats, dev)
            batched = _rate(model, args.batch, args.batch_steps, dtype, max(1, args.repeats // 2), dev) * args.batch
            torch_figures[name] = {"single_steps_per_s": round(single), "batch_trial_steps_per_s": round(batched)}
    out["noise_methods"] = {m: _method_figures(model, m, args) for m in NOISE_METHODS}
    out["bounds"] = out["noise_methods"][eng.noise_method]["bounds"]  # the default method's, as before
    best64 = out["float64"]
    out["goals"] = {"single_steps_per_s": GOAL_SINGLE, "batch_trial_steps_per_s": GOAL_BATCH,
                    "single_met": best64["single_steps_per_s"] >= GOAL_SINGLE,
                    "batch_met": max(best64["batch_trial_steps_per_s"],
                                     out["float32"]["batch_trial_steps_per_s"]) >= GOAL_BATCH}
    return out


def _device_batches(model: ModelSpec, devices: list[str], batches: list[int], steps: int) -> dict[str, Any]:
    """The torch back end's batched trial-steps/s at each batch size (float64 and float32), beside the host's
    noise fill at that batch (the pool's threads drawing and smoothing one block, as the engine does while the
    device integrates: the rate no device can pass with numpy's per-trial streams) and the numpy engine's batch
    at the first size; a CUDA machine's figures (goal: GOAL_BATCH)."""
    import torch

    out: dict[str, Any] = {"model": model.name, "cpu_count": os.cpu_count(), "noise_threads": noise_block._workers(),
                           "load_average_1min": round(os.getloadavg()[0], 2), "goal_trial_steps_per_s": GOAL_BATCH,
                           "steps": steps}
    first = batches[0]
    out["numpy"] = {"batch": first, "float64_trial_steps_per_s": round(
        _rate(model, first, steps, np.float64, 1) * first)}
    for dev in devices:
        figs: dict[str, Any] = {}
        if torch.device(dev).type == "cuda":
            figs["name"] = torch.cuda.get_device_name(torch.device(dev))
        for batch in batches:
            row: dict[str, Any] = {}
            for name, dtype in (("float64", np.float64), ("float32", np.float32)):
                eng = make_engine(model, list(range(batch)), first_saccade=False, dtype=dtype, device=dev)
                eng.set_stimuli(_stimuli(model))
                eng.step(NOISE_CHUNK_STEPS)
                if torch.device(dev).type == "cuda":
                    torch.cuda.synchronize()
                t0 = time.perf_counter()
                eng.step(steps)
                if torch.device(dev).type == "cuda":
                    torch.cuda.synchronize()
                row[f"{name}_trial_steps_per_s"] = round(batch * steps / (time.perf_counter() - t0))
                noise = eng.noise
                noise._wait()
                t0 = time.perf_counter()
                for fut in [noise_block._pool().submit(noise._fill_trials, noise.raw, noise.block, noise.C, lo, hi)
                            for lo, hi in noise._parts()]:
                    fut.result()
                row[f"{name}_host_noise_trial_steps_per_s"] = round(batch * noise.C / (time.perf_counter() - t0))
                row["noise_block_steps"] = noise.C
                del eng, noise
                if torch.device(dev).type == "cuda":
                    torch.cuda.empty_cache()
            row["goal_met"] = max(row["float64_trial_steps_per_s"], row["float32_trial_steps_per_s"]) >= GOAL_BATCH
            figs[f"batch_{batch}"] = row
        out[f"torch_{dev}"] = figs
    return out


def _draw_bound(model: ModelSpec, batch: int, dtype: type, noise_method: str | None = None,
                repeats: int = 5) -> float:
    """Trial-steps/s of the step's normal draws alone, as the engine makes them (noise.BlockNoise._fill without
    the smoothing or synthesis): each of `batch` trials' own generator fills a block of C steps x Z normals of
    the noise method's dtype into the engine's own buffer, one core, the best of `repeats`. No engine of this
    model and batch can integrate faster while it draws this noise on one core: the measured bound each rate
    is set beside (its `_of_draw_bound`)."""
    eng = _sim(model, list(range(batch)), first_saccade=False, dtype=dtype, noise_method=noise_method)
    eng.set_stimuli(_stimuli(model))
    eng.step(1)  # the engine's own buffers, allocated and faulted in
    eng.noise._wait()
    return batch / min(_draws(eng.noise) for _ in range(repeats))


def _method_figures(paper: ModelSpec, method: str, args: argparse.Namespace) -> dict[str, Any]:
    """One noise method's rates on `paper` and `iowa` (float64) and the bounds of a `paper` batch step."""
    out: dict[str, Any] = {}
    for model in (paper, ModelSpec.load("iowa")):
        single = _rate(model, 1, args.steps, np.float64, args.repeats, noise_method=method)
        batched = _rate(model, args.batch, args.batch_steps, np.float64, max(1, args.repeats // 2),
                        noise_method=method) * args.batch
        single_bound = _draw_bound(model, 1, np.float64, method)
        batch_bound = _draw_bound(model, args.batch, np.float64, method)
        out[model.name] = {
            "single_steps_per_s": round(single), "single_draw_bound_steps_per_s": round(single_bound),
            "single_of_draw_bound": round(single / single_bound, 3),
            "batch_trial_steps_per_s": round(batched), "batch_draw_bound_trial_steps_per_s": round(batch_bound),
            "batch_of_draw_bound": round(batched / batch_bound, 3)}
    out["bounds"] = _bounds(paper, method, args.batch)
    out["noise_drawn_per_step_used"] = _waste(paper, method)
    return out


def _bounds(model: ModelSpec, method: str, batch: int) -> dict[str, Any]:
    """Per batch step of `batch` trials, each part alone on one core: draw, noise blocks, couplings, the rest."""
    big = _sim(model, list(range(batch)), first_saccade=False, noise_method=method)
    big.set_stimuli(_stimuli(model))
    noise = big.noise
    rng = np.random.default_rng(0)
    buf: np.ndarray = np.empty((1_000_000,), noise.raw_dtype)
    t0 = time.perf_counter()
    rng.standard_normal(buf.shape, dtype=noise.raw_dtype, out=buf)
    normals = buf.size / (time.perf_counter() - t0)
    noise._fill(noise.raw, noise.block, noise.C)  # warm: numba loads (or compiles) its loops on first use
    t0 = time.perf_counter()
    noise._fill(noise.raw, noise.block, noise.C)
    noise_s = (time.perf_counter() - t0) / noise.C
    noise.n_block, noise.k = noise.C, 0
    m = min(8, noise.C)
    with np.errstate(over="ignore"):
        big.backend.advance(1, [])  # warm, as above (the step's loops, the spectral product's among them)
        conv_s = _couplings_s(big)
        t0 = time.perf_counter()
        big.backend.advance(m, [])
        step_s = (time.perf_counter() - t0) / m
    rest_s = max(step_s - conv_s, 1e-9)
    return {
        "normals_per_trial_step": noise.Z,
        "normals_per_s": round(normals),
        "rng_bound_trial_steps_per_s": round(normals / noise.Z),
        "noise_blocks_ms_per_batch_step": round(noise_s * 1e3, 2),
        "noise_bound_trial_steps_per_s": round(batch / noise_s),
        "kernel_couplings_ms_per_batch_step": round(conv_s * 1e3, 2),
        "kernel_couplings_bound_trial_steps_per_s": round(batch / conv_s),
        "rest_ms_per_batch_step": round(rest_s * 1e3, 2),
        "rest_bound_trial_steps_per_s": round(batch / rest_s),
        "one_core_trial_steps_per_s": round(batch / (noise_s + step_s)),
    }


def _couplings_s(eng: Simulator) -> float:
    """Seconds of one batch step's kernel couplings as the step makes them, chunk by chunk: the two transforms
    and the spectral product (compiled: in float64 inside numba, in step's groups of rows), or the numpy
    path's whole call."""
    f, inp = 2.0 * eng.outputs() - 1.0, np.zeros((eng.batch, eng.D), eng.dtype)
    for _ in range(2):  # the first pass warms (numba loads `couplings` on its first call), the second is timed
        total = _couplings_pass(eng, f, inp)
    return total


def _couplings_pass(eng: Simulator, f: np.ndarray, inp: np.ndarray) -> float:
    total = 0.0
    for lo in range(0, eng.batch, ROWS):
        c = Couple(eng.model.kernel_couplings, f[lo:lo + ROWS].copy(), inp[lo:lo + ROWS].copy(),
                   getattr(eng.backend, "loops", None))
        if c.compiled is not None:
            c.gather()  # the transform's input rows, as `pre` leaves them
            t0 = time.perf_counter()
            c.convolve()
        else:
            t0 = time.perf_counter()
            c()
        total += time.perf_counter() - t0
    return total


def _waste(model: ModelSpec, method: str) -> float:
    """Noise steps drawn per step integrated by one trial run as run_condition runs it (25 steps a call): above
    1 by what the lookahead drew past the trial's end (at most the rest of a block and one block ahead)."""
    protocols = ProtocolSpec.load(model.name)
    name = "object" if "object" in protocols.names else "none"
    cond = protocols.condition(name)
    eng = _sim(model, [0], saccade=protocols.saccade(), noise_method=method)
    eng.set_stimuli(cond.active(1))
    while not eng.done.any() and eng.t < cond.t_max:
        eng.step(25)
    return round(eng.noise.drawn_steps / eng.t, 3)
