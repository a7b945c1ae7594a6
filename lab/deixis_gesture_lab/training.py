"""Training both networks: the paper's schedule as an option, early stopping on validation as the default.

Why two schedules: the paper trained 10000 epochs at learning rate 0.05 (PyBrain's BackpropTrainer: online
per-sample updates, shuffled each epoch, no momentum, error 1/2 sum (t - y)^2) on ~2500 frames from only 104
videos, a regime that overfits. The default instead holds out whole gestures as a validation set, trains with
Adam on mini-batches and keeps the weights of the best validation epoch; when the validation error has not
improved for `patience` epochs it goes back to that epoch and goes on at 0.3x the learning rate (twice), then
stops. Measured on 12000 gestures, held-out actors: the previous default (lr 1e-3, at most 300 epochs) was
still improving at its cap (best epoch 290); the edge net's hold median went 11.6 -> 10.8 deg, mean 17.5 -> 16.6,
octant 73.8 -> 76.0 % with this schedule, in ~2x the time. No weight decay (PyBrain's default): an L2 term
added to Adam's gradient is divided by Adam's small second moments on the rarely-active edge inputs and drags
their weights to zero; on the same split weight decay 1e-5 -> 0 took the edge hold median from 10.8 to 7.6 deg,
the mean from 16.6 to 12.5 and the octant from 76.0 to 85.4 % (1e-4: 13.5 deg / 19.9 / 68 %); the linear flow
net did not move (moving mean 14.5 -> 14.7 deg).

Mirror images (`Frames.mirrored`) double the gestures for free: a mirrored pointing gesture is a valid one,
by a left-handed actor in a mirrored room, and its copy always sits on the same side of the validation split.

Which frames teach what (see `targets`): both nets learn the rectified cosine code of the truth angle on
pointing frames; frames where nobody points (no hand, rest) teach silence (all-zero outputs), so strength can
tell "no gesture". The flow net's target is also scaled by how far the fingertip moved in the frame, reaching full
length at 8 px/frame (two thirds of the features' 12 px search radius): a still hand (rest, hold) teaches its bias to
stay near zero instead of "pointing" at rest, and its strength grows with the speed of the reach (Nagai's
gaze-shift teaching signal also carried magnitude). Measured: a 4 px full length left the rest strength at
0.3 of the moving one, 8 px at 0.2, with the same angular error.
"""

from __future__ import annotations

import logging
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from deixis_gesture_nets.networks import PointingNet, build
from deixis_gesture_nets.tuning import encode
from deixis_proto import EDGE_ORIENTATIONS_DEG, FEATURE_GRID

from .descent import Descent, TorchDescent
from .frames import Frames
from .train_config import TrainConfig

log = logging.getLogger(__name__)


def edge_quiet(frames: Frames, silent_poised: bool = True) -> np.ndarray:
    """The frames the edge net learns silence on and its threshold is calibrated on: `Frames.still`, and the
    raised hand before a reach (`Frames.poised`) unless `silent_poised` is False.

    Why the poised hand too: after a saccade the hand sits off the fovea's centre and must read as silence; the
    poised hand, 45-90 px back along the pointing line, is the same picture with the eyes ahead, so one rule
    (a hand near the centre at the end of a reach points, a hand elsewhere does not) covers both."""
    return frames.still | (frames.poised if silent_poised else np.zeros(len(frames), dtype=bool))


