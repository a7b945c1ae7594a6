"""A joint fit of the cueing model (models/cueing.toml): the paper's three scenarios and the infants' cueing pattern.

The paper model's new parameters were fitted to three single runs, which pin little down. Rohlfing, Longo &
Bertenthal (2012) give a second, independent constraint: at 4.5 and 6.5 months a dynamic pointing hand cues
attention (faster saccades to the pointed side), a static one does not, nor a hand moving against its finger.
The cueing model carries a cue across the SOA by a memory trace over the pointing field, laid down only where
the field holds a peak, which only the coincidence of the edge and the flow input can ignite. A
candidate is scored on

* the scenarios at 10 months, the model's calibrated age (calibration.loss: log² of each median against the
  paper's 551 / 284 / 807, order and missing-saccade penalties);
* the cueing effects at 7 months, the hand going (`cue_loss`: dynamic pointing cues by >= MIN_EFFECT at both
  SOAs, static and against by under a third of it);
* the target alone at 7 months (`latency_loss`: its median latency inside the infants' 300-500 ms, LATENCY);
* the structure (`structure_loss`, noise off: the edge alone, the flow alone and the two at different places
  leave the pointing field below 0; the two together ignite it), so the fit cannot buy a cue by making the edge
  ignite the field alone.

The search is CMA-ES (`cma`, the lab extra) in the log of each free parameter, scaled to [0, 1] between its
bounds (FREE), from the model file's values, each candidate scored with common random numbers (the same seed for
every candidate); every candidate is one JSON line of the log. `--only scenarios|cueing|both` fits one
constraint or both (the default), every candidate still scored on all: a fit to one shows what it does to the
other. The fit is small on purpose (the machine's CPUs are shared): a few generations of a few candidates,
a dozen trials a cell; its result is a candidate, its figures re-measured on fresh trials afterwards.

    python -m deixis_lab.cueing.fit --generations 5 --popsize 6 --trials 12 --log fit.jsonl
    python -m deixis_lab.cueing.fit --report --trials 40 --set c_mem=4
    python -m deixis_lab.cueing.fit --sensitivity --trials 20
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from deixis_fields import cli as fcli
from deixis_fields.builder import build
from deixis_fields.executor import Executor, Task, digest
from deixis_fields.simulator import Simulator
from deixis_fields.spec import ModelSpec, ProtocolSpec, Stimulus
from deixis_lab.cueing.study import CueCell, CueEffect, run_cueing
from deixis_lab.fields import calibration

log = logging.getLogger("deixis.fields.cueing_fit")

MODEL = "cueing"
CUE_AGE = "7"
CUE_KINDS = ("none", "dynamic", "static", "against")
ONLY = ("scenarios", "cueing", "both")  # which losses the fit minimises; the scores always hold all
MIN_EFFECT = 60.0  # steps: a dynamic-pointing effect this large has a CI above zero at the fit's trial counts
LATENCY = (300.0, 500.0)  # ms = steps: infants' latencies to a lone target
CUED = -5 * math.pi / 6  # the cueing protocols' cued side
# name: (low, high). The edge and flow amplitudes stay under 4.5, short of the pointing field's threshold
# (h = -5), and structure_loss keeps them below it with the lateral interactions too.
FREE = {
    "a_edge": (1.5, 4.5), "a_flow": (1.5, 4.5), "c_rr_exc": (2.0, 20.0), "c_mem": (0.5, 8.0),
    "c_pa": (1.5, 8.0), "c_ra_exc": (10.0, 60.0), "a_object": (3.0, 12.0),
}


def cue_loss(effects: list[CueEffect]) -> float:
    """0 when, at every SOA, dynamic pointing cues by >= MIN_EFFECT and static and against by under a third of it."""
    by = {(e.kind, e.soa): e.median for e in effects}
    value = 0.0
    for soa in sorted({e.soa for e in effects}):
        dyn = by[("dynamic", soa)]
        dyn = -MIN_EFFECT if not math.isfinite(dyn) else dyn
        value += max(0.0, MIN_EFFECT - dyn) / MIN_EFFECT
        for kind in ("static", "against"):
            other = by.get((kind, soa))
            if other is None:
                continue
            other = MIN_EFFECT if not math.isfinite(other) else other
            value += max(0.0, abs(other) - max(dyn, 0.0) / 3) / MIN_EFFECT
    return value


def latency_loss(cells: list[CueCell]) -> float:
    """Σ over the target-alone cells (`none`) of log² of how far the median latency lies outside LATENCY."""
    lo, hi = LATENCY
    value = 0.0
    for c in cells:
        if c.kind != "none":
            continue
        m = c.latency_median if math.isfinite(c.latency_median) else 4 * hi
        value += math.log(lo / m) ** 2 if m < lo else math.log(m / hi) ** 2 if m > hi else 0.0
    return value


def pointing_peaks(model: ModelSpec, steps: int = 300) -> dict[str, float]:
    """The pointing field's highest activation over `steps` of each pointing input alone and of both, noise off.

    One engine of four trials (rows share the model; each row its inputs): the edge alone, the flow alone, the
    two at places 2π/3 apart (a hand moving against its finger), the two at one place.
    """
    quiet = ModelSpec(model.data, source=model.source, variant=model.variant, overrides=dict(model.overrides))
    for name, el in quiet.data["elements"].items():
        q = el.get("noise", 0.0)
        if isinstance(q, str) and q in quiet.data.get("params", {}):
            quiet.set_param(q, 0.0)
        elif q:
            raise ValueError(f"elements.{name}.noise is a number, not a parameter: cannot switch it off")
    cases = {"edge": [Stimulus("edge", CUED)], "flow": [Stimulus("flow", CUED)],
             "against": [Stimulus("edge", CUED), Stimulus("flow", -math.pi - CUED)],
             "both": [Stimulus("edge", CUED), Stimulus("flow", CUED)]}
    out = {}
    for case, stimuli in cases.items():
        eng = Simulator(build(quiet), [0])
        eng.set_stimuli([*stimuli, Stimulus("gaze_drive", 0, 4.0)])
        sl, top = eng.slices["ptr"], -math.inf
        for _ in range(steps // 10):
            eng.step(10)
            top = max(top, float(eng.u[0, sl].max()))
        out[case] = top
    return out


def structure_loss(peaks: dict[str, float], margin: float = 0.5) -> float:
    """0 when each pointing input alone (and the two apart) leaves ptr below -margin and the two together lift it
    above +margin; else the shortfalls, in activation units."""
    value = sum(max(0.0, peaks[k] + margin) for k in ("edge", "flow", "against"))
    return value + max(0.0, margin - peaks["both"])


class Objective:
    """One candidate's loss from its scores (`value`); `best` keeps the lowest seen, its scores and parameters."""

    def __init__(self, trials: int, seed: int, weight: float = 1.0, age: str = CUE_AGE, hand: str = "goes",
                 only: str = "both", model: str = MODEL) -> None:
        if only not in ONLY:
            raise ValueError(f"only must be one of {ONLY}, not {only!r}")
        self.trials, self.seed, self.weight, self.age, self.hand, self.only = trials, seed, weight, age, hand, only
        self.model_name = model
        self.paper, self.cueing = ProtocolSpec.load("paper"), ProtocolSpec.load("cueing")
        self.best: tuple[float, dict[str, Any], dict[str, float]] | None = None

    def scores(self, model: ModelSpec) -> dict[str, Any]:
        """The scenarios at the model's own age; the cueing cells, effects and structure at `age`, same overrides."""
        out: dict[str, Any] = dict(calibration.evaluate(model, self.paper, self.trials, self.seed))
        young = ModelSpec.load(self.model_name, variant=self.age)
        for name, value in model.overrides.items():
            young.set_param(name, value)
        cells, effects = run_cueing(young, self.cueing, self.trials, self.seed, hand=self.hand, kinds=CUE_KINDS)
        out["cueing"] = {f"{e.kind}_{e.soa}": {"effect": e.median, "ci95": list(e.ci95), "pairs": e.pairs}
                         for e in effects}
        out["target_alone"] = {str(c.soa): c.latency_median for c in cells if c.kind == "none"}
        out["peaks"] = pointing_peaks(young)
        out["cue_loss"] = cue_loss(effects)
        out["latency_loss"] = latency_loss(cells)
        out["structure_loss"] = structure_loss(out["peaks"])
        out["scenario_loss"] = calibration.loss({k: out[k] for k in calibration.TARGETS})
        return out

    def value(self, s: dict[str, Any]) -> float:
        """The loss the fit minimises: `only`'s constraint, or all (the cueing part weighted)."""
        cueing = s["cue_loss"] + s.get("latency_loss", 0.0) + s.get("structure_loss", 0.0)
        if self.only == "scenarios":
            return float(s["scenario_loss"])
        if self.only == "cueing":
            return float(cueing)
        return float(s["scenario_loss"] + self.weight * cueing)

    def settings(self) -> dict[str, Any]:
        """What makes an equal Objective (`Objective(**settings)`): a task's way to build one on another node."""
        return {"trials": self.trials, "seed": self.seed, "weight": self.weight, "age": self.age, "hand": self.hand,
                "only": self.only, "model": self.model_name}

    def take(self, scores: dict[str, Any], params: dict[str, float]) -> float:
        """The loss of a candidate's `scores` (its FREE values `params`), kept as `best` when it is the lowest."""
        value = self.value(scores)
        if self.best is None or value < self.best[0]:
            self.best = (value, scores, {k: params[k] for k in FREE if k in params})
        return value

    def __call__(self, model: ModelSpec) -> tuple[float, dict[str, Any]]:
        s = self.scores(model)
        return self.take(s, model.params()), s


