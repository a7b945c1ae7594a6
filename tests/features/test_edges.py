"""Edge features on drawn bars: the right orientation channel lights in the right receptive field, only there."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from deixis_features import FeatureParams, edge_features, fovea_origin

W, H = 320, 240
P = FeatureParams()


def bar_frame(angle_deg: float, rf: tuple[int, int], length_px: float = 18.0, thick: int = 3) -> np.ndarray:
    """Black frame with a white bar at `angle_deg` (y up: 45 rises to the right) centred in receptive field rf."""
    img = np.zeros((H, W, 3), np.uint8)
    top, left = fovea_origin(H, W, P)
    cy = top + rf[0] * P.rf_px + P.rf_px / 2
    cx = left + rf[1] * P.rf_px + P.rf_px / 2
    a = math.radians(angle_deg)
    dx, dy_down = math.cos(a) * length_px / 2, -math.sin(a) * length_px / 2
    shift = 4  # sub-pixel end points for cv2.line
    p0 = (round((cx - dx) * 2**shift), round((cy - dy_down) * 2**shift))
    p1 = (round((cx + dx) * 2**shift), round((cy + dy_down) * 2**shift))
    cv2.line(img, p0, p1, (255, 255, 255), thick, cv2.LINE_AA, shift)
    return img


def per_rf(f: np.ndarray) -> np.ndarray:
    return f.reshape(7, 7, 4)


@pytest.mark.parametrize("channel, angle", [(0, 0.0), (1, 45.0), (2, 90.0), (3, 135.0)])
@pytest.mark.parametrize("rf", [(3, 3), (1, 5), (6, 0)])
def test_bar_lights_its_orientation_in_its_field(channel: int, angle: float, rf: tuple[int, int]) -> None:
    f = per_rf(edge_features(bar_frame(angle, rf), P))
    here = f[rf]
    assert int(np.argmax(here)) == channel, here
    assert here[channel] > 0.03  # two sides of an 18 px bar: ~36 edge pixels of 576
    assert here[channel] > 4 * np.delete(here, channel).max()
    far = np.ones((7, 7), bool)
    far[max(rf[0] - 1, 0):rf[0] + 2, max(rf[1] - 1, 0):rf[1] + 2] = False
    assert f[far].max() == 0.0


def test_in_between_orientation_splits_softly() -> None:
    here = per_rf(edge_features(bar_frame(22.5, (3, 3), length_px=20), P))[3, 3]
    assert here[0] > 0.01 and here[1] > 0.01
    assert 0.6 < here[0] / here[1] < 1.6
    assert here[2] + here[3] < 0.25 * (here[0] + here[1])


def test_range_shape_and_blank() -> None:
    rng = np.random.default_rng(3)
    noisy = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    f = edge_features(noisy, P)
    assert f.shape == (196,) and f.dtype == np.float32
    assert f.min() >= 0.0 and f.max() <= 1.0
    assert per_rf(f).sum(axis=2).max() <= 1.0 + 1e-6
    assert not edge_features(np.full((H, W, 3), 90, np.uint8), P).any()


def test_only_the_fovea_counts() -> None:
    img = np.zeros((H, W, 3), np.uint8)
    cv2.rectangle(img, (5, 5), (60, 230), (255, 255, 255), -1)  # left of the fovea (x < 76)
    assert not edge_features(img, P).any()


def test_without_nms_counts_thicker_edges() -> None:
    img = bar_frame(90.0, (3, 3))
    thin = edge_features(img, P)
    thick = edge_features(img, FeatureParams(edge_nms=False))
    assert thick.sum() > thin.sum() > 0


def test_bad_input_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        edge_features(np.zeros((H, W), np.uint8), P)
    with pytest.raises(ValueError, match="uint8"):
        edge_features(np.zeros((H, W, 3), np.float32), P)
    with pytest.raises(ValueError, match="smaller than the 168 px fovea"):
        edge_features(np.zeros((100, 100, 3), np.uint8), P)


def test_params_are_checked() -> None:
    with pytest.raises(ValueError, match="7x7"):
        FeatureParams(fovea_px=192)
    with pytest.raises(ValueError, match="whole receptive fields"):
        FeatureParams(fovea_px=170)
    with pytest.raises(ValueError, match="search_radius_px"):
        FeatureParams(search_radius_px=0)
    assert FeatureParams(fovea_px=112, rf_px=16).grid == 7
    assert FeatureParams.from_mapping({"search_radius_px": 5, "other": 1}).search_radius_px == 5


def test_smaller_fovea_same_layout() -> None:
    p = FeatureParams(fovea_px=112, rf_px=16)
    f = edge_features(bar_frame(0.0, (3, 3)), p)
    assert f.shape == (196,)
    assert f.reshape(7, 7, 4).sum(axis=(0, 1)).argmax() == 0
