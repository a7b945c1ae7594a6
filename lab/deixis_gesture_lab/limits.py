"""What limits the edge net on unseen actors: the same training set read by nets of several sizes and on less data.

Why this measure: a held-out error can be high because the net has not seen enough actors (then its error on
the gestures it trained on is much lower than on new ones, and more data closes the gap) or because it cannot
fit what it sees (then the two are close, and only a larger net or better features lower both). So each variant
is trained on the training parts and scored on its own training gestures' hold frames and on a set of actors it
never saw, with the same hold-frame median as `evaluate`; the variants differ in one thing at a time (data,
convolution channels, hidden units, the angle loss's weight, patience).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from deixis_gesture_nets.tuning import decode

from .frames import Frames
from .metrics import summary
from .train_config import TrainConfig
from .training import train


def hold_error(net: Any, frames: Frames) -> dict[str, float]:
    """The edge net's hold-frame figures on `frames` (pointing, eyes ahead), as `evaluation.score` gives them."""
    import torch

    with torch.no_grad():
        angle, _ = decode(net(torch.as_tensor(np.asarray(frames.edges, dtype=np.float32))).numpy())
    hold = frames.is_phase("hold") & frames.pointing
    return summary(angle[hold], frames.angle_rad[hold], frames.gesture[hold])


def gestures(frames: Frames) -> int:
    return len(np.unique(frames.gesture[frames.pointing]))


def first_actors(frames: Frames, share: float) -> Frames:
    """The first `share` of the actors (by id): a smaller training set of whole actors, for the learning curve."""
    actors = np.unique(frames.actor)
    keep = actors[: max(1, round(share * len(actors)))]
    return frames.select(np.isin(frames.actor, keep))


def run_variant(train_frames: Frames, test_frames: Frames, cfg: TrainConfig, data_share: float = 1.0,
                ensemble: int = 1) -> dict[str, Any]:
    """Train the edge net `ensemble` times (seeds cfg.seed, cfg.seed + 1, ...) on `data_share` of the training
    actors; score each net, and the ensemble (the mean of the nets' 8-codes, decoded as one), on its training
    set and on the unseen actors."""
    import dataclasses

    import torch

    frames = first_actors(train_frames, data_share) if data_share < 1 else train_frames
    start = time.perf_counter()
    nets, runs = [], []
    for k in range(ensemble):
        r = train(frames, "edge", dataclasses.replace(cfg, seed=cfg.seed + k))
        nets.append(r.net)
        runs.append({"epochs": len(r.history), "best_epoch": r.best_epoch, "seconds": r.seconds,
                     "train": hold_error(r.net, frames), "unseen": hold_error(r.net, test_frames)})
    out: dict[str, Any] = {"config": dataclasses.asdict(cfg), "data_share": data_share, "ensemble": ensemble,
                           "train_gestures": gestures(frames), "train_actors": len(np.unique(frames.actor)),
                           "unseen_gestures": gestures(test_frames), "nets": runs,
                           "parameters": int(sum(p.numel() for p in nets[0].parameters()))}
    if ensemble > 1:
        class Mean(torch.nn.Module):
            def __init__(self) -> None:
                super().__init__()
                self.nets = torch.nn.ModuleList(nets)

            def forward(self, x: torch.Tensor) -> torch.Tensor:
                return torch.stack([n(x) for n in self.nets]).mean(dim=0)

        mean = Mean().eval()
        out["ensemble_train"], out["ensemble_unseen"] = hold_error(mean, frames), hold_error(mean, test_frames)
    out["seconds"] = time.perf_counter() - start
    return out
