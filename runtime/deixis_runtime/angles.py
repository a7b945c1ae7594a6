"""Angles on the command line: one syntax for every CLI that takes one.

A number of radians, or a multiple of pi with or without the `*`: `-2.09`, `-2pi/3`, `-2*pi/3`, `-pi/6`, `pi`,
`0.5*pi`, `2π/3`. Written once here so `deixis experiment --ball-angle` and any other angle flag read the same.
"""

from __future__ import annotations

import math
import re

_PI = re.compile(r"^(?P<coef>[+-]?(?:\d+(?:\.\d*)?|\.\d+)?)\*?pi(?:/(?P<den>\d+(?:\.\d*)?|\.\d+))?$")


def parse_angle(text: str, flag: str = "angle") -> float:
    """Radians from `text`; a ValueError naming `flag` and the accepted forms otherwise."""
    t = text.strip().replace(" ", "").replace("π", "pi").lower()
    m = _PI.match(t)
    try:
        if m is None:
            value = float(t)
        else:
            coef = {"": 1.0, "+": 1.0, "-": -1.0}.get(m["coef"])
            value = (float(m["coef"]) if coef is None else coef) * math.pi / float(m["den"] or 1.0)
    except (ValueError, ZeroDivisionError):
        value = math.nan
    if not math.isfinite(value):
        raise ValueError(f"{flag}: {text!r} is not an angle (radians, e.g. -2.09, -2pi/3, -2*pi/3 or -pi/6)")
    return value


# a value that starts with a minus sign and is not an option: a number or an expression of pi, or a list of them
_NEGATIVE_VALUE = re.compile(r"^-(?:\d|\.\d|pi|π)")


def glue_negative_values(argv: list[str]) -> list[str]:
    """`--ball-angle -2pi/3` as `--ball-angle=-2pi/3`, for every long option followed by such a value.

    Why: argparse takes any token that starts with `-` and is not a plain negative number for an option, so
    `--ball-angle -2pi/3` (the form every other flag is written in) would fail with "expected one argument".
    No option name starts with a digit or `pi`, so the glued token cannot be one.
    """
    out: list[str] = []
    for i, tok in enumerate(argv):
        prev = argv[i - 1] if i else ""
        if out and _NEGATIVE_VALUE.match(tok) and prev.startswith("--") and "=" not in prev and prev != "--":
            out[-1] = f"{prev}={tok}"
        else:
            out.append(tok)
    return out
