"""The live bench's places phase and its per-model runs: what it asks robot_sim for, without running it."""

from __future__ import annotations

import math

from deixis_lab.benches.live import PLACES_PX, parse, place_of


def test_the_places_cover_the_lower_image_and_include_below_the_gaze_and_the_edges():
    assert len(PLACES_PX) >= 12
    places = [place_of(r, d) for r, d in PLACES_PX]
    assert all(-math.pi < a < 0 for a, _ in places)  # robot_sim's table: the image's lower half
    assert (0.0, 80.0) in PLACES_PX  # straight below the gaze, where the paper model's fovea is a direction
    edges = [(r, d) for r, d in PLACES_PX if 159.5 - abs(r) <= 30.0 or 119.5 - d <= 30.0]
    assert len(edges) >= 3  # 30 px from the left, right and bottom edges of a 320 x 240 image
    angle, distance = place_of(0.0, 80.0)
    assert angle == -math.pi / 2 and distance == 80.0


def test_models_and_places_are_options():
    a = parse(["--models", "paper,retina", "--phases", "scenario,places", "--place-seconds", "5"])
    assert a.models == "paper,retina" and a.phases == "scenario,places" and a.place_seconds == 5.0
    assert "places" not in parse([]).phases.split(",")  # the default phases are as they were
