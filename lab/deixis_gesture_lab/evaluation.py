"""Held-out evaluation: folds of unseen actors, an unseen band of angles, an unseen lighting/background family.

Why this design: neighbouring frames are near duplicates, so every split is by actor and gesture, never by
frame. Each fold trains on the actors outside it, with the angle band and the held-out family removed from
training altogether, then is scored on (a) its unseen actors, (b) the band's gestures and (c) the family's
gestures, beside a fingertip-position-only baseline and a shuffled-label control trained the same way.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from tqdm import tqdm

from deixis_gesture_nets.networks import mean_of
from deixis_gesture_nets.pointer import Pointer, Thresholds, calibrate, predict
from deixis_gesture_nets.tuning import decode

from .baseline import FingertipBaseline, shuffled_control
from .frames import Frames
from .metrics import strength_ratio, summary
from .training import TrainConfig, TrainResult, edge_quiet, train

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SplitConfig:
    """Which gestures are held out. Angles in degrees on the image plane (y up, so pointing down is < 0)."""

    folds: int = field(default=3, metadata={"help": "folds of held-out actors"})
    band_deg: tuple[float, float] = field(default=(-110.0, -90.0), metadata={"help": "held-out angle band"})
    family: int = field(default=-1, metadata={"help": "held-out lighting/background family (-1: the last)"})
    motion_px: float = field(default=2.0, metadata={"help": "'real motion': fingertip moved >= this per frame"})
    seed: int = 0


def gesture_angles(frames: Frames) -> dict[int, float]:
    """Each gesture's pointed angle: the median truth angle over its hold frames (else its pointing frames)."""
    out = {}
    for g in np.unique(frames.gesture):
        rows = (frames.gesture == g) & frames.is_phase("hold") & np.isfinite(frames.angle_rad)
        if not rows.any():
            rows = (frames.gesture == g) & frames.pointing
        if rows.any():
            out[int(g)] = float(np.median(frames.angle_rad[rows]))
    return out


def held_out_masks(frames: Frames, cfg: SplitConfig) -> tuple[np.ndarray, np.ndarray]:
    """(band rows, family rows): whole gestures in the held-out angle band, whole held-out family."""
    angles = gesture_angles(frames)
    lo, hi = (math.radians(a) for a in cfg.band_deg)
    in_band = [g for g, a in angles.items() if lo <= a < hi]
    band = np.isin(frames.gesture, in_band)
    families = np.unique(frames.family[frames.family >= 0])
    held_family = families[cfg.family] if len(families) > 1 else -999
    return band, frames.family == held_family


def actor_folds(frames: Frames, cfg: SplitConfig) -> list[np.ndarray]:
    """`cfg.folds` disjoint groups of actor ids (actors with pointing gestures only), seeded."""
    actors = np.unique(frames.actor[frames.pointing])
    if len(actors) < cfg.folds + 1:
        raise ValueError(f"{len(actors)} actors cannot make {cfg.folds} held-out folds and a training set")
    rng = np.random.default_rng(cfg.seed)
    return [np.sort(a) for a in np.array_split(rng.permutation(actors), cfg.folds)]


