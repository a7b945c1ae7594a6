"""deixis_features: the fovea's 196 edge and 392 optic-flow features (reference/gesture-frontend.md §2).

The one code path for features, used live by the features service and offline by the gesture_nets dataset
builder:

- `FeatureParams`: fovea (168 px), receptive field (24 px), blur, edge threshold, search radius, gates.
- `edge_features(rgb, params) -> (196,) float32 in [0, 1]`, RF-major: index (r * 7 + c) * 4 + o, orientations
  0, 45, 90, 135 deg measured with y up.
- `flow_features(prev_rgb, rgb, params) -> (392,) float32`, RF-major: index (r * 7 + c) * 8 + k, direction k the
  unit vector (cos k*pi/4, sin k*pi/4) with y UP (image rows grow downward, flipped), value max(0, d . u_k) / R.
- `FlowTracker(params).update(rgb, seq) -> (392,) | None`: None on the first frame and after a gap in `seq`.

Frames are (H, W, 3) uint8 RGB arrays, the fovea is their central fovea_px square.
"""

from .edges import edge_features
from .flow import UNIT_VECTORS, FlowTracker, displacements, flow_features, grey_crop, project
from .params import DIRECTIONS, ORIENTATIONS_DEG, FeatureParams, fovea_origin

__all__ = [
    "DIRECTIONS", "ORIENTATIONS_DEG", "UNIT_VECTORS", "FeatureParams", "FlowTracker", "displacements",
    "edge_features", "flow_features", "fovea_origin", "grey_crop", "project",
]