def targets(frames: Frames, kind: str, full_motion_px: float = 8.0, edge_from_frac: float = 1.0,
            silent_poised: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(inputs, targets (N,8), used-row mask) for the `kind` net. Retract frames are never used.

    Edge: pointing frames -> code(angle), except the first `edge_from_frac` of a reach (by default all of it: a
    hand on its way along the pointing line is not yet the pointing posture, and training on it cost 1.3° of
    hold median on 2000 gestures); no-hand frames and the hand at rest in clips that never point
    (`Frames.still`, every frame with the eyes turned away included) -> zeros, and so the raised hand before a
    reach (`Frames.poised`) unless `silent_poised` is False. Flow: only frames with valid flow; transport
    frames -> code(angle) * min(1, motion/full_motion_px); rest, hold, no-hand and eye-turned frames -> zeros.
    """
    pointing = frames.pointing
    quiet = frames.is_phase("none", "rest") | (frames.view != 0)
    code = np.zeros((len(frames), 8), dtype=np.float32)
    code[pointing] = encode(frames.angle_rad[pointing])
    if kind == "edge":
        early = frames.is_phase("transport") & (frames.t_frac < edge_from_frac)
        used = (pointing & ~early) | edge_quiet(frames, silent_poised)
        return frames.edges[used], code[used], used
    if kind == "flow":
        transport = frames.is_phase("transport") & pointing
        gain = np.clip(np.nan_to_num(frames.motion_px) / full_motion_px, 0.0, 1.0).astype(np.float32)
        code = code * np.where(transport, gain, 0.0)[:, None]
        used = frames.flow_valid & (pointing | quiet)
        return frames.flow[used], code[used], used
    raise ValueError(f"kind must be 'edge' or 'flow', got {kind!r}")


def split_gestures(gesture_ids: np.ndarray, fraction: float, seed: int) -> np.ndarray:
    """A validation mask holding out `fraction` of the distinct gestures (never single frames)."""
    unique = np.unique(gesture_ids)
    rng = np.random.default_rng(seed)
    n_val = max(1, round(fraction * len(unique))) if len(unique) > 1 else 0
    held = rng.choice(unique, size=n_val, replace=False)
    return np.isin(gesture_ids, held)


def augmenting(cfg: TrainConfig) -> bool:
    return bool(cfg.aug_gain_log_std or cfg.aug_noise_std or cfg.aug_rf_dropout or cfg.aug_shift)


def augment(x: torch.Tensor, cfg: TrainConfig, gen: torch.Generator) -> torch.Tensor:
    """A batch of edge features as another actor, light or camera might have given them (a new draw each step).

    Why at the feature level: the unseen-actor error stops falling with more actors of the same kind (a
    generalisation gap, docs/results/gesture-limits.md), and rendering new kinds of actor costs minutes a
    gesture-set; these perturbations are the ones a new scene makes in the 196 values themselves: the overall
    contrast (lighting, skin against background: a gain), sensor noise, a receptive field whose edge was missed
    or occluded (dropout of its 4 orientations), the hand held one receptive field off the fovea's centre (a
    shift of the 7x7 grid, zeros coming in). Targets are unchanged: none of these changes where the finger
    points. Draws come from `gen`, so the same seed gives the same training."""
    n, g, o = len(x), FEATURE_GRID, len(EDGE_ORIENTATIONS_DEG)
    if cfg.aug_shift:
        grid = x.reshape(n, g, g, o)
        moved = torch.rand(n, generator=gen) < cfg.aug_shift
        way = torch.randint(0, 4, (n,), generator=gen)
        out = grid.clone()
        for k, (dr, dc) in enumerate(((1, 0), (-1, 0), (0, 1), (0, -1))):
            rows = moved & (way == k)
            if bool(rows.any()):
                shifted = torch.roll(grid[rows], shifts=(dr, dc), dims=(1, 2))
                if dr:
                    shifted[:, 0 if dr > 0 else g - 1] = 0.0
                if dc:
                    shifted[:, :, 0 if dc > 0 else g - 1] = 0.0
                out[rows] = shifted
        x = out.reshape(n, g * g * o)
    if cfg.aug_gain_log_std:
        x = x * torch.exp(cfg.aug_gain_log_std * torch.randn(n, 1, generator=gen))
    if cfg.aug_rf_dropout:
        keep = (torch.rand(n, g * g, 1, generator=gen) >= cfg.aug_rf_dropout).to(x.dtype)
        x = (x.reshape(n, g * g, o) * keep).reshape(n, g * g * o)
    if cfg.aug_noise_std:
        x = (x + cfg.aug_noise_std * torch.randn(x.shape, generator=gen)).clamp_(min=0.0)
    return x


def _loss(net: PointingNet, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
    """PyBrain's error: 1/2 sum over outputs of (t - y)^2, averaged over the samples of the batch."""
    return 0.5 * ((net(x) - t) ** 2).sum(dim=1).mean()


