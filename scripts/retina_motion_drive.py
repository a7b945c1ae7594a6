"""The 2-D model alone on the paper's pointing scenarios with the hand's motion in the fovea, absent, or out.

    python scripts/retina_motion_drive.py --trials 100 --json > motion.json

Why: the retina model's hand-motion field m (retina.toml) takes the moving hand where it is seen, and only its
output outside the fovea disengages fixation (into g and, inhibiting, x). In the paper's scenes the eyes look at
the hand's place while the hand moves (the hand is read in the features' fovea, the image centre before the
first saccade), so the motion must change nothing there: the pipeline's incongruent saccade came hundreds of
steps sooner than the model alone's while the live input was a level into g on whenever the flow network
reported (docs/results/retina-experiment.md before this input). This runs each scenario's protocol as it is
(`hand_motion` at the fovea's centre while the hand moves, steps 101-300, as the live driver puts it), without
`hand_motion`, and with it 17 degrees out (where the hand is seen once the eyes are on the ball), trial k on the
noise default_rng([seed, k]) in every row: the onset's median with its CI, the trials without a saccade, the
first saccades that went to the ball (within 4 degrees).
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
from typing import Any

import numpy as np

from deixis_fields.retina import polar_to_degrees
from deixis_fields.spec import ModelSpec, ProtocolSpec
from deixis_fields.summary import onset_summary
from deixis_fields.trial import TrialSetup, run_condition

BALL_TOL_DEG = 4.0
OUT_DEG = tuple(-v for v in polar_to_degrees(-2.0943951023931953, 80.0))  # the hand seen from the paper's ball
SETTINGS = {"fovea": "at the hand, the fovea's centre (the protocol)", "none": "none",
            "out": f"17 degrees out, at ({OUT_DEG[0]:.1f}, {OUT_DEG[1]:.1f})"}


def with_motion(protocols: ProtocolSpec, scenario: str, setting: str) -> ProtocolSpec:
    """The protocol file with the scenario's hand_motion as it is, removed or moved out of the fovea."""
    data = copy.deepcopy(protocols.data)
    proto = data["protocols"][scenario]
    rest = [s for s in proto["stimuli"] if s.get("input") != "hand_motion"]
    moved = [dict(s, position=OUT_DEG[0], y=OUT_DEG[1]) for s in proto["stimuli"] if s.get("input") == "hand_motion"]
    proto["stimuli"] = {"fovea": proto["stimuli"], "none": rest, "out": rest + moved}[setting]
    return ProtocolSpec(data, f"{protocols.source} (hand_motion: {setting})", dict(protocols.params))


def run(model: str, scenario: str, setting: str, trials: int, seed: int) -> dict[str, Any]:
    spec = ModelSpec.load(model)
    protocols = with_motion(ProtocolSpec.load(model), scenario, setting)
    cond = protocols.condition(scenario)
    ball = next(s for s in cond.stimuli if s.input == "object")
    res = run_condition(TrialSetup(spec, protocols, seed, batch=min(trials, 50)), scenario, trials)
    ok = res.onset > 0
    ys = res.landing_y if res.landing_y is not None else np.zeros_like(res.landing)
    near = np.hypot(res.landing - ball.position, ys - ball.y) <= BALL_TOL_DEG
    onsets = [int(o) if o > 0 else None for o in res.onset]
    return {"scenario": scenario, "hand_motion": setting, "hand_motion_doc": SETTINGS[setting], "trials": trials,
            "onset": onset_summary(onsets, cond.t_max), "to_ball": int((ok & near).sum()), "saccades": int(ok.sum())}


def main(argv: list[str] | None = None) -> int:
    a = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    a.add_argument("--model", default="retina", help="a 2-D model with a hand_motion input (default retina)")
    a.add_argument("--scenarios", default="congruent,incongruent", help="comma-separated protocol conditions")
    a.add_argument("--trials", type=int, default=100, help="trials per scenario and setting (default 100)")
    a.add_argument("--seed", type=int, default=0, help="trial k's noise: default_rng([seed, k]) (default 0)")
    a.add_argument("--json", action="store_true", help="print one JSON object (else one line per row)")
    args = a.parse_args(argv)
    rows = [run(args.model, s, m, args.trials, args.seed) for s in args.scenarios.split(",") for m in SETTINGS]
    out = {"model": args.model, "seed": args.seed, "trials": args.trials, "ball_tol_deg": BALL_TOL_DEG, "rows": rows}
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")
    else:
        for r in rows:
            sys.stdout.write(f"{r['scenario']:12s} hand_motion {r['hand_motion']:6s}: onset median "
                             f"{r['onset']['median']:.0f}, {r['to_ball']} of {r['saccades']} to the ball\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
