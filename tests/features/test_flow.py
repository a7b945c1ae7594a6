"""Flow features on drawn textures: a patch shifted by (dx, dy) gives that direction and size; still is zero."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from deixis_features import UNIT_VECTORS, FeatureParams, FlowTracker, displacements, flow_features, grey_crop

W, H = 320, 240
P = FeatureParams()
TOP, LEFT = (H - 168) // 2, (W - 168) // 2


def texture(seed: int, h: int, w: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    g = cv2.GaussianBlur((rng.random((h, w)) * 255).astype(np.uint8), (0, 0), 1.2)
    return np.repeat(g[:, :, None], 3, axis=2)


def patch_frame(x: float, y: float, seed: int = 7, size: int = 96) -> np.ndarray:
    """Flat grey frame with a textured square whose top-left corner sits at (x, y) px (sub-pixel allowed)."""
    tex = texture(seed, size, size)
    frame = np.full((H, W, 3), 128, np.uint8)
    shifted = cv2.warpAffine(tex, np.float32([[1, 0, x], [0, 1, y]]), (W, H),
                             flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=(128,) * 3)
    inside = cv2.warpAffine(np.full((size, size), 255, np.uint8), np.float32([[1, 0, x], [0, 1, y]]), (W, H))
    frame[inside == 255] = shifted[inside == 255]
    return frame


def interior_rfs(x: float, y: float, size: int = 96, margin: int = 9) -> list[int]:
    """RF indices whose 24x24 block lies inside the patch (with `margin` px to spare) in both frames."""
    out = []
    for r in range(7):
        for c in range(7):
            bx, by = LEFT + c * 24, TOP + r * 24
            if bx >= x + margin and by >= y + margin and bx + 24 <= x + size - margin and by + 24 <= y + size - margin:
                out.append(r * 7 + c)
    return out


SHIFTS = [(3, 0), (0, 3), (-4, 0), (0, -5), (2, 2), (-3, 3), (5, -2), (-6, -6), (10, -3), (-11, 0)]


@pytest.mark.parametrize("dx, dy_down", SHIFTS)
def test_shift_gives_direction_and_size(dx: int, dy_down: int) -> None:
    x0, y0 = 110.0, 70.0
    a, b = patch_frame(x0, y0), patch_frame(x0 + dx, y0 + dy_down)
    f = flow_features(a, b, P).reshape(49, 8)
    d = displacements(grey_crop(a, P), grey_crop(b, P), P)
    rfs = interior_rfs(x0, y0)
    assert len(rfs) >= 4
    want = np.array([dx, -dy_down], float)  # y up
    np.testing.assert_allclose(d[rfs], np.broadcast_to(want, (len(rfs), 2)), atol=0.3)
    want_k = round(math.atan2(want[1], want[0]) / (math.pi / 4)) % 8
    for i in rfs:
        assert int(np.argmax(f[i])) == want_k
        np.testing.assert_allclose(f[i], np.maximum(UNIT_VECTORS @ want, 0) / P.search_radius_px, atol=0.05)
        # the code is linear and lossless: d = (R / 2) * sum_k f_k u_k, since the 8 rectified projections sum to 2d
        np.testing.assert_allclose(P.search_radius_px / 2 * f[i] @ UNIT_VECTORS, d[i], atol=1e-5)


def test_moving_down_the_image_is_direction_six() -> None:
    f = flow_features(patch_frame(110, 70), patch_frame(110, 74), P).reshape(49, 8)
    rf = interior_rfs(110, 70)[0]
    assert int(np.argmax(f[rf])) == 6  # (cos 270, sin 270) = (0, -1): down, with y up
    assert f[rf, 2] == 0.0


def test_subpixel_size() -> None:
    a, b = patch_frame(110.0, 70.0), patch_frame(112.5, 71.25)
    d = displacements(grey_crop(a, P), grey_crop(b, P), P)
    rfs = interior_rfs(110, 70)
    np.testing.assert_allclose(np.median(d[rfs], axis=0), [2.5, -1.25], atol=0.25)


def test_background_and_stillness_give_zero() -> None:
    a = patch_frame(110, 70)
    assert not flow_features(a, a, P).any()
    moved = flow_features(a, patch_frame(113, 70), P).reshape(49, 8)
    flat = [r * 7 + c for r in range(7) for c in range(7) if LEFT + c * 24 + 24 < 110 - 8 or TOP + r * 24 + 24 < 70 - 8]
    assert flat and not moved[flat].any()  # textureless blocks: no aperture noise


def test_lighting_change_is_not_motion() -> None:
    a = texture(11, H, W)
    dimmer = (a.astype(np.float32) * 0.7 + 20).astype(np.uint8)
    assert flow_features(a, dimmer, P).max() < 0.05


def test_whole_textured_frame_shift() -> None:
    big = texture(5, H + 40, W + 40)
    a, b = big[20:20 + H, 20:20 + W], big[18:18 + H, 23:23 + W]
    # b's pixel (r, c) is big[r + 18, c + 23]: the content moved 3 px left and 2 px down.
    d = displacements(grey_crop(np.ascontiguousarray(a), P), grey_crop(np.ascontiguousarray(b), P), P)
    np.testing.assert_allclose(d, np.broadcast_to([-3.0, -2.0], (49, 2)), atol=0.2)


def test_tracker_says_no_flow_first_and_after_gap() -> None:
    frames = [patch_frame(100 + 2 * i, 70) for i in range(5)]
    tr = FlowTracker(P)
    assert tr.update(frames[0], 10) is None
    f = tr.update(frames[1], 11)
    assert f is not None and f.shape == (392,) and f.dtype == np.float32
    assert f.reshape(49, 8)[:, 0].max() > 0.8 * 2 / P.search_radius_px  # 2 px rightward
    assert tr.update(frames[3], 13) is None  # seq 12 missing: a gap
    assert tr.update(frames[4], 14) is not None
    assert tr.update(frames[4], 14) is None  # a repeated seq is not the next frame
    assert tr.update(cv2.resize(frames[4], (400, 300)), 15) is None  # size changed
    tr.reset()
    assert tr.update(frames[0], 16) is None


def test_tracker_matches_the_pure_function() -> None:
    a, b = patch_frame(100, 60), patch_frame(104, 57)
    tr = FlowTracker(P)
    tr.update(a, 0)
    np.testing.assert_array_equal(tr.update(b, 1), flow_features(a, b, P))


def test_bad_input_is_a_clear_error() -> None:
    a = patch_frame(100, 60)
    with pytest.raises(ValueError, match="same shape"):
        flow_features(a, a[:200], P)
    with pytest.raises(ValueError, match="seq"):
        FlowTracker(P).update(a, -1)
    with pytest.raises(ValueError, match="uint8"):
        FlowTracker(P).update(a.astype(np.float64), 0)
    with pytest.raises(ValueError, match="grey crop"):
        displacements(grey_crop(a, P), grey_crop(a, FeatureParams(search_radius_px=4)), P)


def test_small_frame_edges_are_padded() -> None:
    tex = texture(2, 168, 168)
    shifted = np.ascontiguousarray(np.roll(tex, 2, axis=1))
    f = flow_features(tex, shifted, P).reshape(49, 8)
    assert int(np.argmax(f[24])) == 0
