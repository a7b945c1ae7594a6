"""Calibration of the paper model's new couplings against the seed's three scenarios.

The paper gives one run each: saccade onsets at 551 (object), 284 (congruent) and 807 (incongruent) steps.
We fit medians over noisy trials with CMA-ES (`cma`, the lab extra; `search_cma`) on the log of a few free
parameters, scaled to [0, 1] between their bounds: the perception → attention gain, the pointing field's speed,
input and lateral strength, and the pointing → attention projection (local excitation and global inhibition).
The hand-written (1+1) evolution strategy it replaced stays as `search` (`--method es`) for comparison.
Common random numbers (the same seed for every candidate) make candidates comparable with few trials. Every
attempt is appended to a JSONL log, and docs/results/fields-calibration.md records what was tried and reached.
Only parameters of the new fields and couplings move; the IOWA elements stay as published.

A generation's candidates run at once on an executor (executor.py: `--ray` for a local Ray, `--ray HOST:PORT`
for a cluster), in chunks of trials; `--stream FILE` keeps every finished chunk, keyed by its candidate's
parameters, so a fit rerun with the same settings and file replays what it had done and goes on from there.

    python -m deixis_lab.fields.calibration --evaluations 60 --trials 80 --log calib.jsonl --ray
    python -m deixis_lab.fields.calibration --method es --iterations 60 --trials 80 --log calib-es.jsonl
"""

from __future__ import annotations

import argparse
import copy
import json
import logging
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from deixis_fields.executor import Executor, digest, merge_trials, run_header, run_trials, trial_tasks
from deixis_fields.spec import ModelSpec, ProtocolSpec
from deixis_fields.trial import BatchResult, TrialSetup, run_condition

log = logging.getLogger(__name__)

TARGETS = {"object": 551.0, "congruent": 284.0, "incongruent": 807.0}
FREE = {  # name: (low, high)
    "c_pa": (1.0, 6.0), "tau_r": (4.0, 40.0), "a_pointing": (1.5, 5.0), "c_rr_exc": (2.0, 14.0),
    "c_ra_exc": (1.0, 40.0), "c_ra_gi": (0.005, 0.4), "sigma_ra_exc": (2.0, 50.0),
}


def evaluate(model: ModelSpec, protocols: ProtocolSpec, trials: int, seed: int) -> dict[str, dict[str, float]]:
    """Median onset (no saccade counts as t_max + 1), saccade share and ball share per scenario."""
    return {name: _scores(run_condition(TrialSetup(model, protocols, seed, batch=trials), name, trials))
            for name in TARGETS}


def _scores(res: BatchResult) -> dict[str, float]:
    onset = np.where(res.onset >= 0, res.onset, res.t_max + 1)
    ball = np.abs(res.landing - (-2 * math.pi / 3)) < 0.3
    return {"median": float(np.median(onset)), "saccades": float((res.onset >= 0).mean()),
            "ball": float(ball.mean())}


def evaluate_many(models: Sequence[ModelSpec], protocols: ProtocolSpec, trials: int, seed: int,
                  executor: Executor, chunk: int | None = None, stream: Path | None = None
                  ) -> list[dict[str, dict[str, float]]]:
    """`evaluate` of every model at once on `executor`: every (model, scenario, chunk of trials) a task; the
    same numbers as `evaluate` one model at a time. A task's stream key names its model's parameters."""
    size = chunk or trials
    setups = [TrialSetup(m, protocols, seed, batch=size) for m in models]
    tasks = []
    for setup in setups:
        key = digest(setup.model.params())
        tasks.append([trial_tasks(setup, name, trials, size, key=f"{key}|{name}") for name in TARGETS])
    header = run_header(setups[0], what="calibration", trials=trials, chunk=size)
    header.pop("params")  # the candidates differ: each key names its own
    flat = executor.map(run_trials, [t for per in tasks for ts in per for t in ts], stream, header)
    out, at = [], 0
    for setup, per in zip(setups, tasks, strict=True):
        scores = {}
        for name, ts in zip(TARGETS, per, strict=True):
            scores[name] = _scores(merge_trials(setup, name, flat[at:at + len(ts)]))
            at += len(ts)
        out.append(scores)
    return out


