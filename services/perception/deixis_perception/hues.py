"""Objects found without being told their colours: every compact blob of saturated colour, named by its hue class.

Why: a real camera's scene is not announced. What a person sets on a table to be looked at (a ball, a cup, a
toy) is mostly one saturated colour and roughly as wide as it is long, wholly in view; what else is in view is
either unsaturated (walls, skin, wood in most light), or saturated but not an object in that sense: a sleeve or
a shirt is long, or large, or runs out of the frame. So the rule is a colour rule and a shape rule:

- colour: saturation >= `min_saturation` and value >= `min_value` (HSV, OpenCV's 0..255), then each pixel's hue
  put in one of eight classes (red, orange, yellow, green, cyan, blue, purple, magenta: `HUE_CLASSES`, OpenCV hue
  0..179, red wrapping through 0); a class's pixels are cleaned (opening, closing) and split into connected blobs.
- shape: a blob is an object when it is at least `min_area_px` and at most `max_area_frac` of the frame; does
  not run out of the frame (the frame's edge cutting it along more than `edge_cut` of its width: its centroid
  would not be the object's; a ball that only touches the edge, as robot_sim's does 100 px below the centre,
  stays one); is no longer than `max_elongation` times its width (the principal axes of its second moments);
  fills at least `min_solidity` of its convex hull (a bent arm, an L of sleeve and shirt do not); and lies at
  least `surface_gap` of the frame's width from the class's blobs that are not objects (a piece of shirt seen
  past a hand is not an object).

The default saturation floor (150) sits above robot_sim's wooden table (about 131) and skin (about 91) and well
below its balls (about 200-225), so in its shipped scenes neither the table nor a hand is a candidate; the red
sleeve and shirt are, and the shape rule is what turns them down. Measured figures: docs/results/perception.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

# (name, lowest hue, highest hue), OpenCV hue 0..179 (degrees / 2); red wraps past 179 through 0
HUE_CLASSES: tuple[tuple[str, int, int], ...] = (
    ("red", 165, 7), ("orange", 8, 21), ("yellow", 22, 37), ("green", 38, 82), ("cyan", 83, 97),
    ("blue", 98, 130), ("purple", 131, 142), ("magenta", 143, 164),
)


def _class_lut() -> np.ndarray:
    lut = np.zeros(256, dtype=np.uint8)  # 0: no class (hue beyond 179 does not occur)
    for k, (_, lo, hi) in enumerate(HUE_CLASSES, start=1):
        hues = range(lo, hi + 1) if lo <= hi else [*range(lo, 180), *range(0, hi + 1)]
        for h in hues:
            lut[h] = k
    return lut


HUE_CLASS_LUT = _class_lut()
assert all(HUE_CLASS_LUT[h] for h in range(180)), "every hue 0..179 must fall in a class"


@dataclass(frozen=True)
class ShapeRule:
    """What makes a blob of one hue class an object (see the module docstring)."""

    min_saturation: int = 150
    min_value: int = 60
    max_area_frac: float = 0.05
    max_elongation: float = 2.0
    min_solidity: float = 0.85
    surface_gap: float = 0.125
    edge_cut: float = 0.6

    def __post_init__(self) -> None:
        for name in ("min_saturation", "min_value"):
            v = getattr(self, name)
            if not (isinstance(v, int) and 0 <= v <= 255):
                raise ValueError(f"{name} must be an integer in 0..255, got {v!r}")
        if not (math.isfinite(self.max_area_frac) and 0 < self.max_area_frac <= 1):
            raise ValueError(f"max_area_frac must be in (0, 1], got {self.max_area_frac}")
        if not (math.isfinite(self.max_elongation) and self.max_elongation >= 1):
            raise ValueError(f"max_elongation must be >= 1 (1: only discs), got {self.max_elongation}")
        if not (math.isfinite(self.min_solidity) and 0 <= self.min_solidity <= 1):
            raise ValueError(f"min_solidity must be in [0, 1], got {self.min_solidity}")
        if not (math.isfinite(self.edge_cut) and 0 <= self.edge_cut <= 10):
            raise ValueError(f"edge_cut must be in [0, 10] blob widths, got {self.edge_cut}")
        if not (math.isfinite(self.surface_gap) and 0 <= self.surface_gap <= 1):
            raise ValueError(f"surface_gap must be in [0, 1] of the frame's width (0: off), got {self.surface_gap}")


def hue_classes(hsv: np.ndarray, rule: ShapeRule) -> np.ndarray:
    """(H, W) uint8: each saturated, bright enough pixel's hue class (1..8, `HUE_CLASSES` order), else 0."""
    cls = cv2.LUT(hsv[..., 0], HUE_CLASS_LUT)
    vivid = (hsv[..., 1] >= rule.min_saturation) & (hsv[..., 2] >= rule.min_value)
    out: np.ndarray = np.where(vivid, cls, 0).astype(np.uint8)
    return out


