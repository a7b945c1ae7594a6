"""Targets and read-out of the 8-direction code shared by both networks.

Why this module: the paper decodes an 8-vector by taking the means of the horizontal and vertical components of
its 8 directions, then arctan2 (Dimension Reduction, after Nagai 2005), but gives no encoding. A rectified cosine
tuning curve, t_k = max(0, cos(theta - k*pi/4)), decodes back to exactly theta (the active components are spaced
pi/4 apart, so their resultant lies along theta), and its decoded length is the same for every angle, 2/8. We
report strength relative to that length, so an ideal target has strength 1 and silence has strength 0.

Angles are image-plane radians with y up; pointing down toward the table is ]-pi, 0[.
"""

from __future__ import annotations

import math

import numpy as np

DIRECTIONS = 8
DIRECTION_RAD = np.arange(DIRECTIONS) * (2.0 * math.pi / DIRECTIONS)
UNIT = np.stack([np.cos(DIRECTION_RAD), np.sin(DIRECTION_RAD)], axis=1)  # (8, 2)
TARGET_LENGTH = 0.25  # |mean_k t_k u_k| for any encoded angle: (sum of cos^2 over the active half = 2) / 8
LOWER_EPS_RAD = 1e-3


def encode(angle_rad: np.ndarray | float) -> np.ndarray:
    """Rectified cosine tuning over the 8 directions: (...,) angles -> (..., 8) targets in [0, 1]."""
    a = np.asarray(angle_rad, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise ValueError("encode: angles must be finite")
    return np.maximum(0.0, np.cos(a[..., None] - DIRECTION_RAD)).astype(np.float32)


def resultant(outputs: np.ndarray) -> np.ndarray:
    """Means of the horizontal and vertical components: (..., 8) -> (..., 2) as in the paper."""
    o = np.asarray(outputs, dtype=np.float64)
    if o.shape[-1] != DIRECTIONS:
        raise ValueError(f"outputs must end in {DIRECTIONS} values, got shape {o.shape}")
    return (o[..., :, None] * UNIT).mean(axis=-2)


def decode(outputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(..., 8) outputs -> (angle in ]-pi, pi], strength); strength 1 for an ideal target, 0 for silence."""
    v = resultant(outputs)
    angle = np.arctan2(v[..., 1], v[..., 0])
    strength = np.hypot(v[..., 0], v[..., 1]) / TARGET_LENGTH
    return angle, strength


def to_lower_half(angle_rad: np.ndarray | float) -> np.ndarray:
    """Fold a decoded angle into ]-pi, 0[, where the fields live: an upward angle goes to the nearer end.

    A network can decode slightly above the horizon (e.g. +5 deg for a far-right target); the fields' metric
    dimension is the lower semicircle only, so such an angle is clamped to the horizon on its side.
    """
    a = np.asarray(angle_rad, dtype=np.float64)
    up = a >= 0.0
    right = np.abs(a) <= math.pi / 2
    folded = np.where(up & right, -LOWER_EPS_RAD, np.where(up, -math.pi + LOWER_EPS_RAD, a))
    return np.clip(folded, -math.pi + LOWER_EPS_RAD, -LOWER_EPS_RAD)


def wrap(angle_rad: np.ndarray) -> np.ndarray:
    """Wrap to ]-pi, pi]."""
    a = np.asarray(angle_rad, dtype=np.float64)
    return np.arctan2(np.sin(a), np.cos(a))


def angular_error_deg(pred_rad: np.ndarray, true_rad: np.ndarray) -> np.ndarray:
    """Circular error |wrap(pred - true)| in degrees."""
    return np.degrees(np.abs(wrap(np.asarray(pred_rad) - np.asarray(true_rad))))
