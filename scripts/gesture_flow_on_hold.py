"""Whether the flow net's reading can help the edge net's on hold frames: how often it says something there,
how far off it is, and the hold error of the mean of both nets' 8-codes where both speak. Prints JSON (kept
as docs/results/gesture-limits/round2_flow.json, which scripts/gesture_limits_results.py reads):

    .venv/bin/python scripts/gesture_flow_on_hold.py --data PARTS... --edge EDGE.pt [--weights paper]

Why: the issue's third idea was to combine the two readings where both are there; on a held hand the flow
carries no direction, so this measures how often "both are there" happens before anything is built on it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--data", nargs="+", required=True, help="held-out dataset parts (hold frames are read)")
    ap.add_argument("--edge", type=Path, required=True, help="an edge net (networks.save's .pt with its sidecar)")
    ap.add_argument("--weights", default="paper", help="the weight set whose flow net and threshold are read")
    args = ap.parse_args(argv)
    import torch

    from deixis_gesture_lab.frames import Frames
    from deixis_gesture_lab.metrics import summary
    from deixis_gesture_nets.networks import load
    from deixis_gesture_nets.pointer import Pointer
    from deixis_gesture_nets.tuning import decode

    torch.set_num_threads(1)
    f = Frames.concat([Frames.load(Path(p))[0] for p in args.data])
    pointer, (edge, _) = Pointer.load(args.weights), load(args.edge)
    hold = f.is_phase("hold") & f.pointing
    with torch.no_grad():
        ce = edge(torch.as_tensor(f.edges[hold])).numpy()
        cf = pointer.flow_net(torch.as_tensor(f.flow[hold])).numpy()
    e_angle, _ = decode(ce)
    f_angle, f_strength = decode(cf)
    said = (f_strength >= pointer.thresholds.flow_min_strength) & f.flow_valid[hold]
    truth = f.angle_rad[hold]
    both = decode(np.where(said[:, None], (ce + cf) / 2, ce))[0]
    out = {"data": [Path(p).name for p in args.data], "edge": str(args.edge), "weights": args.weights,
           "hold_frames": int(hold.sum()), "flow_valid": int(f.flow_valid[hold].sum()), "flow_said": int(said.sum()),
           "flow_threshold": pointer.thresholds.flow_min_strength,
           "flow_strength_median": float(np.median(f_strength)), "edge_alone": summary(e_angle, truth),
           "flow_where_said": summary(f_angle[said], truth[said]) if said.any() else {},
           "edge_where_flow_said": summary(e_angle[said], truth[said]) if said.any() else {},
           "mean_code_where_both": summary(both, truth)}
    json.dump(out, sys.stdout, indent=2, sort_keys=True)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