def _clean(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_clean(x) for x in v]
    return v


def score_candidate(objective: dict[str, Any], variant: str | None, overrides: dict[str, float]) -> dict[str, Any]:
    """A Task's function (executor.py): the scores of the model file `objective["model"]` at `variant` with
    `overrides`, by an Objective made of `objective` (its settings); JSON values (NaN as null)."""
    model = ModelSpec.load(objective["model"], variant=variant)
    for k, v in overrides.items():
        model.set_param(k, v)
    return _clean(Objective(**objective).scores(model))


def search(model: ModelSpec, objective: Objective, generations: int, popsize: int, log_path: Path,
           sigma0: float = 0.25, rng_seed: int = 1, free: dict[str, tuple[float, float]] | None = None,
           executor: Executor | None = None, stream: Path | None = None) -> dict[str, float]:
    """CMA-ES over `free` in log space scaled to [0, 1], from the model's values (scored first); the best
    candidate's values are left set on `model` and returned. Each candidate is a line of `log_path`.

    With an `executor` (here, a local Ray or a cluster) a generation's candidates are scored at once, one task
    each, by `score_candidate`: the same scores as one after another here (the same seeds: common random
    numbers); `stream` keeps each scored candidate, so a fit rerun with the same settings and file replays the
    generations it had scored (CMA-ES, seeded, asks for the same candidates) and goes on."""
    import cma

    box = calibration.UnitBox(FREE if free is None else free)
    x0, params_of = box.unit(model.params()), box.params
    settings = objective.settings()
    header = {"what": "cueing fit", **settings, "variant": model.variant, "start": dict(model.overrides),
              "sigma0": sigma0, "rng_seed": rng_seed, "popsize": popsize, "free": free or FREE}

    best: tuple[float, dict[str, float]] | None = None
    with log_path.open("a") as fh:
        def score(cands: list[dict[str, float]], generation: int) -> list[float]:
            nonlocal best
            t0 = time.monotonic()
            if executor is None:
                found = []
                for params in cands:
                    for k, v in params.items():
                        model.set_param(k, v)
                    found.append(objective.scores(model))
            else:
                tasks = [Task(f"{generation}|{i}|{digest(p)}", (settings, model.variant, {**model.overrides, **p}))
                         for i, p in enumerate(cands)]
                found = executor.map(score_candidate, tasks, stream, header)
            wall = round((time.monotonic() - t0) / len(cands), 1)
            values = []
            for params, scores in zip(cands, found, strict=True):
                value = objective.take(scores, {**model.params(), **params})
                fh.write(json.dumps(_clean({"generation": generation, "params": params, "loss": value,
                                            "scores": scores, "wall_s": wall})) + "\n")
                log.info("generation %d: loss %.3f %s", generation, value, params)
                if best is None or value < best[0]:
                    best = (value, params)
                values.append(value)
            fh.flush()
            return values

        score([params_of(x0)], 0)
        es = cma.CMAEvolutionStrategy(list(x0), sigma0, {"bounds": [0.0, 1.0], "popsize": popsize,
                                                         "seed": rng_seed, "maxiter": generations,
                                                         "verbose": -9})
        generation = 0
        while not es.stop():
            generation += 1
            xs = es.ask()
            es.tell(xs, score([params_of(np.asarray(x)) for x in xs], generation))
    assert best is not None
    for k, v in best[1].items():
        model.set_param(k, v)
    return best[1]