def score(pointer: Pointer, frames: Frames, baseline: FingertipBaseline | None, cfg: SplitConfig,
          control: Pointer | None = None) -> dict[str, Any]:
    """Every figure of one held-out set: edge, flow, baseline and control, per phase."""
    e_ang, e_str = pointer.edge_readout(frames.edges)
    f_ang, f_str = pointer.flow_readout(frames.flow)
    f_ang = np.where(frames.flow_valid, f_ang, np.nan)
    hold = frames.is_phase("hold") & frames.pointing
    transport = frames.is_phase("transport") & frames.pointing
    late = transport & (frames.t_frac >= 1 / 3)
    moving = transport & frames.flow_valid & (np.nan_to_num(frames.motion_px) >= cfg.motion_px)
    rest = frames.is_phase("rest", "none") & frames.flow_valid & (frames.view == 0)
    g = frames.gesture
    th = pointer.thresholds
    said = (e_str >= th.edge_min_strength) | (frames.flow_valid & (f_str >= th.flow_min_strength))
    pct = lambda rows: float(100.0 * said[rows].mean()) if rows.any() else float("nan")  # noqa: E731
    ahead = frames.view == 0
    out: dict[str, Any] = {
        "detect": {"none_said_gesture_pct": pct(frames.is_phase("none") & ahead),
                   "rest_said_gesture_pct": pct(frames.is_phase("rest") & ahead),
                   "hold_said_gesture_pct": pct(hold), "transport_said_gesture_pct": pct(transport)},
        "false_gesture": false_gesture(said, frames),
        "edge": {"hold": summary(e_ang[hold], frames.angle_rad[hold], g[hold]),
                 "hold_said": summary(e_ang[hold & said], frames.angle_rad[hold & said], g[hold & said]),
                 "transport": summary(e_ang[transport], frames.angle_rad[transport], g[transport]),
                 "transport_late": summary(e_ang[late], frames.angle_rad[late], g[late])},
        "flow": {"transport": summary(f_ang[transport], frames.angle_rad[transport], g[transport]),
                 "moving": summary(f_ang[moving], frames.angle_rad[moving], g[moving]),
                 "hold": summary(f_ang[hold], frames.angle_rad[hold], g[hold]),
                 "rest_over_moving_strength": strength_ratio(f_str[rest], f_str[moving])},
    }
    if baseline is not None:
        b = baseline.predict_rad(frames.fingertip_px)
        out["fingertip"] = {"hold": summary(b[hold], frames.angle_rad[hold], g[hold]),
                            "transport": summary(b[transport], frames.angle_rad[transport], g[transport]),
                            "moving": summary(b[moving], frames.angle_rad[moving], g[moving])}
    if control is not None:
        c_ang, _ = control.edge_readout(frames.edges)
        cf_ang, _ = control.flow_readout(frames.flow)
        out["shuffled"] = {"edge_hold": summary(c_ang[hold], frames.angle_rad[hold]),
                           "flow_moving": summary(cf_ang[moving], frames.angle_rad[moving])}
    return out


def false_gesture(said: np.ndarray, frames: Frames) -> dict[str, dict[str, float]]:
    """Per negative kind (`Frames.negative_kinds`: nobody, rest, poised, saccade, ball): frames, % said "gesture".

    Why per kind: each is a situation of the closed loop in which the pointing field must get no input, and a
    low rate on one (nobody) says nothing of another (the eyes turned away from a pointing hand)."""
    out = {}
    for kind, rows in frames.negative_kinds().items():
        out[kind] = {"frames": int(rows.sum()),
                     "said_pct": float(100.0 * said[rows].mean()) if rows.any() else float("nan")}
    return out


_MEMBER_FRAMES: Frames | None = None  # the frames the member processes train on (inherited by fork, not pickled)


def _member_init() -> None:
    import torch

    torch.set_num_threads(1)


def _train_member(cfg: TrainConfig) -> TrainResult:
    assert _MEMBER_FRAMES is not None
    return train(_MEMBER_FRAMES, "edge", cfg)


def train_members(frames: Frames, cfg: TrainConfig, workers: int = 1, progress: bool = False) -> list[TrainResult]:
    """The `cfg.grid_members` edge nets of a mean net, seeds cfg.seed, cfg.seed + 1, ..., in `workers` processes.

    Why processes: each member trains on one thread (the nets are too small for more to pay), so on a machine
    with free cores the members of a mean net train side by side; each depends on its seed alone."""
    import dataclasses

    global _MEMBER_FRAMES
    configs = [dataclasses.replace(cfg, seed=cfg.seed + k) for k in range(cfg.grid_members)]
    if workers <= 1:
        return [train(frames, "edge", c, progress=progress) for c in configs]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    _MEMBER_FRAMES = frames
    try:
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                                 initializer=_member_init) as pool:
            return list(pool.map(_train_member, configs))
    finally:
        _MEMBER_FRAMES = None


