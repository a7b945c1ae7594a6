"""Properties over many drawn inputs: ranges and sums of the edge code; any shift within R is found exactly."""

from __future__ import annotations

import cv2
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from deixis_features import FeatureParams, displacements, edge_features, flow_features, grey_crop

P = FeatureParams()
H, W = 240, 320


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), blur=st.floats(0.0, 3.0))
def test_edge_code_ranges(seed: int, blur: float) -> None:
    rng = np.random.default_rng(seed)
    img = (rng.random((H, W, 3)) * 255).astype(np.uint8)
    if blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    f = edge_features(img, P).reshape(49, 4)
    assert f.min() >= 0 and f.max() <= 1 and (f.sum(axis=1) <= 1 + 1e-6).all()
    np.testing.assert_array_equal(edge_features(img, P), edge_features(img.copy(), P))  # deterministic


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), dx=st.integers(-12, 12), dy=st.integers(-12, 12))
def test_any_shift_within_the_radius_is_found(seed: int, dx: int, dy: int) -> None:
    rng = np.random.default_rng(seed)
    big = cv2.GaussianBlur((rng.random((H + 30, W + 30)) * 255).astype(np.uint8), (0, 0), 1.3)
    a = np.repeat(big[15:15 + H, 15:15 + W, None], 3, axis=2)
    b = np.repeat(big[15 - dy:15 - dy + H, 15 - dx:15 - dx + W, None], 3, axis=2)  # content moved by (dx, dy)
    d = displacements(grey_crop(a, P), grey_crop(b, P), P)
    np.testing.assert_allclose(d, np.broadcast_to([dx, -dy], (49, 2)), atol=0.25)
    f = flow_features(a, b, P)
    assert f.min() >= 0 and f.max() <= np.sqrt(2) + 1e-6
