"""What the viewer draws, as plain arrays: no bus, no Rerun, so it tests on its own.

The fovea's features become glyphs where they are in the image (a bar per edge orientation, an arrow per
receptive field's flow), the pointing estimates become arrows from the image centre, and each field's
activation is kept as a rolling space x time picture, the paper's Figure 2 seen from above, coloured here (not
by the browser) so that the colour map, its range and the u = 0 threshold are the same in every field and every
viewer, and the markers (object, pointed places, saccade targets) sit in the picture's own pixels.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from deixis_proto import EDGE_ORIENTATIONS_DEG, FEATURE_GRID, FLOW_DIRECTIONS

GRID = FEATURE_GRID  # the contract's feature layout (proto)
ORIENTATIONS_DEG = EDGE_ORIENTATIONS_DEG
DIRECTIONS = np.array([(math.cos(k * 2 * math.pi / FLOW_DIRECTIONS), math.sin(k * 2 * math.pi / FLOW_DIRECTIONS))
                       for k in range(FLOW_DIRECTIONS)])

# One colour map for every field: u < 0 in dim blues, u > 0 in hot red to yellow, a jump at u = 0 so that the
# threshold is a visible edge. Fixed range (the resting level is -5; peaks reach +5 to +8).
U_RANGE = (-10.0, 10.0)
NEG_LO, NEG_HI = np.array((8, 10, 40)), np.array((80, 110, 170))
POS_LO, POS_HI = np.array((190, 20, 0)), np.array((255, 235, 40))
UNFILLED = (60, 60, 60)  # rows the window has not reached yet: neutral grey, never NaN
OBJECT_RGB = (40, 230, 40)
EDGE_RGB = (0, 220, 255)
FLOW_RGB = (255, 60, 200)
TARGET_RGB = (255, 255, 255)
TRIAL_LINE = (200, 200, 200)


def edge_maps(values: list[float] | np.ndarray) -> np.ndarray:
    """196 edge features -> (4, 7, 7): one receptive-field map per orientation."""
    return np.asarray(values, np.float32).reshape(GRID, GRID, 4).transpose(2, 0, 1)


def flow_vectors(values: list[float] | np.ndarray) -> np.ndarray:
    """392 flow features -> (49, 2) displacement per receptive field in image axes (x right, y down)."""
    f = np.asarray(values, np.float32).reshape(GRID * GRID, 8)
    v = f @ DIRECTIONS  # y up
    v[:, 1] *= -1
    return v


# The fovea in an image: (left, top, side) in its pixels, pixel i spanning [i, i + 1] (Rerun's convention). The
# features service says where it cut it in every EdgeFeatures (`fovea_box_px`); `fovea_box` is the same place
# worked out for a given side, for the frames before it has said.
Box = tuple[float, float, float]


def fovea_origin(width: int, height: int, fovea_px: int, centre: tuple[float, float] | None = None) -> tuple[int, int]:
    """Top-left pixel (x, y) of a fovea of `fovea_px`: central, or around `centre` (the frame's `ahead_px`,
    where the features service cuts it: shifted by whole pixels from the central place)."""
    x0, y0 = (width - fovea_px) // 2, (height - fovea_px) // 2
    if centre is None:
        return x0, y0
    return x0 + round(centre[0] - (width - 1) / 2), y0 + round(centre[1] - (height - 1) / 2)


def fovea_box(width: int, height: int, fovea_px: int, centre: tuple[float, float] | None = None) -> Box:
    x0, y0 = fovea_origin(width, height, fovea_px, centre)
    return float(x0), float(y0), float(fovea_px)


def rf_centres(box: Box) -> np.ndarray:
    """(49, 2) pixel centres of the receptive fields of the fovea `box`."""
    x0, y0, side = box
    rf = side / GRID
    ys, xs = np.mgrid[0:GRID, 0:GRID]
    return np.stack([x0 + (xs.ravel() + 0.5) * rf, y0 + (ys.ravel() + 0.5) * rf], axis=1)


def edge_glyphs(values: list[float] | np.ndarray, box: Box, floor: float = 0.15) -> tuple[np.ndarray, np.ndarray]:
    """Edge features as bars in place: (n, 2, 2) segments through each receptive field's centre along each
    orientation (y up in the feature, y down in pixels), length by strength relative to the frame's strongest
    (a field's values are the share of its 576 pixels on an edge, a few per cent: absolute lengths vanish);
    and (n,) relative strengths in [0, 1] for colouring. Bars under `floor` of the strongest are left out."""
    maps = np.asarray(values, np.float32).reshape(GRID * GRID, 4)
    top = float(maps.max()) if maps.size else 0.0
    if top <= 0:
        return np.zeros((0, 2, 2), np.float32), np.zeros(0, np.float32)
    rel = maps / top
    centres = rf_centres(box)
    half = box[2] / GRID / 2 * 0.95
    segs, strengths = [], []
    for rf, o in zip(*np.nonzero(rel > floor), strict=True):
        a = math.radians(ORIENTATIONS_DEG[o])
        d = np.array([math.cos(a), -math.sin(a)]) * half * (0.3 + 0.7 * float(rel[rf, o]))
        segs.append([centres[rf] - d, centres[rf] + d])
        strengths.append(float(rel[rf, o]))
    return np.asarray(segs, np.float32).reshape(-1, 2, 2), np.asarray(strengths, np.float32)


def angle_arrow(angle_rad: float, width: int, height: int, length_px: float,
                origin_px: tuple[float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """An arrow from the image centre (or `origin_px`, the head's straight-ahead point: head-centred angles)
    along an image angle (y up), in pixel axes (y down)."""
    origin = np.array([width / 2, height / 2] if origin_px is None else origin_px, np.float32)
    vec = np.array([math.cos(angle_rad), -math.sin(angle_rad)], np.float32) * length_px
    return origin, vec


def colourise(u: np.ndarray, lo: float = U_RANGE[0], hi: float = U_RANGE[1]) -> np.ndarray:
    """Activation -> uint8 RGB with the fixed map: blues below 0, hot above, a visible edge at u = 0."""
    u = np.asarray(u, np.float32)
    neg = np.clip(u / lo, 0.0, 1.0)[..., None]  # 1 at lo, 0 at 0
    pos = np.clip(u / hi, 0.0, 1.0)[..., None]
    below = NEG_HI + (NEG_LO - NEG_HI) * neg
    above = POS_LO + (POS_HI - POS_LO) * pos
    return np.where(u[..., None] < 0, below, above).astype(np.uint8)


def angle_column(angle_rad: float | None, x_min: float, x_max: float, samples: int) -> int | None:
    """The sample column of an image angle in a field over [x_min, x_max]; None outside it."""
    if angle_rad is None or not math.isfinite(angle_rad) or x_max <= x_min:
        return None
    pos = (angle_rad - x_min) / (x_max - x_min) * (samples - 1)
    if not math.isfinite(pos):  # a finite angle far outside the field overflows here (1e308 did)
        return None
    col = round(pos)
    return col if 0 <= col < samples else None


@dataclass
class Row:
    """One snapshot of a field and what was marked at that moment (sample columns)."""

    values: np.ndarray
    trial_start: bool = False
    marks: dict[tuple[int, int, int], list[int]] = field(default_factory=dict)


class History:
    """A rolling (time, space) window of one field's activation, newest row last, across trials.

    The window keeps its height: rows it has not reached yet are neutral grey (not NaN, which the browser would
    paint in the top colour). A new trial draws a line instead of clearing, so looping trials read as a strip.
    """

    def __init__(self, rows: int = 180) -> None:
        self.capacity = rows
        self.rows: deque[Row] = deque(maxlen=rows)

    def add(self, values: list[float] | np.ndarray, trial_start: bool = False,
            marks: dict[tuple[int, int, int], list[int]] | None = None) -> None:
        row = np.asarray(values, np.float32)
        if self.rows and self.rows[-1].values.shape != row.shape:
            self.rows.clear()
        self.rows.append(Row(row, trial_start, dict(marks or {})))

    def mark_last(self, colour: tuple[int, int, int], col: int) -> None:
        """Add a mark (a saccade target) to the newest row."""
        if self.rows:
            self.rows[-1].marks.setdefault(colour, []).append(col)

    def clear(self) -> None:
        self.rows.clear()

    def image(self) -> np.ndarray:
        """(rows, samples, 3) uint8: the coloured window, marks and trial lines drawn in."""
        width = self.rows[-1].values.size if self.rows else 2
        out = np.empty((self.capacity, width, 3), np.uint8)
        out[:] = UNFILLED
        if not self.rows:
            return out
        first = self.capacity - len(self.rows)
        out[first:] = colourise(np.stack([r.values for r in self.rows]))
        for i, r in enumerate(self.rows, start=first):
            if r.trial_start:
                out[i, ::2] = TRIAL_LINE
            for colour, cols in r.marks.items():
                big = colour == TARGET_RGB
                for c in cols:
                    lo, hi = max(0, c - (5 if big else 2)), min(width, c + (6 if big else 3))
                    out[max(0, i - (4 if big else 0)) : i + (5 if big else 1), lo:hi] = colour
        return out


def fields_now(values: np.ndarray | Sequence[float], x_min: float, x_max: float, x_scale: float = 100.0,
               y_scale: float = 10.0) -> np.ndarray:
    """A field's activation as a (samples, 2) polyline in the 'fields now' plot: x in rad scaled by `x_scale`,
    u scaled by `y_scale` and flipped (2-D views point y down), so u = 0 is y = 0."""
    u = np.asarray(values, np.float32)
    x = np.linspace(x_min, x_max, u.size, dtype=np.float32)
    return np.stack([x * x_scale, -np.clip(u, *U_RANGE) * y_scale], axis=1)


def clock_stripe(img: np.ndarray, wall_s: float, bits: int = 14, block_px: int = 20, rows: int = 16) -> None:
    """Paint wall-clock tenths of a second (mod 2**bits) into the image's top rows, for measuring the browser's lag
    from a screenshot: a magenta start block, one block per bit (green 1, red 0), a magenta end block (see
    `read_clock`: the two ends give the block's width in a scaled, blurred picture). 16 rows: a JPEG codes colour
    per 16 x 16 pixels, so a stripe of whole such rows keeps the picture's colours out of it."""
    code = int(wall_s * 10) % (1 << bits)
    img[:rows, :block_px] = (255, 0, 255)
    for k in range(bits):
        on = (code >> (bits - 1 - k)) & 1
        img[:rows, (k + 1) * block_px : (k + 2) * block_px] = (0, 255, 0) if on else (255, 0, 0)
    img[:rows, (bits + 1) * block_px : (bits + 2) * block_px] = (255, 0, 255)


def _runs(row: np.ndarray) -> list[tuple[int, int]]:
    """The (first, end) of each run of True in a row."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], row.astype(np.int8), [0]))))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def read_clock(rgb: np.ndarray, bits: int = 14) -> int | None:
    """Decode `clock_stripe` from a screenshot (RGB): the code, or None when no stripe is visible.

    The block's width is the distance between the start and the end block over bits + 1 (a blurred edge makes one
    block's own width a pixel short, which over 14 blocks lands in the wrong one), and each bit is the mean of
    the middle of its block over the stripe's middle rows (a JPEG rings at the blocks' edges)."""
    px = rgb.astype(np.int16)
    magenta = (px[..., 0] > 200) & (px[..., 1] < 40) & (px[..., 2] > 200)
    best: tuple[float, int, int, float] | None = None  # (score, row, x0, block)
    for row in np.flatnonzero(magenta.sum(axis=1) >= 6):
        runs = _runs(magenta[row])
        x0, e0 = max(runs, key=lambda r: r[1] - r[0])
        width = e0 - x0
        # the end block: about bits + 1 widths on, at least half as wide
        ends = [(a, e) for a, e in runs if abs(a - x0 - (bits + 1) * width) <= 2 + bits and e - a >= width / 2]
        if not ends:
            continue
        xe = min(ends, key=lambda r: abs(r[0] - x0 - (bits + 1) * width))[0]
        score = width + (ends[0][1] - ends[0][0])
        if best is None or score > best[0]:
            best = (score, int(row), x0, (xe - x0) / (bits + 1))
    if best is None:
        return None
    _, y, x0, block = best
    wide = np.zeros(px.shape[0], bool)  # the stripe's rows: a start block as wide as the best's
    for yy in np.flatnonzero(magenta[:, x0 : x0 + max(1, int(block))].sum(axis=1) >= max(3, int(block * 0.75))):
        wide[yy] = True
    top = bottom = y
    while top > 0 and wide[top - 1]:
        top -= 1
    while bottom + 1 < wide.size and wide[bottom + 1]:
        bottom += 1
    h = bottom - top + 1
    y0, y1 = top + h // 4, bottom + 1 - h // 4
    code = 0
    for k in range(bits):
        xa, xb = int(x0 + (k + 1.25) * block), int(x0 + (k + 1.75) * block) + 1
        r, g = px[y0:y1, xa:xb, 0].mean(), px[y0:y1, xa:xb, 1].mean()
        code = (code << 1) | int(g > r)
    return code


def sent_label(img: np.ndarray, wall_s: float, model: str = "") -> None:
    """Write the local wall clock (HH:MM:SS) and, on a second line, `model` (the model time) into the image's
    bottom-left corner: the page then shows when the picture it draws was sent, so a person sees its lag against
    any clock (the soak reads the stripe instead). The size follows the image's (a live page's is half size)."""
    import cv2  # only here: the rest of the module is plain numpy

    h = img.shape[0]
    size = 0.4 * min(1.0, max(0.3, h / 240)) / (0.75 if h < 200 else 1.0)
    lines = ["sent " + time.strftime("%H:%M:%S", time.localtime(wall_s))] + ([model] if model else [])
    step = int(18 * size / 0.4)
    for i, text in enumerate(reversed(lines)):
        y = h - 6 - i * step
        cv2.putText(img, text, (4, y), cv2.FONT_HERSHEY_SIMPLEX, size, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(img, text, (4, y), cv2.FONT_HERSHEY_SIMPLEX, size, (255, 255, 255), 1, cv2.LINE_AA)
