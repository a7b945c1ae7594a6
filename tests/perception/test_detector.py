"""Perception on drawn scenes: a blue disc at a known place gives its angle, centroid and area."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from deixis_perception import ColourRange, PerceptionParams, detect_objects, image_angle

W, H = 320, 240
BLUE = (25, 45, 210)  # RGB
BACKGROUND = (190, 170, 140)  # a beige table


def scene(*discs: tuple[float, float, int, tuple[int, int, int]], noise_seed: int | None = None) -> np.ndarray:
    img = np.full((H, W, 3), BACKGROUND, np.uint8)
    for x, y, r, colour in discs:
        cv2.circle(img, (round(x * 16), round(y * 16)), r * 16, colour, -1, cv2.LINE_AA, 4)
    if noise_seed is not None:
        rng = np.random.default_rng(noise_seed)
        img = np.clip(img + rng.normal(0, 4, img.shape), 0, 255).astype(np.uint8)
    return img


@pytest.mark.parametrize("x, y", [(60.0, 200.0), (160.0, 230.0), (300.5, 140.25), (10.0, 121.0), (250.0, 180.0)])
def test_blue_disc_gives_its_angle(x: float, y: float) -> None:
    (obj,) = detect_objects(scene((x, y, 9, BLUE), noise_seed=1))
    want = math.atan2((H - 1) / 2 - y, x - (W - 1) / 2)
    assert obj.name == "ball"
    assert -math.pi < obj.angle_rad < 0 and not obj.above_midline
    assert abs(obj.angle_rad - want) < 0.01
    assert math.dist(obj.px, (x, y)) < 0.5
    assert obj.distance_px == pytest.approx(math.hypot(obj.px[0] - (W - 1) / 2, obj.px[1] - (H - 1) / 2))
    assert abs(obj.distance_px - math.hypot(x - (W - 1) / 2, y - (H - 1) / 2)) < 0.5
    assert abs(obj.area_px - math.pi * 9.5**2) < 0.1 * math.pi * 9.5**2  # anti-aliased rim: r + 0.5


def test_straight_down_is_minus_half_pi() -> None:
    (obj,) = detect_objects(scene(((W - 1) / 2, 200, 8, BLUE)))
    assert abs(obj.angle_rad + math.pi / 2) < 0.005
    assert abs(obj.distance_px - (200 - (H - 1) / 2)) < 0.3


def test_above_midline_is_flagged_not_folded() -> None:
    (obj,) = detect_objects(scene((100, 40, 8, BLUE)))
    assert obj.above_midline
    assert abs(obj.angle_rad - math.atan2((H - 1) / 2 - 40, 100 - (W - 1) / 2)) < 0.01
    assert 0 < obj.angle_rad < math.pi


def test_nothing_seen_is_an_empty_list() -> None:
    assert detect_objects(scene(noise_seed=2)) == []
    assert detect_objects(scene((100, 200, 9, (200, 40, 30)))) == []  # a red disc is not the ball


def test_specks_are_ignored_and_largest_first() -> None:
    img = scene((200, 200, 12, BLUE), (80, 190, 6, BLUE))
    img[220:222, 30:32] = BLUE  # a 2x2 speck: removed by the opening
    p = PerceptionParams(max_blobs=3)
    objs = detect_objects(img, p)
    assert [round(o.px[0]) for o in objs] == [200, 80]
    assert objs[0].area_px > objs[1].area_px
    (only,) = detect_objects(img)
    assert round(only.px[0]) == 200


def test_several_named_objects_and_wrapping_hue() -> None:
    p = PerceptionParams(objects=("ball:h100-130:s120-255:v40-255", "cup:h170-8:s120-255:v60-255"))
    img = scene((70, 200, 9, BLUE), (250, 190, 10, (210, 30, 40)))
    found = {o.name: o for o in detect_objects(img, p)}
    assert set(found) == {"ball", "cup"}
    assert found["cup"].angle_rad > -math.pi / 2 > found["ball"].angle_rad  # cup right of centre, ball left


def test_image_angle_convention() -> None:
    assert image_angle(319, 119.5, W, H) == (0.0, True)
    a, above = image_angle(159.5, 239, W, H)
    assert a == pytest.approx(-math.pi / 2) and not above


def test_colour_range_parsing() -> None:
    r = ColourRange.parse("ball:h100-130:s120-255:v40-255")
    assert (r.name, r.h, r.s, r.v) == ("ball", (100, 130), (120, 255), (40, 255))
    assert ColourRange.parse("thing:h10-20").v == (0, 255)
    for bad in ("ball", "ball:x1-2", "ball:h1", "ball:h1-300", "ball:s200-100", "ball:h1-2:h3-4", "a b:h1-2"):
        with pytest.raises(ValueError):
            ColourRange.parse(bad)
    with pytest.raises(ValueError, match="at least one"):
        PerceptionParams(objects=())


def test_bad_input_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="uint8"):
        detect_objects(np.zeros((H, W), np.uint8))
