"""One angle syntax for every CLI: numbers, and multiples of pi with or without `*`."""

import math

import pytest

from deixis_runtime.angles import parse_angle


@pytest.mark.parametrize(("text", "value"), [
    ("-2.09", -2.09), ("-2pi/3", -2 * math.pi / 3), ("-2*pi/3", -2 * math.pi / 3), ("-pi/6", -math.pi / 6),
    ("pi", math.pi), ("+pi", math.pi), ("0.5*pi", math.pi / 2), ("2π/3", 2 * math.pi / 3),
    (" -2 * pi / 3 ", -2 * math.pi / 3), ("-PI/2", -math.pi / 2),
])
def test_both_spellings_read_the_same(text, value):
    assert parse_angle(text) == pytest.approx(value)


@pytest.mark.parametrize("text", ["", "abc", "pi/0", "2pi3", "nan", "inf", "pi*pi", "--pi"])
def test_anything_else_is_one_clear_error_naming_the_flag(text):
    with pytest.raises(ValueError, match=r"--ball-angle: .* is not an angle \(radians, e\.g\. -2\.09, -2pi/3, -2\*pi"):
        parse_angle(text, "--ball-angle")


def test_a_negative_angle_after_its_flag_is_its_value():
    from deixis_runtime.angles import glue_negative_values

    argv = ["experiment", "--ball-angle", "-2pi/3", "--point-angle", "-pi/6", "--trials", "-3", "--out", "x"]
    assert glue_negative_values(argv) == ["experiment", "--ball-angle=-2pi/3", "--point-angle=-pi/6",
                                          "--trials=-3", "--out", "x"]
    assert glue_negative_values(["--objects", "-pi/2,-1.2", "-v"]) == ["--objects=-pi/2,-1.2", "-v"]
    assert glue_negative_values(["--a=1", "-2", "--", "-pi"]) == ["--a=1", "-2", "--", "-pi"]


def test_the_readme_s_ball_angle_syntax_parses():
    from deixis_runtime.angles import glue_negative_values
    from deixis_runtime.cli import parser

    args = parser().parse_args(glue_negative_values(["experiment", "--ball-angle", "-2pi/3", "--trials", "1"]))
    assert args.ball_angle == "-2pi/3"