def loss(scores: dict[str, dict[str, float]]) -> float:
    """Squared log-ratio of median to target, plus penalties for a wrong order or missing saccades."""
    value = sum(math.log(scores[k]["median"] / t) ** 2 for k, t in TARGETS.items())
    o, c, i = (scores[k]["median"] for k in ("congruent", "object", "incongruent"))
    value += 0.5 * (max(0.0, math.log(o / c)) + max(0.0, math.log(c / i)))
    value += sum(1.0 - s["saccades"] for s in scores.values())
    return value


def search(model: ModelSpec, protocols: ProtocolSpec, iterations: int, trials: int, seed: int, log_path: Path,
           step: float = 0.2, rng_seed: int = 0, free: dict[str, tuple[float, float]] | None = None,
           objective: Callable[[ModelSpec], tuple[float, dict]] | None = None,
           executor: Executor | None = None, chunk: int | None = None, stream: Path | None = None
           ) -> dict[str, float]:
    """(1+1)-ES in log space over `free` (default FREE), starting from the model's current values.

    `objective(model) -> (loss, scores)` replaces the three scenarios' loss (the cueing fit adds a second
    constraint through it); returns the best params, which are left set on the model. `executor`: the
    three scenarios' trials run there (evaluate_many), the same numbers.
    """
    free = FREE if free is None else free

    def score(m: ModelSpec) -> tuple[float, dict]:
        if objective is not None:
            return objective(m)
        if executor is not None:
            s = evaluate_many([m], protocols, trials, seed, executor, chunk, stream)[0]
        else:
            s = evaluate(m, protocols, trials, seed)
        return loss(s), s

    rng = np.random.default_rng(rng_seed)
    best = {k: model.params()[k] for k in free}
    best_loss, best_scores = score(model)
    with log_path.open("a") as fh:
        fh.write(json.dumps({"iter": 0, "params": best, "scores": best_scores, "loss": best_loss}) + "\n")
        for it in range(1, iterations + 1):
            t0 = time.time()
            cand = {}
            for k, v in best.items():
                lo, hi = free[k]
                cand[k] = float(np.clip(v * math.exp(step * rng.standard_normal()), lo, hi))
            for k, v in cand.items():
                model.set_param(k, v)
            value, scores = score(model)
            accepted = value < best_loss
            if accepted:
                best, best_scores, best_loss = cand, scores, value
            fh.write(json.dumps({"iter": it, "params": cand, "scores": scores, "loss": value,
                                 "accepted": accepted, "seconds": round(time.time() - t0, 1)}) + "\n")
            fh.flush()
            log.info("%3d loss %.4f best %.4f %s", it, value, best_loss, _medians(scores))
    for k, v in best.items():
        model.set_param(k, v)
    return best


def _medians(scores: dict[str, Any]) -> str:
    return " ".join(f"{k[:4]} {s['median']:.0f}" for k, s in scores.items() if isinstance(s, dict) and "median" in s)


class UnitBox:
    """Free parameters as CMA-ES steps them: the log of each, scaled by its bounds to [0, 1]. Why the log: gains
    and time constants act by ratios, so a step of 0.1 is the same relative change anywhere in the box."""

    def __init__(self, free: dict[str, tuple[float, float]]) -> None:
        self.names = list(free)
        self.lo = np.log([free[k][0] for k in self.names])
        self.span = np.log([free[k][1] for k in self.names]) - self.lo

    def unit(self, params: dict[str, float]) -> np.ndarray:
        """`params` (each free name's value) as a point of [0, 1]^n, clipped to the box."""
        return np.clip((np.log([params[k] for k in self.names]) - self.lo) / self.span, 0.0, 1.0)

    def params(self, x: Sequence[float] | np.ndarray) -> dict[str, float]:
        """The values at point `x` (clipped to [0, 1] first)."""
        return {k: float(math.exp(self.lo[i] + self.span[i] * min(max(float(x[i]), 0.0), 1.0)))
                for i, k in enumerate(self.names)}


