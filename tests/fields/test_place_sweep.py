"""The place sweep's geometry (`deixis fields sweep --grid-px`): where the places are and what each model reads.

Why: the places picture (the paper model's blind column below the gaze, the retina model's fovea) is only
as good as the mapping of an image place into each model's space: the paper's image angle on its half-plane,
the retina's degrees of visual angle.
"""

from __future__ import annotations

import math

from deixis_fields.retina import image_to_degrees
from deixis_fields.spec import ModelSpec
from deixis_lab.fields.place_sweep import _position, image_places


def test_the_places_cover_the_image_with_the_centre_column_and_no_place_on_the_midline():
    places = image_places(40)
    xs, ys = {p[0] for p in places}, {p[1] for p in places}
    assert 0.0 in xs and min(xs) == -max(xs) and max(xs) <= 150
    assert 0.0 not in ys and min(ys) == -max(ys) and max(ys) <= 110
    assert len(places) == len(xs) * len(ys)


def test_each_model_reads_a_place_in_its_own_space():
    paper, retina = ModelSpec.load("paper"), ModelSpec.load("retina")
    below = _position(paper, 0.0, -60.0)
    assert below is not None and math.isclose(below["position"], -math.pi / 2)  # the paper's fovea direction
    assert _position(paper, 40.0, 60.0) is None  # above the midline: outside ]-pi, 0[
    az, el = image_to_degrees(0.0, -60.0)
    assert _position(retina, 0.0, -60.0) == {"position": az, "y": el} and az == 0.0 and el < -13
