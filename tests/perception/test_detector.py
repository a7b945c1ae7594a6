"""Perception on drawn scenes: a blue disc at a known place gives its angle, centroid and area; by default every
compact saturated blob is an object named by its hue class, and what is long, large, cut off by the frame's
edge, hollow, unsaturated or a piece of a same-hue surface is not."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from deixis_perception import BALL_OBJECTS, HUE_CLASSES, ColourRange, PerceptionParams, detect_objects, image_angle

W, H = 320, 240
BLUE = (25, 45, 210)  # RGB
BACKGROUND = (190, 170, 140)  # a beige table
BALL = PerceptionParams(objects=BALL_OBJECTS)  # told the ball's colour, as the paper's module was


def scene(*discs: tuple[float, float, int, tuple[int, int, int]], noise_seed: int | None = None) -> np.ndarray:
    img = np.full((H, W, 3), BACKGROUND, np.uint8)
    for x, y, r, colour in discs:
        cv2.circle(img, (round(x * 16), round(y * 16)), r * 16, colour, -1, cv2.LINE_AA, 4)
    if noise_seed is not None:
        rng = np.random.default_rng(noise_seed)
        img = np.clip(img + rng.normal(0, 4, img.shape), 0, 255).astype(np.uint8)
    return img


@pytest.mark.parametrize("x, y", [(60.0, 200.0), (160.0, 228.0), (300.5, 140.25), (13.0, 121.0), (250.0, 180.0)])
@pytest.mark.parametrize("told", [False, True])
def test_blue_disc_gives_its_angle(x: float, y: float, told: bool) -> None:
    (obj,) = detect_objects(scene((x, y, 9, BLUE), noise_seed=1), BALL if told else None)
    want = math.atan2((H - 1) / 2 - y, x - (W - 1) / 2)
    assert obj.name == ("ball" if told else "blue")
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
    assert detect_objects(scene(noise_seed=2), BALL) == []
    assert detect_objects(scene((100, 200, 9, (200, 40, 30))), BALL) == []  # a red disc is not the ball


def test_specks_are_ignored_and_largest_first() -> None:
    img = scene((200, 200, 12, BLUE), (80, 190, 6, BLUE))
    img[220:222, 30:32] = BLUE  # a 2x2 speck: removed by the opening
    p = PerceptionParams(max_blobs=3)
    objs = detect_objects(img, p)
    assert [o.name for o in objs] == ["blue", "blue"]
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
    assert PerceptionParams(objects=()).by_hue and not BALL.by_hue
    for bad in ({"min_saturation": 256}, {"max_elongation": 0.5}, {"min_solidity": 1.5}, {"surface_gap": -1.0},
                {"max_area_frac": 0.0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            PerceptionParams(**bad)  # type: ignore[arg-type]


# --- by hue class, nothing named -----------------------------------------------------------------------------
HUES = {"red": (210, 30, 40), "orange": (230, 120, 20), "yellow": (220, 200, 30), "green": (40, 180, 50),
        "cyan": (30, 190, 200), "blue": BLUE, "purple": (120, 40, 200), "magenta": (200, 40, 170)}


def test_every_hue_class_is_named() -> None:
    assert [n for n, _, _ in HUE_CLASSES] == list(HUES)
    for name, rgb in HUES.items():
        (obj,) = detect_objects(scene((100, 190, 10, rgb), noise_seed=3))
        assert obj.name == name and math.dist(obj.px, (100, 190)) < 0.5, name


def test_several_objects_by_hue_and_a_square() -> None:
    img = scene((60, 200, 10, HUES["red"]), (160, 190, 9, BLUE), (250, 200, 8, HUES["green"]), noise_seed=4)
    cv2.rectangle(img, (200, 60), (220, 80), HUES["yellow"], -1)  # a box is an object too
    found = {o.name: o for o in detect_objects(img)}
    assert set(found) == {"red", "blue", "green", "yellow"}
    assert math.dist(found["yellow"].px, (210, 70)) < 0.5


def test_what_is_not_an_object_by_hue() -> None:
    skin = scene((100, 190, 12, (222, 173, 143)), noise_seed=5)  # skin: too little saturation
    assert detect_objects(skin) == []
    bar = scene(noise_seed=5)
    cv2.line(bar, (60, 200), (140, 150), HUES["red"], 12)  # a sleeve: long
    assert detect_objects(bar) == []
    edge = scene((4, 150, 12, BLUE), (160, 236, 12, BLUE), noise_seed=5)  # cut off by the frame's edge
    assert detect_objects(edge) == []
    (touching,) = detect_objects(scene((160, 229, 10, BLUE), noise_seed=5))  # only touches the edge: whole enough
    assert touching.name == "blue" and abs(touching.px[0] - 160) < 0.5
    big = scene(noise_seed=5)
    cv2.rectangle(big, (80, 80), (200, 180), HUES["red"], -1)  # a shirt: a surface, 16 % of the frame
    assert detect_objects(big) == []
    ring = scene(noise_seed=5)
    cv2.circle(ring, (160, 180), 30, HUES["green"], 8)  # hollow: fills little of its hull
    el = scene(noise_seed=5)
    cv2.rectangle(el, (100, 150), (150, 160), BLUE, -1)
    cv2.rectangle(el, (100, 150), (110, 200), BLUE, -1)  # an L of sleeve: not solid
    assert detect_objects(ring) == [] and detect_objects(el) == []


def test_a_piece_of_a_surface_is_not_an_object() -> None:
    """A shirt seen past a hand: the piece is a fine blob by its shape, but it lies near a larger blob of its
    own hue that is no object, so it is that surface's; the same blob far from it, or of another hue, is one."""
    img = scene(noise_seed=6)
    cv2.rectangle(img, (150, 0), (319, 60), HUES["red"], -1)  # the shirt, running out of the frame
    cv2.rectangle(img, (110, 40), (124, 54), HUES["red"], -1)  # a piece of it, 26 px away past a hand
    assert detect_objects(img) == []
    assert detect_objects(img, PerceptionParams(surface_gap=0.0))[0].name == "red"
    cv2.rectangle(img, (110, 40), (124, 54), HUES["green"], -1)
    (green,) = detect_objects(img)
    assert green.name == "green"
    cv2.rectangle(img, (110, 40), (124, 54), BACKGROUND, -1)
    cv2.rectangle(img, (40, 150), (54, 164), HUES["red"], -1)  # far from the shirt: an object
    (red,) = detect_objects(img)
    assert red.name == "red" and math.dist(red.px, (47, 157)) < 0.5


def test_bad_input_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="uint8"):
        detect_objects(np.zeros((H, W), np.uint8))
