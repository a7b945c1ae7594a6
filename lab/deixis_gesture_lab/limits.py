"""What limits the edge net on unseen actors: the same training set read by nets of several sizes and on less data.

Why this measure: a held-out error can be high because the net has not seen enough actors (then its error on
the gestures it trained on is much lower than on new ones, and more data closes the gap) or because it cannot
fit what it sees (then the two are close, and only a larger net or better features lower both). So each variant
is trained on the training parts and scored on its own training gestures' hold frames and on a set of actors it
never saw, with the same hold-frame median as `evaluate`; the variants differ in one thing at a time (data,
convolution channels, hidden units, the angle loss's weight, patience).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any

import numpy as np

from deixis_gesture_nets.networks import mean_of, save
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


def run_variant(train_frames: Frames, test_frames: Frames | None, cfg: TrainConfig, data_share: float = 1.0,
                ensemble: int = 1, validation: Frames | None = None, keep: Path | None = None) -> dict[str, Any]:
    """Train the edge net `ensemble` times (seeds cfg.seed, cfg.seed + 1, ...) on `data_share` of the training
    actors; score each net, and the ensemble (the mean of the nets' 8-codes, decoded as one), on its training
    set, on the validation actors and on the unseen actors (each where given); with `keep`, each net is
    written to keep/edge<m>.pt (readable by `deixis_gesture_nets.networks.load`).

    Why both a validation and an unseen set: choices between variants are made on validation actors, so that
    the unseen (test) actors are read once per chosen variant and their figure is not tuned to."""
    frames = first_actors(train_frames, data_share) if data_share < 1 else train_frames
    given = {"train": frames, "validation": validation, "unseen": test_frames}
    scored: dict[str, Frames] = {k: v for k, v in given.items() if v is not None}
    start = time.perf_counter()
    nets, runs = [], []
    for k in range(ensemble):
        r = train(frames, "edge", dataclasses.replace(cfg, seed=cfg.seed + k))
        nets.append(r.net)
        if keep is not None:
            save(r.net, keep / f"edge{k}.pt", {"train": dataclasses.asdict(dataclasses.replace(cfg, seed=cfg.seed + k)),
                                               "epochs": len(r.history), "best_epoch": r.best_epoch})
        read = mean_of([r.net], mirror_mean=True) if cfg.grid_mirror_mean else r.net  # read as it would ship
        runs.append({"epochs": len(r.history), "best_epoch": r.best_epoch, "seconds": r.seconds,
                     **{name: hold_error(read, f) for name, f in scored.items()}})
    out: dict[str, Any] = {"config": dataclasses.asdict(cfg), "data_share": data_share, "ensemble": ensemble,
                           "train_gestures": gestures(frames), "train_actors": len(np.unique(frames.actor)),
                           "nets": runs, "parameters": int(sum(p.numel() for p in nets[0].parameters()))}
    for name, f in scored.items():
        if name != "train":
            out[f"{name}_gestures"], out[f"{name}_actors"] = gestures(f), len(np.unique(f.actor))
    if ensemble > 1:  # the whole ensemble, and the mean of its first 2 .. ensemble - 1 nets
        for m in range(2, ensemble + 1):
            mean = mean_of(nets[:m], mirror_mean=True) if cfg.grid_mirror_mean else mean_net(nets[:m])
            figures = {name: hold_error(mean, f) for name, f in scored.items()}
            if m == ensemble:
                out.update({f"ensemble_{name}": v for name, v in figures.items()})
            else:
                out.setdefault("ensemble_of", []).append({"nets": m, **figures})
    out["seconds"] = time.perf_counter() - start
    return out


def mean_net(nets: list[Any]) -> Any:
    """The mean of the nets' 8-codes, as one net: decoded as one, so an ensemble reads out as a single net."""
    import torch

    class Mean(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.nets = torch.nn.ModuleList(nets)

        def forward(self, x: torch.Tensor) -> torch.Tensor:
            return torch.stack([n(x) for n in self.nets]).mean(dim=0)

    return Mean().eval()


def score_weights(folder: str, sets: dict[str, Frames]) -> dict[str, Any]:
    """A trained weight set's edge net (`Pointer.load(folder)`) read on `sets`, no training; a mean net's
    members read alone too. Why: the shipped set is trained once by `deixis gestures train`, then its test
    figure is read here, in the same measure as a variant's."""
    from deixis_gesture_nets.pointer import Pointer

    edge = Pointer.load(folder).edge_net
    out: dict[str, Any] = {"weights": folder, "spec": dataclasses.asdict(edge.spec),
                           "parameters": int(sum(p.numel() for p in edge.parameters())),
                           "whole": {name: hold_error(edge, f) for name, f in sets.items()}}
    if edge.spec.members > 1:
        out["members"] = [{name: hold_error(m, f) for name, f in sets.items()} for m in edge.members]
    return out
