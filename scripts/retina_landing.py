"""Where a 2-D model's saccade target scatters from, the field model alone: its aim with each noise source off.

    python scripts/retina_landing.py --trials 40 --json > landing.json

Why a script and not a flag of `deixis fields simulate`: this is a study of one question (why the retina
model's first saccade lands a degree or two from the ball) and its answer, one run of the engine per noise
setting; its output goes into docs/results/retina-experiment.md through scripts/retina_experiment_results.py.
Per protocol (the ball straight below the gaze, `below`; the paper's place, `object`) and setting (as shipped,
and each of the attention field's noise q_a and the motor field's q_s set to 0 by the model's --set, so the
model's own parameters are untouched), the first saccade's target against the protocol's ball: the distance's
median with its 95 % CI and 90th percentile, the mean offset (a bias) and its spread per axis, and the onsets.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np

from deixis_fields.spec import ModelSpec, ProtocolSpec
from deixis_fields.summary import describe
from deixis_fields.trial import TrialSetup, run_condition

SETTINGS: dict[str, dict[str, float]] = {"as shipped": {}, "q_a = 0": {"q_a": 0.0}, "q_s = 0": {"q_s": 0.0},
                                         "q_a = q_s = 0": {"q_a": 0.0, "q_s": 0.0}}


def aim(model: str, protocol: str, overrides: dict[str, float], trials: int, seed: int) -> dict[str, Any]:
    """The first saccade's target of `trials` trials against the protocol's object place (degrees)."""
    spec = ModelSpec.load(model)
    for name, value in overrides.items():
        spec.set_param(name, value)
    protocols = ProtocolSpec.load(model)
    ball = next(s for s in protocols.condition(protocol).stimuli if s.input == "object")
    res = run_condition(TrialSetup(spec, protocols, seed, batch=min(trials, 50)), protocol, trials)
    ok = res.onset > 0
    ys = res.landing_y if res.landing_y is not None else np.zeros_like(res.landing)
    dx, dy = res.landing[ok] - ball.position, ys[ok] - ball.y
    err = np.hypot(dx, dy)
    return {"protocol": protocol, "settings": overrides, "trials": trials, "saccades": int(ok.sum()),
            "ball_deg": [ball.position, ball.y], "error_deg": describe(err),
            "error_p90_deg": float(np.percentile(err, 90)) if err.size else math.nan,
            "bias_deg": [float(dx.mean()), float(dy.mean())] if err.size else [math.nan, math.nan],
            "sd_deg": [float(dx.std()), float(dy.std())] if err.size else [math.nan, math.nan],
            "onset": describe(res.onset[ok].astype(float))}


def main(argv: list[str] | None = None) -> int:
    a = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    a.add_argument("--model", default="retina", help="a 2-D model (default retina)")
    a.add_argument("--protocols", default="below,object", help="comma-separated conditions of its protocol file")
    a.add_argument("--trials", type=int, default=40, help="trials per protocol and setting (default 40)")
    a.add_argument("--seed", type=int, default=0, help="trial k's noise: default_rng([seed, k]) (default 0)")
    a.add_argument("--json", action="store_true", help="print one JSON object (else one line per row)")
    args = a.parse_args(argv)
    rows = [{"setting": name, **aim(args.model, p, o, args.trials, args.seed)}
            for p in args.protocols.split(",") for name, o in SETTINGS.items()]
    out = {"model": args.model, "seed": args.seed, "trials": args.trials, "rows": rows}
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")
    else:
        for r in rows:
            e = r["error_deg"]
            sys.stdout.write(f"{r['protocol']:8s} {r['setting']:14s} median {e['median']:.2f} deg "
                             f"p90 {r['error_p90_deg']:.2f} bias {r['bias_deg'][0]:+.2f} {r['bias_deg'][1]:+.2f}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
