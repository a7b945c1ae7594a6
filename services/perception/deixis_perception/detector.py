"""The Perception Module: find the objects in view by colour and turn each one's place in the image into an angle.

Why this geometry (reference/seed-paper.md, Perception Module; proto/messages.py conventions): every field of
the model lives on angles of a semicircle centred on the image's mid horizontal line, with y UP, so an object on
the table, below the midline, has an angle in ]-pi, 0[. The angle is atan2(y_up, x) of the blob's centroid
around the image centre ((W - 1) / 2, (H - 1) / 2) in pixel-index coordinates. An object on or above the
midline keeps its true angle in [0, pi] and is flagged `above_midline=True`: folding it into the lower half
would place it where it is not; the consumer decides what to do with it.

Two ways to say what an object is:
- by default (`objects` empty) nothing is announced: every compact blob of saturated colour in view is an object,
  named by its hue class (red, green, blue, ...; hues.py has the colour and the shape rule), as a real camera's
  scene would need;
- `objects` given (`name:hLO-HI:sLO-HI:vLO-HI`, for scenes with distractors): only those colour ranges, and any
  blob of them, whatever its shape, as the paper's Perception Module did.
Either way per name: RGB -> HSV, the name's pixels, a morphological opening (drops specks of sensor noise) and
closing (fills highlights on a shaded ball), then connected components; the `max_blobs` largest blobs of at
least `min_area_px` pixels (and, by hue class, passing the shape rule) are reported, largest first, each with
its centroid, area and distance from the image centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from deixis_proto import DetectedObject

from .colour import ColourRange, parse_ranges
from .hues import HUE_CLASSES, ShapeRule, compact_blobs, hue_classes

DEFAULT_OBJECTS: tuple[str, ...] = ()  # none named: every compact blob of saturated colour, by hue class
BALL_OBJECTS = ("ball:h100-130:s120-255:v40-255",)  # robot_sim's blue ball alone, as the paper's module looked


@dataclass(frozen=True)
class PerceptionParams:
    """What to look for and how hard to clean the mask; `objects` empty: by hue class, with the shape rule."""

    objects: tuple[str, ...] = DEFAULT_OBJECTS
    open_px: int = 3
    close_px: int = 5
    min_area_px: float = 12.0
    max_blobs: int = 1
    min_saturation: int = ShapeRule.min_saturation
    min_value: int = ShapeRule.min_value
    max_area_frac: float = ShapeRule.max_area_frac
    max_elongation: float = ShapeRule.max_elongation
    min_solidity: float = ShapeRule.min_solidity
    surface_gap: float = ShapeRule.surface_gap
    edge_cut: float = ShapeRule.edge_cut
    ranges: dict[str, list[ColourRange]] = field(init=False, repr=False, compare=False)
    shape: ShapeRule = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "ranges", parse_ranges(self.objects))
        object.__setattr__(self, "shape", ShapeRule(self.min_saturation, self.min_value, self.max_area_frac,
                                                    self.max_elongation, self.min_solidity, self.surface_gap,
                                                    self.edge_cut))
        for name in ("open_px", "close_px"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0 (0: no clean-up), got {getattr(self, name)}")
        if not (math.isfinite(self.min_area_px) and self.min_area_px >= 1):
            raise ValueError(f"min_area_px must be >= 1, got {self.min_area_px}")
        if self.max_blobs < 1:
            raise ValueError(f"max_blobs must be >= 1, got {self.max_blobs}")

    @property
    def by_hue(self) -> bool:
        """No colours named: every compact saturated blob is an object, named by its hue class."""
        return not self.objects

    @property
    def names(self) -> tuple[str, ...]:
        """The names objects can carry: the configured ones, or the hue classes."""
        return tuple(n for n, _, _ in HUE_CLASSES) if self.by_hue else tuple(self.ranges)


def image_angle(x_px: float, y_px: float, width: int, height: int) -> tuple[float, bool]:
    """(angle in radians, y up, around the image centre; whether the point is on or above the midline)."""
    dx = x_px - (width - 1) / 2.0
    dy_up = (height - 1) / 2.0 - y_px
    return math.atan2(dy_up, dx), dy_up >= 0.0


def centre_distance(x_px: float, y_px: float, width: int, height: int) -> float:
    """Distance in pixels of the frame from the image centre ((W - 1) / 2, (H - 1) / 2): with the angle it places
    the object in the image, so motor control can aim at the object itself, not at a fixed-radius semicircle."""
    return math.hypot(x_px - (width - 1) / 2.0, y_px - (height - 1) / 2.0)


def object_mask(rgb: np.ndarray, ranges: list[ColourRange], p: PerceptionParams) -> np.ndarray:
    """The cleaned uint8 mask (0 / 255) of the pixels matching any of `ranges`."""
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    return clean(_union(hsv, ranges), p)


def detect_objects(rgb: np.ndarray, p: PerceptionParams | None = None) -> list[DetectedObject]:
    """Every object found in an (H, W, 3) uint8 RGB frame (by hue class, or the configured colours); an empty
    list when none is seen. Several blobs of one name (max_blobs > 1) all carry that name."""
    p = p or PerceptionParams()
    if not isinstance(rgb, np.ndarray) or rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        shape = getattr(rgb, "shape", None)
        raise ValueError(f"rgb must be an (H, W, 3) uint8 array, got {type(rgb).__name__} {shape}")
    height, width = rgb.shape[:2]
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    found: list[DetectedObject] = []
    if p.by_hue:
        classes = hue_classes(hsv, p.shape)
        masks = ((name, (classes == k).astype(np.uint8) * 255) for k, (name, _, _) in enumerate(HUE_CLASSES, 1))
    else:
        masks = ((name, _union(hsv, ranges)) for name, ranges in p.ranges.items())
    for name, raw in masks:
        if p.by_hue and not raw.any():
            continue
        mask = clean(raw, p)
        if p.by_hue:
            blobs = compact_blobs(mask, p.shape, p.min_area_px)
        else:
            n, _, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
            blobs = [(int(stats[i, cv2.CC_STAT_AREA]), float(centroids[i, 0]), float(centroids[i, 1]))
                     for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= p.min_area_px]
        for area, cx, cy in sorted(blobs, reverse=True)[:p.max_blobs]:
            angle, above = image_angle(cx, cy, width, height)
            found.append(DetectedObject(name=name, angle_rad=angle, px=(cx, cy), area_px=float(area),
                                        above_midline=above, distance_px=centre_distance(cx, cy, width, height)))
    return found


def clean(mask: np.ndarray, p: PerceptionParams) -> np.ndarray:
    if p.open_px > 1:
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, _disc(p.open_px))
    if p.close_px > 1:
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, _disc(p.close_px))
    return mask


def _union(hsv: np.ndarray, ranges: list[ColourRange]) -> np.ndarray:
    mask = ranges[0].mask(hsv)
    for r in ranges[1:]:
        mask |= r.mask(hsv)
    return mask


def _disc(size: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
