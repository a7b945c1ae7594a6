"""Motor control's choice of target pixel (pure, no MuJoCo) and the store of recent sightings it reads."""

from __future__ import annotations

import math
import threading

import pytest

from deixis_proto import DetectedObject, Stamp
from deixis_robot_sim.motor import MotorConfig, aim_pixel, angle_gap
from deixis_robot_sim.sightings import Sightings

C = (159.5, 119.5)


def seen(name: str, angle: float, dist: float) -> DetectedObject:
    px = (C[0] + dist * math.cos(angle), C[1] - dist * math.sin(angle))
    return DetectedObject(name=name, angle_rad=angle, px=px, area_px=100.0, distance_px=dist)


def test_the_nearest_seen_object_within_the_tolerance_is_the_target():
    objs = [seen("ball", -2.0, 120.0), seen("cup", -1.0, 50.0)]
    aim = aim_pixel(-1.8, objs, C, 80.0, 0.35)
    assert aim.aimed_at == "ball" and aim.px == pytest.approx(objs[0].px)
    assert aim_pixel(-1.2, objs, C, 80.0, 0.35).aimed_at == "cup"


def test_no_object_within_the_tolerance_falls_back_to_the_semicircle():
    aim = aim_pixel(-0.5, [seen("ball", -2.0, 120.0)], C, 80.0, 0.35)
    assert aim.aimed_at == "semicircle"
    assert aim.px == pytest.approx((C[0] + 80 * math.cos(-0.5), C[1] + 80 * math.sin(0.5)))
    assert aim_pixel(-2.0, [], C, 80.0, 0.35).aimed_at == "semicircle"
    assert aim_pixel(-2.0, [seen("ball", -2.0, 120.0)], C, 80.0, 0.0).aimed_at == "ball", "an exact match snaps"
    assert aim_pixel(-2.1, [seen("ball", -2.0, 120.0)], C, 80.0, 0.0).aimed_at == "semicircle"


def test_angles_wrap_around_pi():
    assert angle_gap(-3.1, 3.1) == pytest.approx(2 * math.pi - 6.2)
    assert aim_pixel(-3.1, [seen("ball", 3.1, 100.0)], C, 80.0, 0.35).aimed_at == "ball"


def test_the_tolerance_is_checked():
    with pytest.raises(ValueError, match="object_snap_tol_rad"):
        MotorConfig(object_snap_tol_rad=-0.1)
    with pytest.raises(ValueError, match="object_snap_tol_rad"):
        MotorConfig(object_snap_tol_rad=math.nan)


def test_sightings_give_the_command_frame_else_the_newest_of_the_trial_shown():
    s = Sightings(kept=4)
    a, b = [seen("ball", -2.0, 80.0)], [seen("ball", -1.9, 82.0)]
    s.put(Stamp(3, 0.1, 1), a)
    s.put(Stamp(4, 0.13, 1), b)
    assert s.for_command(Stamp(3, 0.1, 1), (1, 4)) == a
    assert s.for_command(Stamp(5, 0.16, 1), (1, 5)) == b, "the newest of this trial up to the frame shown"
    assert s.for_command(Stamp(3, 0.1, 1), (2, 3)) == a, "the command's own frame first"
    assert s.for_command(Stamp(9, 0.3, 2), (2, 9)) == [], "another trial's objects are not this scene"
    for n in range(10, 20):
        s.put(Stamp(n, n / 30, 1), b)
    assert len(s) == 4


def test_sightings_wait_for_the_command_frame_only_when_perception_is_heard_in_its_trial():
    s = Sightings()
    assert s.for_command(Stamp(0, 0.0, 0), (0, 0), wait_s=5.0) == [], "perception never heard: no wait"
    s.put(Stamp(0, 0.0, 0), [])
    late = [seen("ball", -2.0, 80.0)]
    timer = threading.Timer(0.05, lambda: s.put(Stamp(1, 1 / 30, 0), late))
    timer.start()
    try:
        assert s.for_command(Stamp(1, 1 / 30, 0), (0, 1), wait_s=5.0) == late
    finally:
        timer.cancel()