def search_cma(model: ModelSpec, protocols: ProtocolSpec, evaluations: int, trials: int, seed: int,
               log_path: Path, sigma0: float = 0.08, rng_seed: int = 1,
               free: dict[str, tuple[float, float]] | None = None, popsize: int | None = None,
               executor: Executor | None = None, chunk: int | None = None,
               stream: Path | None = None) -> dict[str, float]:
    """CMA-ES over `free` (default FREE) in the log of each parameter scaled to [0, 1] between its bounds,
    from the model's current values (scored first, as the ES's iteration 0), until `evaluations` candidates
    (the start included) were scored, in whole generations, or CMA-ES stops; the same loss and the same log
    lines as `search`, plus each line's `generation`. A generation's candidates are scored together on
    `executor` (default: here, one after another). `rng_seed` seeds CMA-ES (>= 1: cma reads 0 as "from the
    clock"). `sigma0` is the first step in the scaled space: 0.08 is about the (1+1)-ES's 0.2 in the log over
    FREE's bounds (a fit from a perturbed start reached a lower loss with it than with 0.2 in the same 41
    evaluations: docs/results/calibration-cma.md). The best candidate's values are left set on `model` and
    returned.
    """
    import cma

    box = UnitBox(FREE if free is None else free)
    x0, params_of = box.unit(model.params()), box.params
    ex = executor or Executor()

    def candidate(params: dict[str, float]) -> ModelSpec:
        m = copy.deepcopy(model)
        for k, v in params.items():
            m.set_param(k, v)
        return m

    done, best_loss, best = 0, math.inf, params_of(x0)
    with log_path.open("a") as fh:
        def score(xs: list[Sequence[float] | np.ndarray], generation: int) -> list[float]:
            nonlocal done, best_loss, best
            t0 = time.time()
            cands = [params_of(x) for x in xs]
            all_scores = evaluate_many([candidate(c) for c in cands], protocols, trials, seed, ex, chunk, stream)
            seconds = round((time.time() - t0) / len(xs), 1)
            values = []
            for params, scores in zip(cands, all_scores, strict=True):
                value = loss(scores)
                accepted = value < best_loss
                if accepted:
                    best_loss, best = value, params
                line: dict[str, Any] = {"iter": done, "generation": generation, "params": params, "scores": scores,
                                        "loss": value}
                if done:
                    line |= {"accepted": accepted, "seconds": seconds}
                fh.write(json.dumps(line) + "\n")
                done += 1
                values.append(value)
            fh.flush()
            log.info("generation %d (%d evaluations) loss %.4f best %.4f %s", generation, done, min(values),
                     best_loss, _medians(all_scores[int(np.argmin(values))]))
            return values

        score([x0], 0)
        opts: dict[str, Any] = {"bounds": [0.0, 1.0], "seed": rng_seed, "verbose": -9}
        if popsize:
            opts["popsize"] = popsize
        es = cma.CMAEvolutionStrategy(list(x0), sigma0, opts)
        generation = 0
        while not es.stop() and done < evaluations:  # whole generations: the last may pass `evaluations`
            generation += 1
            xs = es.ask()
            es.tell(xs, score(xs, generation))
    for k, v in best.items():
        model.set_param(k, v)
    return best


