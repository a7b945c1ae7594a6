"""What the viewer draws, as plain arrays: no bus, no Rerun, so it tests on its own.

The fovea's features become small images (one 7x7 map per edge orientation, the flow as one arrow per
receptive field), the pointing estimates become arrows from the image centre, and each field's activation is
kept as a rolling space x time history, the paper's Figure 2 seen from above.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

GRID = 7
ORIENTATIONS_DEG = (0, 45, 90, 135)
DIRECTIONS = np.array([(math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)) for k in range(8)])


def edge_maps(values: list[float] | np.ndarray) -> np.ndarray:
    """196 edge features -> (4, 7, 7): one receptive-field map per orientation."""
    return np.asarray(values, np.float32).reshape(GRID, GRID, 4).transpose(2, 0, 1)


def flow_vectors(values: list[float] | np.ndarray) -> np.ndarray:
    """392 flow features -> (49, 2) displacement per receptive field in image axes (x right, y down)."""
    f = np.asarray(values, np.float32).reshape(GRID * GRID, 8)
    v = f @ DIRECTIONS  # y up
    v[:, 1] *= -1
    return v


def rf_centres(width: int, height: int, fovea_px: int = 168) -> np.ndarray:
    """(49, 2) pixel centres of the receptive fields of the central fovea."""
    rf = fovea_px // GRID
    x0, y0 = (width - fovea_px) // 2, (height - fovea_px) // 2
    ys, xs = np.mgrid[0:GRID, 0:GRID]
    return np.stack([x0 + (xs.ravel() + 0.5) * rf, y0 + (ys.ravel() + 0.5) * rf], axis=1)


def angle_arrow(angle_rad: float, width: int, height: int, length_px: float) -> tuple[np.ndarray, np.ndarray]:
    """An arrow from the image centre along an image angle (y up), in pixel axes (y down)."""
    origin = np.array([width / 2, height / 2], np.float32)
    vec = np.array([math.cos(angle_rad), -math.sin(angle_rad)], np.float32) * length_px
    return origin, vec


class History:
    """A rolling (time, space) window of one field's activation, newest row last.

    The picture keeps a fixed height (rows not yet seen are NaN, drawn blank), so the viewer's panel does not
    change shape as a trial fills it.
    """

    def __init__(self, rows: int = 300) -> None:
        self.capacity = rows
        self.rows: deque[np.ndarray] = deque(maxlen=rows)

    def add(self, values: list[float] | np.ndarray) -> None:
        row = np.asarray(values, np.float32)
        if self.rows and self.rows[-1].shape != row.shape:
            self.rows.clear()
        self.rows.append(row)

    def clear(self) -> None:
        self.rows.clear()

    def image(self) -> np.ndarray:
        if not self.rows:
            return np.full((self.capacity, 1), np.nan, np.float32)
        out = np.full((self.capacity, self.rows[-1].size), np.nan, np.float32)
        out[: len(self.rows)] = np.stack(self.rows)
        return out
