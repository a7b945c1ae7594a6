"""The mirror-mean read-out measured on kept nets: each edge net's hold error read plain and read with
`mirror_mean` (the frame and its mirror, averaged), and the same for the mean of all of them. Prints JSON (kept
as docs/results/gesture-limits/round2_mirror.json, which scripts/gesture_limits_results.py reads):

    .venv/bin/python scripts/gesture_mirror_mean.py --data VALIDATION_PARTS... --nets DIR/0/edge0.pt ...

Why: the choice of the mirror-mean read-out is made on validation actors from nets that `deixis gestures
limits --save-weights` already trained; reading them again costs no training.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--data", nargs="+", required=True, help="held-out dataset parts (hold frames are read)")
    ap.add_argument("--nets", nargs="+", type=Path, required=True, help="single grid edge nets (.pt + sidecar)")
    args = ap.parse_args(argv)
    import torch

    from deixis_gesture_lab.frames import Frames
    from deixis_gesture_lab.limits import hold_error
    from deixis_gesture_nets.networks import load, mean_of

    torch.set_num_threads(1)
    f = Frames.concat([Frames.load(Path(p))[0] for p in args.data])
    nets = [(p, load(p)) for p in args.nets]
    rows = [{"net": f"{p.parent.parent.name}/{p.parent.name}/{p.name}", "variant": meta.get("train", {}),
             "plain": hold_error(net, f), "mirror_mean": hold_error(mean_of([net], mirror_mean=True), f)}
            for p, (net, meta) in nets]
    every = [net for _, (net, _) in nets]
    out = {"data": [Path(p).name for p in args.data], "nets": rows}
    if len(every) > 1:
        out["mean_of_all"] = {"nets": len(every), "plain": hold_error(mean_of(every), f),
                              "mirror_mean": hold_error(mean_of(every, mirror_mean=True), f)}
    json.dump(out, sys.stdout, indent=2, sort_keys=True)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
