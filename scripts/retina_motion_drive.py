"""The 2-D model alone on the paper's pointing scenarios, with and without the live motion drive into g.

    python scripts/retina_motion_drive.py --trials 100 --json > motion.json

Why: through the pipeline the retina model's incongruent saccade comes hundreds of steps sooner than the field
model alone on the same trials (docs/results/retina-experiment.md). The live driver (retina_driver.py) puts the
model's `motion_drive` input on (a level into the gaze-change node g at c_motion_g) for every frame on which
the flow network reports the hand moving; the protocols, which the paper scenarios were calibrated on, have no
such stimulus. This runs each scenario's protocol as it is and with motion_drive at c_motion_g while the
protocol's flow input is on (the hand moving: steps 101-300), trial k on the noise default_rng([seed, k]) in
both, so the difference is the drive's alone: the onset's median with its CI, the trials without a saccade and
the share of first saccades that went to the ball (within 4 degrees).
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
from typing import Any

import numpy as np

from deixis_fields.protocol import ProtocolSpec
from deixis_fields.spec import ModelSpec
from deixis_fields.summary import onset_summary
from deixis_fields.trial import TrialSetup, run_condition

BALL_TOL_DEG = 4.0


def with_motion(protocols: ProtocolSpec, scenario: str, level: float) -> ProtocolSpec:
    """The protocol file with motion_drive at `level` on while the scenario's flow input is on."""
    data = copy.deepcopy(protocols.data)
    stimuli = data["protocols"][scenario]["stimuli"]
    for s in [s for s in stimuli if s.get("input") == "flow"]:
        stimuli.append({"input": "motion_drive", "amplitude": level, "t_on": s["t_on"], "t_off": s["t_off"]})
    return ProtocolSpec(data, f"{protocols.source} (+ motion_drive)", dict(protocols.params))


def run(model: str, scenario: str, motion: bool, trials: int, seed: int) -> dict[str, Any]:
    spec = ModelSpec.load(model)
    protocols = ProtocolSpec.load(model)
    level = float(spec.params().get("c_motion_g", 0.0))
    if motion:
        protocols = with_motion(protocols, scenario, level)
    cond = protocols.condition(scenario)
    ball = next(s for s in cond.stimuli if s.input == "object")
    res = run_condition(TrialSetup(spec, protocols, seed, batch=min(trials, 50)), scenario, trials)
    ok = res.onset > 0
    ys = res.landing_y if res.landing_y is not None else np.zeros_like(res.landing)
    near = np.hypot(res.landing - ball.position, ys - ball.y) <= BALL_TOL_DEG
    onsets = [int(o) if o > 0 else None for o in res.onset]
    return {"scenario": scenario, "motion_drive": level if motion else 0.0, "trials": trials,
            "onset": onset_summary(onsets, cond.t_max),
            "to_ball": int((ok & near).sum()), "saccades": int(ok.sum())}


def main(argv: list[str] | None = None) -> int:
    a = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    a.add_argument("--model", default="retina", help="a 2-D model with a motion_drive input (default retina)")
    a.add_argument("--scenarios", default="congruent,incongruent", help="comma-separated protocol conditions")
    a.add_argument("--trials", type=int, default=100, help="trials per scenario and setting (default 100)")
    a.add_argument("--seed", type=int, default=0, help="trial k's noise: default_rng([seed, k]) (default 0)")
    a.add_argument("--json", action="store_true", help="print one JSON object (else one line per row)")
    args = a.parse_args(argv)
    rows = [run(args.model, s, m, args.trials, args.seed) for s in args.scenarios.split(",") for m in (False, True)]
    out = {"model": args.model, "seed": args.seed, "trials": args.trials, "ball_tol_deg": BALL_TOL_DEG, "rows": rows}
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")
    else:
        for r in rows:
            sys.stdout.write(f"{r['scenario']:12s} motion_drive {r['motion_drive']:g}: onset median "
                             f"{r['onset']['median']:.0f}, {r['to_ball']} of {r['saccades']} to the ball\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