def summary(objective: Objective, start: dict[str, float]) -> dict[str, Any]:
    """The fit's end, every constraint side by side: losses, scenario medians against the paper's, cueing effects.

    `moved` names the free parameters the fit changed (relative change over 0.1 %) with their start and end;
    `paper_order` is congruent < object < incongruent.
    """
    assert objective.best is not None, "the objective has scored nothing"
    value, s, params = objective.best
    medians = {k: s[k]["median"] for k in calibration.TARGETS}
    return _clean({
        "only": objective.only, "trials": objective.trials, "seed": objective.seed, "loss": value,
        "scenario_loss": s["scenario_loss"], "cue_loss": s["cue_loss"],
        "latency_loss": s.get("latency_loss"), "structure_loss": s.get("structure_loss"),
        "moved": {k: {"start": start[k], "end": v} for k, v in params.items()
                  if abs(v - start[k]) > 1e-3 * abs(start[k])},
        "params": params,
        "scenarios": {k: {"median": medians[k], "paper": t, "off": round(medians[k] / t - 1, 3),
                          "saccades": s[k]["saccades"], "ball": s[k]["ball"]} for k, t in calibration.TARGETS.items()},
        "paper_order": medians["congruent"] < medians["object"] < medians["incongruent"],
        "cueing": s["cueing"], "target_alone": s.get("target_alone"), "peaks": s.get("peaks"),
    })


