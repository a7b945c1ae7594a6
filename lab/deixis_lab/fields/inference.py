"""What the paper's three runs pin down: simulation-based inference of the paper model's calibrated parameters.

The seed paper reports one run per scenario: saccade onsets at 551 (object), 284 (congruent) and 807
(incongruent) steps. calibration.py fits medians over many trials to these numbers; that gives one point and
says nothing about which other values would do as well. Here neural posterior estimation (`sbi`'s NPE, a
masked autoregressive flow, the lab extra) answers it: which parameter values the three runs are consistent
with, and which parameters they leave free.

Why these parameters (`FREE`): of the seven the calibration frees, the five that act through different
scenarios: `c_pa` (perception -> attention, the only new coupling in the object scenario), `tau_r` and
`a_pointing` (how fast and how strongly the pointing field rises: both pointing scenarios), `c_ra_exc` and
`c_ra_gi` (the pointing -> attention projection's excitation and global inhibition: speeds congruent, lets the
pointed place race in incongruent). Left at their calibrated values: `c_rr_exc` (the pointing field's lateral
excitation, whose effect is another way to reach the ignition `a_pointing` sets) and `sigma_ra_exc` (the
projection's width, calibrated to its bound, where a broad bump's strength is `c_ra_exc`'s business).

Why the prior: a box of a factor `--factor` (default 2) either way of each calibrated value, log-uniform
(every one is a gain or a time constant, positive and meaningful in ratios); inference runs on the logs, where
the prior is sbi's BoxUniform, so contraction (1 - posterior variance / prior variance) is in that space too.

Why the observation is the three single trials (`--summary single`): that is what the paper has. A parameter
set draws one trial per scenario, each with noise of its own (`default_rng([seed, 3 i + j])`), and x is the
three log onsets; a trial without a saccade in the 3000-step window is censored at the window (summary.py's
rule), so it is one point mass of x, not dropped. The contrast (`--summary distribution`) is what a
distribution would pin down: x is each scenario's log median, log(1 + IQR) and saccade share over `--trials`
trials; no such data exist, so its x_o is the model itself at the calibrated values on seeds no simulation used
(an identifiability check, not a fit). Both report contraction at x_o and its mean over held-out simulations
(x drawn from the prior), which does not depend on one lucky observation.

Why checks beside NPE: a flow fitted to a flat posterior inside a box still puts a bell there, so its
contraction alone overstates. `--null` (x shuffled across the simulations) measures that floor; `rejection`
(the nearest 5% of the simulations, no network) errs the other way; the held-out coverage of the 90%
intervals says how over-confident the flow is.

Speed: one engine per simulator (compiled once, `Simulator.rebuild` after the new values, `Simulator.reseed` per
trial: no rebuild), the batch-of-one compiled step, a trial stopped at its onset. Simulations are appended to
`--cache` (JSON lines) as they run, so an interrupted run resumes; the paper model's files are untouched.

    deixis fields infer --simulations 2000 --cache sims.jsonl --plot pair.png --json > sbi.json
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import itertools
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from deixis_fields.spec import ModelSpec, ProtocolSpec

# the engine, the trials and sbi are imported where used: `deixis` registers this command at every start

SCENARIOS = ("object", "congruent", "incongruent")
OBSERVED = (551.0, 284.0, 807.0)  # the paper's single runs, steps
FREE = ("c_pa", "tau_r", "a_pointing", "c_ra_exc", "c_ra_gi")


def prior_box(model: ModelSpec, names: tuple[str, ...] = FREE, factor: float = 2.0) -> dict[str, tuple[float, float]]:
    """Each parameter's log-uniform box: its calibrated value divided and multiplied by `factor`."""
    values = model.params()
    return {k: (values[k] / factor, values[k] * factor) for k in names}


