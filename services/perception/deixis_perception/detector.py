"""The Perception Module: find each named object by colour and turn its place in the image into an angle.

Why this geometry (reference/seed-paper.md, Perception Module; proto/messages.py conventions): every field of
the model lives on angles of a semicircle centred on the image's mid horizontal line, with y UP, so an object on
the table, below the midline, has an angle in ]-pi, 0[. The angle is atan2(y_up, x) of the blob's centroid
around the image centre ((W - 1) / 2, (H - 1) / 2) in pixel-index coordinates. An object on or above the
midline keeps its true angle in [0, pi] and is flagged `above_midline=True`: folding it into the lower half
would place it where it is not; the consumer decides what to do with it.

Pipeline per named object: RGB -> HSV, inRange over its colour ranges, a morphological opening (drops specks of
sensor noise) and closing (fills highlights on a shaded ball), then connected components; the `max_blobs`
largest blobs of at least `min_area_px` pixels are reported, largest first, each with its centroid, area and
distance from the image centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from deixis_proto import DetectedObject

from .colour import ColourRange, parse_ranges

DEFAULT_OBJECTS = ("ball:h100-130:s120-255:v40-255",)


@dataclass(frozen=True)
class PerceptionParams:
    """What to look for and how hard to clean the mask."""

    objects: tuple[str, ...] = DEFAULT_OBJECTS
    open_px: int = 3
    close_px: int = 5
    min_area_px: float = 12.0
    max_blobs: int = 1
    ranges: dict[str, list[ColourRange]] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.objects:
            raise ValueError("objects must name at least one colour range")
        object.__setattr__(self, "ranges", parse_ranges(self.objects))
        for name in ("open_px", "close_px"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0 (0: no clean-up), got {getattr(self, name)}")
        if not (math.isfinite(self.min_area_px) and self.min_area_px >= 1):
            raise ValueError(f"min_area_px must be >= 1, got {self.min_area_px}")
        if self.max_blobs < 1:
            raise ValueError(f"max_blobs must be >= 1, got {self.max_blobs}")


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
    """Every configured object found in an (H, W, 3) uint8 RGB frame; an empty list when none is seen."""
    p = p or PerceptionParams()
    if not isinstance(rgb, np.ndarray) or rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        shape = getattr(rgb, "shape", None)
        raise ValueError(f"rgb must be an (H, W, 3) uint8 array, got {type(rgb).__name__} {shape}")
    height, width = rgb.shape[:2]
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    found: list[DetectedObject] = []
    for name, ranges in p.ranges.items():
        mask = clean(_union(hsv, ranges), p)
        n, _, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
        blobs = [(int(stats[i, cv2.CC_STAT_AREA]), i) for i in range(1, n)
                 if stats[i, cv2.CC_STAT_AREA] >= p.min_area_px]
        for area, i in sorted(blobs, reverse=True)[:p.max_blobs]:
            cx, cy = float(centroids[i, 0]), float(centroids[i, 1])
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