def summary_of_log(path: Path, only: str = "both", weight: float = 1.0, trials: int = 0,
                   seed: int = 0) -> dict[str, Any]:
    """`summary` of a fit from its log alone (a fit stopped before its end): the best line by `only`'s loss, the
    first line's parameters as the start; `trials` and `seed` are the fit's (the log does not hold them)."""
    rows = [json.loads(ln) for ln in path.read_text().splitlines() if ln.strip()]
    if not rows:
        raise ValueError(f"{path}: no candidate logged")
    objective = Objective.__new__(Objective)
    objective.only, objective.weight, objective.trials, objective.seed = only, weight, trials, seed
    best = min(rows, key=lambda r: objective.value(r["scores"]))
    objective.best = (objective.value(best["scores"]), best["scores"], best["params"])
    out = summary(objective, rows[0]["params"])
    out.update({"from_log": str(path), "candidates": len(rows),
                "generations": max(r["generation"] for r in rows)})
    return out


def headline(s: dict[str, Any]) -> dict[str, float]:
    """The figures a sensitivity reports: the three medians, the target alone and the cueing effects."""
    out = {k: s[k]["median"] for k in calibration.TARGETS}
    out.update({f"alone_{k}": v for k, v in s.get("target_alone", {}).items()})
    out.update({k: v["effect"] for k, v in s["cueing"].items()})
    return out