def elongation(points_xy: np.ndarray) -> float:
    """Length over width of a blob: the square root of its second moments' eigenvalue ratio (1 for a disc)."""
    if len(points_xy) < 3:
        return 1.0
    cov = np.cov(points_xy.T.astype(np.float64))
    lo, hi = np.linalg.eigvalsh(cov)
    return math.inf if lo <= 1e-12 else math.sqrt(hi / lo)


def solidity(mask: np.ndarray) -> float:
    """A blob's pixels over its convex hull's pixels (1 for a convex blob); `mask` holds that blob alone.

    Both counted in pixels (the hull filled with its rim), so a small disc is not penalised for the half pixel
    by which a polygon through the rim pixels' centres undercuts it."""
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    hull = np.zeros_like(mask)
    cv2.fillConvexPoly(hull, cv2.convexHull(np.vstack(contours)), 1)
    return float(np.count_nonzero(mask)) / max(1, int(np.count_nonzero(hull)))


def why_not(stats_row: np.ndarray, labels: np.ndarray, index: int, shape: tuple[int, int], rule: ShapeRule,
            min_area_px: float) -> str | None:
    """Why blob `index` of a labelling is not an object on its own shape ("small", "large", "edge",
    "elongated", "not solid"), or None."""
    x, y, w, h, area = (int(v) for v in stats_row[:5])
    height, width = shape
    if area < min_area_px:
        return "small"
    if area > rule.max_area_frac * height * width:
        return "large"
    box = labels[y:y + h, x:x + w] == index
    if x == 0 or y == 0 or x + w == width or y + h == height:
        on_edge = (int(box[:, 0].sum()) if x == 0 else 0) + (int(box[:, -1].sum()) if x + w == width else 0) \
            + (int(box[0].sum()) if y == 0 else 0) + (int(box[-1].sum()) if y + h == height else 0)
        if on_edge > rule.edge_cut * math.sqrt(4.0 * area / math.pi):
            return "edge"
    ys, xs = np.nonzero(box)
    if elongation(np.column_stack([xs, ys])) > rule.max_elongation:
        return "elongated"
    if solidity(box.astype(np.uint8)) < rule.min_solidity:
        return "not solid"
    return None


def compact_blobs(mask: np.ndarray, rule: ShapeRule, min_area_px: float) -> list[tuple[int, float, float]]:
    """(area, cx, cy) of each blob of one hue class's cleaned mask that is an object, in no particular order."""
    return [(a, x, y) for a, x, y, why in judge_blobs(mask, rule, min_area_px) if why is None]


def judge_blobs(mask: np.ndarray, rule: ShapeRule, min_area_px: float) -> list[tuple[int, float, float, str | None]]:
    """(area, cx, cy, why not an object or None) of every blob of one hue class's cleaned mask.

    Besides its own shape, a blob must keep its distance from the class's surfaces (its blobs that are not
    objects, specks aside): nearer to one than `surface_gap` of the frame's width, it is taken for a piece of
    that surface cut off by something in front of it ("near a surface"), as a shirt seen past a hand is: the
    gap is the width of what is in front, not a property of the piece, so it is a distance in the frame.
    Measured in robot_sim's two_objects scene after a saccade: convex pieces of red shirt of 15-19 px, 13-28 px
    (at 320 px wide) from the rest of the shirt past the pointing hand, which the shape rule alone takes for
    objects."""
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    verdict = {i: why_not(stats[i], labels, i, mask.shape[:2], rule, min_area_px) for i in range(1, n)}
    surfaces = [i for i, v in verdict.items() if v not in (None, "small")]
    if surfaces and rule.surface_gap > 0 and None in verdict.values():
        away = cv2.distanceTransform(np.where(np.isin(labels, surfaces), 0, 255).astype(np.uint8), cv2.DIST_L2, 5)
        gap = rule.surface_gap * mask.shape[1]
        for i, v in verdict.items():
            if v is None and float(away[labels == i].min()) < gap:
                verdict[i] = "near a surface"
    return [(int(stats[i, cv2.CC_STAT_AREA]), float(centroids[i, 0]), float(centroids[i, 1]), v)
            for i, v in verdict.items()]
