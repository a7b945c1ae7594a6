"""Scenarios by name or file, and one pointing gesture from flat settings: the face the rest of the code imports.

A scenario is a TOML file: the built-in ones are those shipped in assets/ (`BUILTIN`), any other a path; either
becomes a Scenario (scene.py: the type, checked as it is built) after the overrides are applied (knobs.py: the
flat settings mapped onto the composition). `pointing` builds one pointing gesture from the flat settings, for
the gesture generator. The type, its parts and the mapping are re-exported here, so `from .scenario import ...`
reaches all of them.
"""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from .knobs import KNOBS as KNOBS
from .knobs import POINTED, apply
from .parts import BACKGROUNDS as BACKGROUNDS  # the gesture generator's families
from .parts import RGB, SceneObject, Target
from .parts import Actor as Actor
from .parts import Background as Background
from .parts import Lighting as Lighting
from .scene import Scenario as Scenario
from .scene import from_dict as from_dict
from .timeline import point_segments

PAPER = ("object", "congruent", "incongruent")


def _shipped() -> tuple[str, ...]:
    """The built-in scenarios: every TOML file shipped in assets/, the paper's three first. Found, not listed,
    so that `--help` and the error lines name a new scene file the moment it is shipped."""
    names = {f.name[: -len(".toml")] for f in resources.files("deixis_robot_sim").joinpath("assets").iterdir()
             if f.name.endswith(".toml")}
    return (*(n for n in PAPER if n in names), *sorted(names - set(PAPER)))


BUILTIN = _shipped()


def pointing(*, gesture: str = "point", target: str = "ball", pointed_angle_rad: float | None = None,
             target_distance_px: float = 80.0, toward_camera_rad: float = 0.3, onset_s: float = 0.1,
             transport_s: float = 0.4, hold_s: float | None = None, retract_s: float = 0.4, reach_from: str = "line",
             ball_angle_rad: float = -2 * math.pi / 3, ball_distance_px: float = 80.0, ball_radius_m: float = 0.035,
             ball_rgb: RGB = (0.1, 0.25, 0.9), ball_visible: bool = True, **rest: Any) -> Scenario:
    """One pointing gesture from the flat settings: a ball, the place pointed at (the ball, or a `table` or
    `direction` target at `pointed_angle_rad`), and `timeline.point_segments` timed by onset, transport, hold and
    retract. `rest` takes Scenario's own fields."""
    ball = SceneObject("ball", angle_rad=ball_angle_rad, distance_px=ball_distance_px, radius_m=ball_radius_m,
                       rgb=ball_rgb, visible=ball_visible)
    targets: tuple[Target, ...] = ()
    if target != "ball":
        if pointed_angle_rad is None:
            raise ValueError(f"pointed_angle_rad must lie in ]-pi, 0[ for target {target!r}, got None")
        targets = (Target(POINTED, target, pointed_angle_rad, target_distance_px, toward_camera_rad),)
    times = {"onset_s": onset_s, "transport_s": transport_s, "retract_s": retract_s}
    if hold_s is not None:
        times["hold_s"] = hold_s
    if reach_from not in ("line", "table"):
        raise ValueError(f"reach_from must be one of ('line', 'table'), got {reach_from!r}")
    timeline = point_segments(gesture, "ball" if target == "ball" else POINTED, reach_from, hold_s is not None)
    return Scenario(times=times, objects=(ball,), targets=targets, timeline=timeline, **rest)


def load_scenario(name_or_path: str | Path = "congruent", **overrides: Any) -> Scenario:
    """A built-in scenario by name (BUILTIN) or a TOML file, with overrides applied (see `apply`).

    Overrides are keyword fields, dotted for nested ones via a dict: `load_scenario("congruent", seed=3,
    **{"actor.handedness": "left"})`; a value of None leaves the file's value.
    """
    text = str(name_or_path)
    if text in BUILTIN:
        raw = resources.files("deixis_robot_sim").joinpath(f"assets/{text}.toml").read_text()
        where = f"built-in scenario {text!r}"
    else:
        path = Path(text)
        if not path.is_file():
            raise ValueError(f"scenario {text!r} is neither a built-in {BUILTIN} nor a TOML file")
        raw, where = path.read_text(), str(path)
    try:
        data = tomllib.loads(raw)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{where}: not valid TOML: {e}") from None
    changes = {k: v for k, v in overrides.items() if v is not None}
    try:
        return from_dict(apply(data, changes))
    except (TypeError, ValueError) as e:
        raise ValueError(f"{where}: {e}") from None