def sensitivity(model: ModelSpec, objective: Objective, names: list[str], rel: float = 0.2) -> dict[str, Any]:
    """Each parameter alone at x(1 - rel) and x(1 + rel): the headline figures there and at the point itself."""
    base = model.params()
    out: dict[str, Any] = {"point": headline(objective.scores(model))}
    for name in names:
        row = {}
        for factor in (1 - rel, 1 + rel):
            model.set_param(name, base[name] * factor)
            row[f"x{factor:.2f}"] = headline(objective.scores(model))
        model.set_param(name, base[name])
        out[name] = row
        log.info("%s: %s", name, json.dumps(_clean(row)))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--model", default=MODEL, help="the model fitted (default cueing)")
    ap.add_argument("--generations", type=int, default=5)
    ap.add_argument("--popsize", type=int, default=6)
    ap.add_argument("--sigma0", type=float, default=0.25, help="CMA-ES's initial step, in the [0, 1] scaled space")
    ap.add_argument("--trials", type=int, default=12, help="trials a cell and a scenario, every candidate")
    ap.add_argument("--seed", type=int, default=100, help="the simulations' seed (common random numbers)")
    ap.add_argument("--rng-seed", type=int, default=1, help="CMA-ES's own seed (>= 1; cma reads 0 as the clock)")
    ap.add_argument("--weight", type=float, default=1.0, help="weight of the cueing losses beside the scenarios'")
    ap.add_argument("--only", choices=ONLY, default="both",
                    help="fit the scenarios' loss alone, the cueing losses alone, or their sum (every candidate is "
                         "scored on all)")
    ap.add_argument("--hand", default="goes", help="the cueing design fitted: goes (the infants') or stays")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="start point overrides")
    ap.add_argument("--log", default="cueing_fit.jsonl")
    ap.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                    help="score a generation's candidates at once on Ray (executor.py): a local Ray without "
                         "ADDRESS, else the cluster at ADDRESS (HOST:PORT of `ray start --head`)")
    ap.add_argument("--ray-cpus", type=int, default=None, metavar="N", help="a local Ray's CPUs (default: all)")
    ap.add_argument("--stream", type=Path, default=None, metavar="FILE",
                    help="keep every scored candidate in FILE (JSON lines): a rerun with the same settings and "
                         "FILE replays them and goes on")
    ap.add_argument("--report", action="store_true", help="only score the (overridden) model and print JSON")
    ap.add_argument("--sensitivity", action="store_true", help="one-at-a-time +-20%% of each fitted parameter")
    ap.add_argument("--summarize", default=None, metavar="LOG",
                    help="only print the summary of a fit's log (its best candidate by --only's loss)")
    args = ap.parse_args(argv)
    if args.summarize:
        out = summary_of_log(Path(args.summarize), args.only, args.weight, args.trials, args.seed)
        print(json.dumps(out, indent=1))
        return 0
    if args.rng_seed < 1:
        ap.error("--rng-seed must be >= 1")
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s", stream=sys.stderr)
    model = ModelSpec.load(args.model)
    for item in args.set:
        name, _, value = item.partition("=")
        model.set_param(name, float(value))
    objective = Objective(args.trials, args.seed, args.weight, hand=args.hand, only=args.only, model=args.model)
    if args.report:
        value, scores = objective(model)
        print(json.dumps(_clean({"loss": value, **scores}), indent=1))
    elif args.sensitivity:
        print(json.dumps(_clean(sensitivity(model, objective, list(FREE))), indent=1))
    else:
        start = {k: model.params()[k] for k in FREE}
        def fit(executor: Executor | None) -> dict[str, float]:
            return search(model, objective, args.generations, args.popsize, Path(args.log), args.sigma0,
                          args.rng_seed, executor=executor, stream=args.stream)

        if args.ray or args.stream:
            done = fcli.on_executor("", args, fit, prog="cueing fit")
            if isinstance(done, int):
                return done
        else:
            fit(None)
        print(json.dumps(summary(objective, start), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
