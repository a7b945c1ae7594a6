"""`deixis bench gestures`: the trainer's step, hand-written against autograd and torch.optim, in one run.

Why this bench: "from nothing to trained weights in 5 minutes" is a speed target of the lab, and the trainer
meets it because each mini-batch step is written out by hand (descent.py). This prints both steps' cost on the
same batches, the ratio between them (compare ratios, not absolute figures: the machine is noisy), and the
forward read-out rate of the service. Rows are random: the cost of a step does not depend on the values.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import torch

from deixis_gesture_nets.networks import build
from deixis_proto import EDGE_FEATURES, FLOW_FEATURES

from .descent import Descent
from .training import TrainConfig, _loss


def _autograd_step(kind: str, batch: int, method: str, lr: float, x: torch.Tensor, t: torch.Tensor) -> float:
    """Seconds per step of the reference: nn.Module forward, autograd backward, torch.optim update."""
    net = build(kind)
    opt = torch.optim.Adam(net.parameters(), lr=lr) if method == "adam" else torch.optim.SGD(net.parameters(), lr=lr)
    steps = len(x) // batch
    start = time.perf_counter()
    for i in range(steps):
        xb, tb = x[i * batch : (i + 1) * batch], t[i * batch : (i + 1) * batch]
        opt.zero_grad()
        loss = _loss(net, xb, tb)
        loss.backward()
        opt.step()
        float(loss.detach())  # the trainer reads every batch's error too
    return (time.perf_counter() - start) / steps


def _descent_step(kind: str, batch: int, method: str, lr: float, x: torch.Tensor, t: torch.Tensor) -> float:
    descent = Descent(build(kind), method, lr)
    steps = len(x) // batch
    start = time.perf_counter()
    for i in range(steps):
        descent.step(x[i * batch : (i + 1) * batch], t[i * batch : (i + 1) * batch])
    return (time.perf_counter() - start) / steps


def bench(argv: list[str]) -> dict[str, Any]:
    ap = argparse.ArgumentParser(prog="deixis bench gestures", description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=16384, help="rows per measurement (steps = rows / batch)")
    ap.add_argument("--repeats", type=int, default=3, help="measurements per figure (the best is kept)")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (the trainer's setting: 1)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random rows and weights")
    args = ap.parse_args(argv)
    if args.rows < 128 or args.repeats < 1 or args.threads < 1:
        ap.error("--rows must be >= 128, --repeats and --threads >= 1")
    threads = torch.get_num_threads()
    torch.set_num_threads(args.threads)
    try:
        gen = torch.Generator().manual_seed(args.seed)
        defaults, paper = TrainConfig(), TrainConfig.paper()
        cases = {"edge_adam": ("edge", defaults.batch_size, "adam", defaults.lr),
                 "flow_adam": ("flow", defaults.flow_batch_size, "adam", defaults.lr),
                 "edge_paper_sgd": ("edge", paper.batch_size, "sgd", paper.lr)}
        out: dict[str, Any] = {"rows": args.rows, "torch_threads": args.threads}
        for name, (kind, batch, method, lr) in cases.items():
            rows = args.rows if batch > 1 else max(128, args.rows // 16)  # online SGD: a step per row
            x = torch.rand(rows, EDGE_FEATURES if kind == "edge" else FLOW_FEATURES, generator=gen)
            t = torch.rand(rows, 8, generator=gen)
            ref = min(_autograd_step(kind, batch, method, lr, x, t) for _ in range(args.repeats))
            mine = min(_descent_step(kind, batch, method, lr, x, t) for _ in range(args.repeats))
            out[name] = {"batch": batch, "autograd_us_per_step": round(ref * 1e6, 1),
                         "descent_us_per_step": round(mine * 1e6, 1), "speedup": round(ref / mine, 2),
                         "descent_rows_per_s": round(batch / mine)}
        net = build("edge").eval()
        x = torch.rand(1, EDGE_FEATURES, generator=gen)
        with torch.no_grad():
            start = time.perf_counter()
            for _ in range(2000):
                net(x)
        out["edge_readout_us_per_frame"] = round((time.perf_counter() - start) / 2000 * 1e6, 1)
        return out
    finally:
        torch.set_num_threads(threads)