def report(model: ModelSpec, protocols: ProtocolSpec, trials: int, seed: int) -> dict[str, dict]:
    """Validation on fresh noise: per scenario, onset median with its 95% CI, quartiles, shares won."""
    from deixis_fields.summary import summarize

    out = {}
    for name in (*TARGETS, "pointing_only"):
        res = run_condition(TrialSetup(model, protocols, seed), name, trials)
        s = summarize(res, protocols.condition(name).scoring)
        o = s["onset"]
        out[name] = {"target": TARGETS.get(name), "median": o["median"], "ci95": o["median_ci95"],
                     "q25": o["q25"], "q75": o["q75"], "mean": o["mean"], "saccades": s["saccades"],
                     "trials": s["trials"], "accuracy": s["accuracy"],
                     "share_won_by_ball": s.get("share_won_by_target"),
                     "onset_when_ball_wins": s.get("onset_when_target_wins", {}).get("median"),
                     "onset_when_pointed_wins": s.get("onset_when_competitor_wins", {}).get("median")}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", choices=("cma", "es"), default="cma",
                    help="cma: CMA-ES (default); es: the (1+1)-ES it replaced")
    ap.add_argument("--evaluations", type=int, default=60, help="cma: candidates to score (whole generations)")
    ap.add_argument("--popsize", type=int, default=None, help="cma: candidates a generation (default cma's)")
    ap.add_argument("--sigma0", type=float, default=0.08,
                    help="cma: the first step, in the [0, 1]-scaled log space (default 0.08: the ES's 0.2 in the log)")
    ap.add_argument("--iterations", type=int, default=40, help="es: iterations")
    ap.add_argument("--step", type=float, default=0.2, help="es: the step in log space")
    ap.add_argument("--trials", type=int, default=80)
    ap.add_argument("--seed", type=int, default=100)
    ap.add_argument("--rng-seed", type=int, default=None, help="the search's own seed (default: es 0, cma 1)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="start point overrides")
    ap.add_argument("--log", default="calibration.jsonl")
    ap.add_argument("--free", action="append", default=[], metavar="NAME:LO:HI",
                    help="also fit this parameter within [LO, HI]")
    ap.add_argument("--age", default=None, help="the paper model's age variant in months (5, 7, 10; default 10)")
    ap.add_argument("--report", action="store_true", help="only validate the (overridden) model and print JSON")
    ap.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                    help="score the candidates on Ray (executor.py): a local Ray without ADDRESS, else a cluster")
    ap.add_argument("--ray-cpus", type=int, default=None, help="a local Ray's CPUs (default: all)")
    ap.add_argument("--chunk", type=int, default=None, help="trials a task runs (default: all of a scenario's)")
    ap.add_argument("--stream", type=Path, default=None, metavar="FILE",
                    help="keep every finished chunk in FILE (JSON lines): a rerun with the same settings and "
                         "FILE replays them and goes on")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stderr)
    model, protocols = ModelSpec.load("paper", variant=args.age), ProtocolSpec.load("paper")
    for item in args.set:
        name, _, value = item.partition("=")
        model.set_param(name, float(value))
    free = dict(FREE)
    for item in args.free:
        name, lo, hi = item.split(":")
        if name not in model.params():
            raise SystemExit(f"--free: unknown parameter {name!r}")
        free[name] = (float(lo), float(hi))
    if args.report:
        print(json.dumps(report(model, protocols, args.trials, args.seed), indent=1))
        return 0
    executor = Executor(args.ray, num_cpus=args.ray_cpus) if args.ray or args.stream else None
    try:
        if args.method == "cma":
            best = search_cma(model, protocols, args.evaluations, args.trials, args.seed, Path(args.log),
                              args.sigma0, 1 if args.rng_seed is None else args.rng_seed, free, args.popsize,
                              executor, args.chunk, args.stream)
        else:
            best = search(model, protocols, args.iterations, args.trials, args.seed, Path(args.log), args.step,
                          args.rng_seed or 0, free, executor=executor, chunk=args.chunk, stream=args.stream)
    finally:
        if executor is not None:
            executor.close()
    print(json.dumps(best))
    return 0


if __name__ == "__main__":
    sys.exit(main())