def log_bounds(box: dict[str, tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    return np.log([b[0] for b in box.values()]), np.log([b[1] for b in box.values()])


def draw_theta(box: dict[str, tuple[float, float]], seed: int, i: int) -> np.ndarray:
    """Simulation i's log-parameters: its own stream, so a resumed run draws the same sets."""
    lo, hi = log_bounds(box)
    return np.random.default_rng([seed, 7, i]).uniform(lo, hi)


def single_features(onsets: np.ndarray, window: int) -> np.ndarray:
    """Log onsets, a no-saccade trial (-1) censored at the window."""
    from deixis_fields.summary import censored_onsets

    values, _ = censored_onsets(onsets, window)
    return np.log(values)


def distribution_features(onsets: list[np.ndarray], window: int) -> np.ndarray:
    """Per scenario: log median, log(1 + IQR) over every trial (censored at the window) and saccade share."""
    from deixis_fields.summary import censored_onsets

    out = []
    for o in onsets:
        values, cens = censored_onsets(o, window)
        q25, q50, q75 = np.percentile(values, [25, 50, 75])
        out += [math.log(q50), math.log1p(q75 - q25), 1.0 - float(cens.mean())]
    return np.asarray(out)


class Simulator:
    """The paper's three scenarios at given values of the free parameters, on one reused engine."""

    def __init__(self, model: ModelSpec, protocols: ProtocolSpec, seed: int) -> None:
        from deixis_fields import simulator
        from deixis_fields.builder import build

        self.model, self.protocols, self.seed = copy.deepcopy(model), protocols, seed
        self.engine = simulator.Simulator(build(self.model, saccade=protocols.saccade()), [seed], [0], True)

    def set(self, params: dict[str, float]) -> None:
        for k, v in params.items():
            self.model.set_param(k, float(v))
        self.engine.rebuild()

    def onset(self, name: str, trial: int) -> int:
        """One trial's first-saccade onset (-1: none in the window), run until the onset only."""
        cond, eng = self.protocols.condition(name), self.engine
        eng.reseed([self.seed], [trial])
        for t0, t1 in itertools.pairwise([*cond.change_steps(), cond.t_max + 1]):
            eng.set_stimuli(cond.active(t0))
            t = t0
            while t < t1 and eng.onset[0] < 0:
                n = min(t1 - t, 25)
                eng.step(n)
                t += n
            if eng.onset[0] >= 0:
                break
        return int(eng.onset[0])

    def window(self) -> int:
        return self.protocols.condition(SCENARIOS[0]).t_max

    def single(self, params: dict[str, float], i: int) -> np.ndarray:
        """x of simulation i: one trial per scenario, trial 3 i + j of scenario j."""
        self.set(params)
        return single_features(np.array([self.onset(n, 3 * i + j) for j, n in enumerate(SCENARIOS)]), self.window())

    def distribution(self, params: dict[str, float], i: int, trials: int) -> np.ndarray:
        """x of simulation i over `trials` trials a scenario (the batched run, trials of their own)."""
        from deixis_fields.trial import TrialSetup, run_condition

        self.set(params)
        setup = TrialSetup(self.model, self.protocols, self.seed, batch=trials)
        onsets = [run_condition(setup, n, trials, first=(3 * i + j) * trials).onset for j, n in enumerate(SCENARIOS)]
        return distribution_features(onsets, self.window())


def simulate(sim: Simulator, box: dict[str, tuple[float, float]], n: int, summary: str, trials: int, seed: int,
             cache: Path | None = None, progress: bool = False) -> tuple[np.ndarray, np.ndarray, float | None]:
    """n (log-theta, x) pairs, read from `cache` where it has them (same settings) and appended there, and the
    mean seconds a simulation took over those whose time the cache kept."""
    header = {"summary": summary, "trials": trials if summary == "distribution" else 1, "seed": seed,
              "box": {k: list(v) for k, v in box.items()}}
    rows: list[list[Any]] = []
    if cache is not None and cache.exists():
        lines = [json.loads(s) for s in cache.read_text().splitlines() if s.strip()]
        if lines and lines[0] != header:
            raise SystemExit(f"--cache {cache}: made with other settings ({lines[0]})")
        rows = [[ln["theta"], ln["x"], ln.get("s")] for ln in lines[1:]]
    fh = None
    if cache is not None:
        fh = cache.open("a")
        if not rows and cache.stat().st_size == 0:
            fh.write(json.dumps(header) + "\n")
    t0, done0 = time.time(), len(rows)
    names = list(box)
    for i in range(len(rows), n):
        theta = draw_theta(box, seed, i)
        params = dict(zip(names, np.exp(theta), strict=True))
        t1 = time.time()
        x = sim.single(params, i) if summary == "single" else sim.distribution(params, i, trials)
        rows.append([theta.tolist(), x.tolist(), round(time.time() - t1, 3)])
        if fh is not None:
            fh.write(json.dumps({"i": i, "theta": rows[-1][0], "x": rows[-1][1], "s": rows[-1][2]}) + "\n")
            fh.flush()
        if progress and (i + 1) % 50 == 0:
            print(f"{i + 1}/{n} simulations, {(time.time() - t0) / (i + 1 - done0):.2f} s each", file=sys.stderr)
    if fh is not None:
        fh.close()
    rows = rows[:n]
    timed = [r[2] for r in rows if r[2] is not None]  # seconds a simulation, as each was run (None: not kept)
    return np.array([r[0] for r in rows]), np.array([r[1] for r in rows]), \
        (float(np.mean(timed)) if timed else None)


class _NoLogs:
    """sbi's tracker protocol doing nothing: its default writes TensorBoard logs into ./sbi-logs wherever it runs."""

    log_dir = None

    def log_metric(self, name: str, value: float, step: int | None = None) -> None: ...
    def log_metrics(self, metrics: dict[str, float], step: int | None = None) -> None: ...
    def log_params(self, params: dict[str, Any]) -> None: ...
    def add_figure(self, name: str, figure: Any, step: int | None = None) -> None: ...
    def flush(self) -> None: ...


def train(theta: np.ndarray, x: np.ndarray, box: dict[str, tuple[float, float]], seed: int) -> Any:
    """NPE (a MAF) on the pairs, prior BoxUniform on the log box; the amortised posterior."""
    import torch
    from sbi.inference import NPE
    from sbi.neural_nets import MAFConfig
    from sbi.utils import BoxUniform

    torch.manual_seed(seed)
    lo, hi = log_bounds(box)
    prior = BoxUniform(torch.tensor(lo, dtype=torch.float32), torch.tensor(hi, dtype=torch.float32))
    npe = NPE(prior=prior, density_estimator=MAFConfig(), show_progress_bars=False,
              tracker=_NoLogs())
    npe.append_simulations(torch.tensor(theta, dtype=torch.float32), torch.tensor(x, dtype=torch.float32))
    with contextlib.redirect_stdout(sys.stderr):  # sbi prints its convergence line: stdout stays the JSON
        npe.train(training_batch_size=100)
    return npe.build_posterior()


def sample(posterior: Any, x: np.ndarray, n: int) -> np.ndarray:
    import torch

    return posterior.sample((n,), x=torch.tensor(x, dtype=torch.float32), show_progress_bars=False).numpy()


def contraction(samples: np.ndarray, box: dict[str, tuple[float, float]]) -> np.ndarray:
    """1 - posterior variance / prior variance, per parameter, in the log space (prior: span² / 12)."""
    lo, hi = log_bounds(box)
    return 1.0 - samples.var(axis=0) / ((hi - lo) ** 2 / 12.0)


def describe(samples: np.ndarray, box: dict[str, tuple[float, float]]) -> dict[str, dict[str, Any]]:
    """Per parameter: the prior box, the posterior median and 90% interval (natural units), contraction."""
    c = contraction(samples, box)
    q = np.exp(np.percentile(samples, [5, 50, 95], axis=0))
    return {k: {"prior": list(box[k]), "median": float(q[1, j]), "q05": float(q[0, j]), "q95": float(q[2, j]),
                "contraction": float(c[j])} for j, k in enumerate(box)}


def rejection(theta: np.ndarray, x: np.ndarray, x_o: np.ndarray, share: float = 0.05) -> np.ndarray:
    """The cross-check without a network: the simulations whose x lies nearest x_o (z-scored), their theta.
    Its acceptance region is wide at this budget, so it contracts less than the truth: a lower bound beside
    NPE's, which a flow can overstate."""
    sd = x.std(axis=0)
    sd[sd == 0] = 1.0
    d = np.linalg.norm((x - x_o) / sd, axis=1)
    return theta[np.argsort(d)[:max(20, int(share * len(theta)))]]


def verdict(c: float) -> str:
    return "pinned" if c >= 0.5 else "free" if c < 0.2 else "partly"


def pair_plot(samples: np.ndarray, box: dict[str, tuple[float, float]], calibrated: dict[str, float],
              path: Path, title: str) -> None:
    """sbi's pair plot of the log10 posterior over the prior box, the calibrated values marked."""
    import matplotlib

    matplotlib.use("Agg")
    from sbi.analysis import pairplot

    lo, hi = log_bounds(box)
    fig, _ = pairplot(samples / math.log(10), limits=np.stack([lo, hi], 1) / math.log(10),
                      points=[np.log10([calibrated[k] for k in box])], labels=[f"log10 {k}" for k in box],
                      figsize=(9, 9))
    fig.suptitle(title)
    fig.savefig(path, dpi=90)


def run(args: argparse.Namespace) -> dict[str, Any]:
    t_start = time.time()
    command = "deixis fields " + " ".join(a for a in sys.argv[sys.argv.index("infer"):]) \
        if "infer" in sys.argv else None
    model, protocols = ModelSpec.load("paper"), ProtocolSpec.load("paper")
    names = tuple(args.params.split(",")) if args.params else FREE
    box = prior_box(model, names, args.factor)
    calibrated = {k: model.params()[k] for k in names}
    sim = Simulator(model, protocols, args.seed)
    theta, x, per = simulate(sim, box, args.simulations, args.summary, args.trials, args.seed,
                             Path(args.cache) if args.cache else None, not args.no_progress)
    if args.null:  # x shuffled across the simulations: it says nothing of theta, so whatever contracts is the flow's
        x = x[np.random.default_rng([args.seed, 11]).permutation(len(x))]
    held = max(0, min(args.held_out, len(theta) // 10))
    posterior = train(theta[held:], x[held:], box, args.seed)
    observed: dict[str, Any]
    if args.summary == "single":
        x_o, observed = np.log(OBSERVED), dict(zip(SCENARIOS, OBSERVED, strict=True))
    else:  # the model at its calibrated values, on trials no simulation drew
        ref = Simulator(model, protocols, args.seed + 1)
        x_o = ref.distribution(calibrated, 10**6, args.trials)
        observed = {"x_o (model at the calibrated values)": [round(float(v), 4) for v in x_o]}
    post = sample(posterior, x_o, args.samples)
    held_c, cover = np.full(len(names), math.nan), np.full(len(names), math.nan)
    if held:  # contraction where x came from the prior, and whether the 90% intervals hold the truth 90% of the time
        draws = [sample(posterior, x[i], args.samples) for i in range(held)]
        held_c = np.mean([contraction(d, box) for d in draws], axis=0)
        q = np.array([np.percentile(d, [5, 95], axis=0) for d in draws])
        cover = ((q[:, 0] <= theta[:held]) & (theta[:held] <= q[:, 1])).mean(axis=0)
    out: dict[str, Any] = {
        "command": command, "null": bool(args.null), "summary": args.summary, "simulations": len(theta),
        "trained_on": len(theta) - held, "held_out": held,
        "trials_per_scenario": args.trials if args.summary == "distribution" else 1, "seed": args.seed,
        "factor": args.factor, "observed": observed, "calibrated": calibrated,
        "posterior": describe(post, box), "correlation_log": np.round(np.corrcoef(post.T), 3).tolist(),
        "held_out_contraction": dict(zip(names, map(float, held_c), strict=True)),
        "held_out_coverage90": dict(zip(names, map(float, cover), strict=True)),
        "rejection_contraction": dict(zip(names, map(float, contraction(rejection(theta, x, x_o), box)), strict=True)),
        "censored_share": float((x[:, :3] >= math.log(sim.window()) - 1e-9).mean()) if args.summary == "single"
        else None, "seconds_per_simulation": per, "wall_s": round(time.time() - t_start, 1)}
    for d in out["posterior"].values():
        d["verdict"] = verdict(d["contraction"])
    if args.plot:
        pair_plot(post, box, calibrated, Path(args.plot), f"NPE posterior, {args.summary}: x_o = {observed}"[:90])
        out["plot"] = args.plot
    return out


def add_parser(sub: Any) -> None:
    """`deixis fields infer` (cli.py registers it)."""
    p = sub.add_parser("infer", help="simulation-based inference (sbi NPE) of the paper model's calibrated "
                                     "parameters from the three scenarios' onsets")
    p.add_argument("--summary", choices=("single", "distribution"), default="single",
                   help="single: x = one trial's log onset per scenario (the paper's data); distribution: per "
                        "scenario log median, log(1+IQR), saccade share of --trials trials")
    p.add_argument("--simulations", type=int, default=2000, help="parameter sets simulated (default 2000)")
    p.add_argument("--trials", type=int, default=10, help="distribution: trials a scenario (default 10)")
    p.add_argument("--params", default=None, help=f"comma-separated free parameters (default {','.join(FREE)})")
    p.add_argument("--factor", type=float, default=2.0, help="log-uniform prior: calibrated value ×/÷ this")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the parameter draws and of each simulation's trials (default 0)")
    p.add_argument("--samples", type=int, default=4000, help="posterior samples")
    p.add_argument("--held-out", type=int, default=20, help="simulations kept out of training (mean contraction)")
    p.add_argument("--cache", default=None, help="JSON lines of the simulations: appended as they run, reused")
    p.add_argument("--plot", default=None, help="pair plot PNG")
    p.add_argument("--null", action="store_true", help="a control: x shuffled across simulations (no information), "
                                                       "so the contraction reported is the estimator's floor")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--no-progress", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    import torch

    torch.set_num_threads(1)
    out = run(args)
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        for k, d in out["posterior"].items():
            print(f"{k:12s} prior [{d['prior'][0]:.4g}, {d['prior'][1]:.4g}]  median {d['median']:.4g}  "
                  f"90% [{d['q05']:.4g}, {d['q95']:.4g}]  contraction {d['contraction']:.2f} ({d['verdict']})")
    return 0
