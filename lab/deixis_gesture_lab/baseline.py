"""Checks against a toy result: a fingertip-position-only baseline and a shuffled-label control.

Why: if regressing the pointed angle from where the fingertip sits in the image comes close to the edge
network, the task is a position look-up and the networks learned nothing about the gesture
(reference/gesture-frontend.md section 5.6). The shuffled-label control trains the same network on labels
permuted across gestures; it must land near chance (45-60 deg), or the evaluation leaks.
"""

from __future__ import annotations

import numpy as np

from deixis_gesture_nets.tuning import decode, encode

from .frames import Frames
from .training import TrainConfig, TrainResult, train

IMAGE_SIZE_PX = (320.0, 240.0)


def _poly(xy: np.ndarray, degree: int) -> np.ndarray:
    """Monomials of the centred, scaled fingertip position up to `degree` (a constant included)."""
    w, h = IMAGE_SIZE_PX
    u = (xy[:, 0] - w / 2) / (w / 2)
    v = (xy[:, 1] - h / 2) / (h / 2)
    cols = [u**i * v**j for i in range(degree + 1) for j in range(degree + 1 - i)]
    return np.stack(cols, axis=1)


class FingertipBaseline:
    """Ridge regression of the 8-direction code from polynomial features of the fingertip pixel position."""

    def __init__(self, degree: int = 3, ridge: float = 1e-3) -> None:
        self.degree = degree
        self.ridge = ridge
        self.coef: np.ndarray | None = None

    def fit(self, frames: Frames, mirror: bool = True) -> FingertipBaseline:
        """Fit on the pointing frames (and their mirror images, as the networks get them)."""
        if mirror:
            frames = Frames.concat([frames, frames.mirrored()])
        rows = frames.pointing & np.all(np.isfinite(frames.fingertip_px), axis=1)
        if not rows.any():
            raise ValueError("fingertip baseline: no pointing frames with a fingertip")
        phi = _poly(frames.fingertip_px[rows], self.degree)
        t = encode(frames.angle_rad[rows]).astype(np.float64)
        a = phi.T @ phi + self.ridge * np.eye(phi.shape[1])
        self.coef = np.linalg.solve(a, phi.T @ t)
        return self

    def predict_rad(self, fingertip_px: np.ndarray) -> np.ndarray:
        """Decoded angles; NaN where there is no fingertip."""
        if self.coef is None:
            raise RuntimeError("fit the baseline first")
        xy = np.asarray(fingertip_px, dtype=np.float64)
        ok = np.all(np.isfinite(xy), axis=1)
        out = np.full(len(xy), np.nan)
        if ok.any():
            out[ok] = decode(_poly(xy[ok], self.degree) @ self.coef)[0]
        return out


def shuffled(frames: Frames, seed: int) -> Frames:
    """A copy whose pointed angles are permuted across gestures (a whole gesture keeps one donor's labels)."""
    rng = np.random.default_rng(seed)
    out = frames.select(np.arange(len(frames)))
    ids = np.unique(frames.gesture[frames.pointing])
    donors = rng.permutation(ids)
    for gid, donor in zip(ids, donors, strict=True):
        mine = np.flatnonzero((frames.gesture == gid) & frames.pointing)
        theirs = frames.angle_rad[(frames.gesture == donor) & frames.pointing]
        out.angle_rad[mine] = theirs[np.arange(len(mine)) % len(theirs)]
    return out


def shuffled_control(frames: Frames, kind: str, cfg: TrainConfig, seed: int) -> TrainResult:
    """Train a `kind` net on shuffled labels (same schedule) for the control row of the evaluation."""
    return train(shuffled(frames, seed), kind, cfg)
