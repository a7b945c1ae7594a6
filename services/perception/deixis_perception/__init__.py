"""deixis_perception: the objects' angles by colour (the paper's Perception Module).

- `PerceptionParams`: by default no colours named: every compact blob of saturated colour is an object, named
  by its hue class (hues.py); or named colour ranges (`name:hLO-HI:sLO-HI:vLO-HI`, OpenCV HSV); clean-up,
  minimum area.
- `detect_objects(rgb, params) -> list[deixis_proto.DetectedObject]`: per object its angle around the image
  centre with y up (]-pi, 0[ below the midline; on or above it the true angle with `above_midline=True`), its
  centroid in pixels (x right, y down), its area, and its distance from the image centre (`distance_px`, in
  the frame's pixels).
"""

from .colour import ColourRange, parse_ranges
from .detector import (
    BALL_OBJECTS,
    DEFAULT_OBJECTS,
    PerceptionParams,
    centre_distance,
    detect_objects,
    image_angle,
    object_mask,
)
from .hues import HUE_CLASSES, ShapeRule

__all__ = [
    "BALL_OBJECTS", "DEFAULT_OBJECTS", "HUE_CLASSES", "ColourRange", "PerceptionParams", "ShapeRule",
    "centre_distance", "detect_objects", "image_angle", "object_mask", "parse_ranges",
]