def _val_loss(net: PointingNet, descent: Descent | TorchDescent, x: torch.Tensor, t: torch.Tensor) -> float:
    """The validation criterion: PyBrain's error, plus the angle loss where the descent adds one."""
    if isinstance(descent, TorchDescent) and descent.angle_loss:
        return float(descent.loss(x, t)[0])
    return float(_loss(net, x, t))


@dataclass
class TrainResult:
    net: PointingNet
    history: list[dict[str, float]]
    best_epoch: int
    seconds: float
    config: dict[str, Any]


def train(frames: Frames, kind: str, cfg: TrainConfig | None = None, progress: bool = False) -> TrainResult:
    """Train a fresh `kind` net on `frames`; validation gestures are drawn from `frames` itself."""
    cfg = cfg or TrainConfig()
    torch.manual_seed(cfg.seed)
    if cfg.mirror:
        frames = Frames.concat([frames, frames.mirrored()])
    x_all, t_all, used = targets(frames, kind, cfg.full_motion_px, cfg.edge_from_frac, cfg.edge_silent_poised)
    if len(x_all) < 2:
        raise ValueError(f"not enough usable frames to train the {kind} net ({len(x_all)})")
    held = frames.actor[used] if cfg.val_split == "actor" else frames.gesture[used]
    val = split_gestures(held, cfg.val_fraction, cfg.seed)  # by actor: early stopping judges new people
    x_tr, t_tr = torch.from_numpy(x_all[~val]), torch.from_numpy(t_all[~val])
    x_va, t_va = torch.from_numpy(x_all[val]), torch.from_numpy(t_all[val])
    arch = cfg.edge_arch if kind == "edge" else "paper"
    net = build(kind, seed=cfg.seed, arch=arch, channels=cfg.grid_channels, hidden=cfg.grid_hidden)
    method = "sgd" if cfg.schedule == "paper" else "adam"
    batch = cfg.batch_size if kind == "edge" else cfg.flow_batch_size
    descent: Descent | TorchDescent
    if arch == "paper":
        descent = Descent(net, method, cfg.lr, 0.0 if cfg.schedule == "paper" else cfg.weight_decay)
    else:
        descent = TorchDescent(net, cfg.lr, cfg.weight_decay, cfg.angle_loss)
    gen = torch.Generator().manual_seed(cfg.seed)
    aug = torch.Generator().manual_seed(cfg.seed + 7919) if kind == "edge" and augmenting(cfg) else None
    best, best_epoch, best_state, history = float("inf"), 0, None, []
    since, drops = 0, 0  # the epoch patience counts from (the best one, or the last drop), drops made
    start = time.perf_counter()
    bar = tqdm(range(1, cfg.epochs + 1), desc=f"train {kind}", disable=not progress, leave=False)
    for epoch in bar:
        order = torch.randperm(len(x_tr), generator=gen)
        total = 0.0
        for i in range(0, len(order), batch):
            idx = order[i : i + batch]
            xb = x_tr.index_select(0, idx)
            total += descent.step(augment(xb, cfg, aug) if aug is not None else xb, t_tr.index_select(0, idx))
        with torch.no_grad():
            net.eval()
            val_loss = _val_loss(net, descent, x_va, t_va) if len(x_va) else float("nan")
            net.train()
        history.append({"epoch": epoch, "train": total / len(x_tr), "val": val_loss})
        bar.set_postfix(train=f"{total / len(x_tr):.4f}", val=f"{val_loss:.4f}")
        if cfg.schedule == "paper" or not len(x_va):
            continue
        if val_loss < best - 1e-6:
            best, best_epoch, since = val_loss, epoch, epoch
            best_state = descent.theta.clone()
        elif epoch - since >= cfg.patience:
            if drops == cfg.lr_drops or best_state is None:
                break
            drops, since = drops + 1, epoch
            descent.theta.copy_(best_state)
            descent.lr *= cfg.lr_drop
    descent.release(best_state)
    if best_state is None:
        best_epoch = len(history)
    net.eval()
    seconds = time.perf_counter() - start
    log.info("%s net: %d epochs, best %d, %.1f s", kind, len(history), best_epoch, seconds)
    return TrainResult(
        net, history, best_epoch, seconds, {**asdict(cfg), "kind": kind, "train_rows": len(x_tr), "val_rows": len(x_va)}
    )