def fit_pointer(frames: Frames, cfg: TrainConfig, progress: bool = False, quantile: float = 0.99,
                flow_from: Pointer | None = None, workers: int = 1) -> Pointer:
    """Train both nets on `frames` and calibrate the "no gesture" thresholds on its quiet frames.

    The threshold sits at `quantile` of the strengths on frames where nobody points (no person, hand at rest;
    for the edge net the frames it learnt silence on, `training.edge_quiet`). The pointer's `meta["nets"]` says
    how each net's training went (epochs run, best epoch, its validation error, seconds, rows). Frames with the
    eyes turned away (after a saccade, the ball fixated) are quiet frames for both nets. `flow_from`: take the
    flow net and its threshold from that pointer, train the edge net alone (a set of hold frames only teaches
    no flow). With `cfg.grid_members` > 1 the edge net is the mean of that many grid nets (seeds seed, ...),
    trained in `workers` processes (each member from its own seed alone, so the same whatever the workers);
    with `cfg.grid_mirror_mean` it reads each frame mirrored too (networks.py). The edge threshold is
    calibrated on the net as shipped.
    """
    kinds = ("edge",) if flow_from is not None else ("edge", "flow")
    members = train_members(frames, cfg, workers, progress) if cfg.grid_members > 1 else []
    runs = {kind: members[0] if kind == "edge" and members else train(frames, kind, cfg, progress=progress)
            for kind in kinds}
    edge = runs["edge"].net
    if members or cfg.grid_mirror_mean:  # the mean of the members' codes, and/or of a frame and its mirror
        edge = mean_of([r.net for r in members] or [edge], mirror_mean=cfg.grid_mirror_mean)
    flow = flow_from.flow_net if flow_from is not None else runs["flow"].net
    quiet = frames.is_phase("none", "rest") | (frames.view != 0)
    e_str = decode(predict(edge, frames.edges[edge_quiet(frames, cfg.edge_silent_poised)]))[1]
    if flow_from is not None:
        flow_min = flow_from.thresholds.flow_min_strength
    else:
        flow_min = calibrate(decode(predict(flow, frames.flow[quiet & frames.flow_valid]))[1], quantile)
    thresholds = Thresholds(edge_min_strength=calibrate(e_str, quantile), flow_min_strength=flow_min)

    def said(r: TrainResult) -> dict[str, Any]:
        return {"epochs": len(r.history), "best_epoch": r.best_epoch, "seconds": r.seconds,
                "best_val": min((h["val"] for h in r.history), default=float("nan")),
                "train_rows": r.config["train_rows"], "val_rows": r.config["val_rows"]}

    nets: dict[str, Any] = {kind: said(r) for kind, r in runs.items()}
    if cfg.grid_members > 1:
        nets["edge_members"] = [said(r) for r in members]
    return Pointer(edge, flow, thresholds, {"nets": nets})


def combine(nets: list[Any], frames: Frames, flow_from: Pointer, mirror_mean: bool = False,
            quantile: float = 0.99, silent_poised: bool = True) -> Pointer:
    """One pointer from edge nets already trained on `frames` (`limits --save-weights`): the mean of their codes
    (read mirrored too with `mirror_mean`), its threshold calibrated on `frames`' quiet frames as `fit_pointer`
    calibrates it, the flow net and its threshold from `flow_from`. Why: the nets a validation sweep trained
    are kept, so the weight set chosen from them needs no second training."""
    edge = mean_of(list(nets), mirror_mean=mirror_mean)
    e_str = decode(predict(edge, frames.edges[edge_quiet(frames, silent_poised)]))[1]
    thresholds = Thresholds(edge_min_strength=calibrate(e_str, quantile),
                            flow_min_strength=flow_from.thresholds.flow_min_strength)
    return Pointer(edge, flow_from.flow_net, thresholds, {"combined": len(nets), "mirror_mean": mirror_mean})


def cross_validate(frames: Frames, split: SplitConfig, cfg: TrainConfig, controls: bool = True,
                   progress: bool = False, only: int | None = None,
                   keep: Callable[[int, Pointer], None] | None = None) -> dict[str, Any]:
    """Train and score one model per actor fold; returns per-fold figures for each held-out set.

    `only`: run fold `only` alone (the folds are the same whichever run, so folds run in separate processes
    add up to the whole); `keep(k, pointer)` is given each fold's trained pointer (to save its weights)."""
    band, family = held_out_masks(frames, split)
    results = []
    folds = actor_folds(frames, split)
    if only is not None and not 0 <= only < len(folds):
        raise ValueError(f"fold {only} does not exist: there are {len(folds)} folds")
    for k, actors in enumerate(tqdm(folds, desc="folds", disable=not progress)):
        if only is not None and k != only:
            continue
        test_actor = np.isin(frames.actor, actors)
        train_rows = ~test_actor & ~band & ~family
        tr = frames.select(train_rows)
        pointer = fit_pointer(tr, cfg)
        if keep is not None:
            keep(k, pointer)
        baseline = FingertipBaseline().fit(tr)
        control = None
        if controls:
            control = Pointer(shuffled_control(tr, "edge", cfg, split.seed + k).net,
                              shuffled_control(tr, "flow", cfg, split.seed + k).net, Thresholds())
        sets = {"actors": test_actor & ~band & ~family, "angle_band": band & ~test_actor,
                "family": family & ~test_actor & ~band}
        fold = {"fold": k, "held_out_actors": [int(a) for a in actors], "train_frames": int(train_rows.sum())}
        for name, rows in sets.items():
            if rows.any():
                fold[name] = score(pointer, frames.select(rows), baseline, split, control)
        results.append(fold)
        log.info("fold %d done", k)
    return {"folds": results, "split": {"folds": split.folds, "band_deg": list(split.band_deg),
                                        "family": split.family, "motion_px": split.motion_px}}
