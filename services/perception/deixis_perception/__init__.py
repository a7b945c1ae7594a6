"""deixis_perception: the object's angle by colour (the paper's Perception Module).

- `PerceptionParams`: named colour ranges (`name:hLO-HI:sLO-HI:vLO-HI`, OpenCV HSV), clean-up, minimum area.
- `detect_objects(rgb, params) -> list[deixis_proto.DetectedObject]`: per object its angle around the image
  centre with y up (]-pi, 0[ below the midline; on or above it the true angle with `above_midline=True`), its
  centroid in pixels (x right, y down), its area, and its distance from the image centre (`distance_px`, in
  the frame's pixels).
"""

from .colour import ColourRange, parse_ranges
from .detector import DEFAULT_OBJECTS, PerceptionParams, centre_distance, detect_objects, image_angle, object_mask

__all__ = [
    "DEFAULT_OBJECTS", "ColourRange", "PerceptionParams", "centre_distance", "detect_objects", "image_angle",
    "object_mask", "parse_ranges",
]
