"""No log floods: a failure on every message is logged once per kind per period, with the count of the rest."""

from __future__ import annotations

import logging
import time

import msgspec
import numpy as np

from deixis_features.service import FeaturesService
from deixis_proto import CAMERA, CameraFrame, Stamp
from deixis_runtime.frame_service import FrameService
from deixis_runtime.frames import rgb_to_frame
from deixis_runtime.ratelog import RateLimitedLog, exception_kind
from deixis_runtime.testing import loopback, running, wait_for


def _boom(x: int) -> None:
    raise ValueError(f"bad {x}")


def _other(x: int) -> None:
    raise ValueError(f"other {x}")


def _raised(fn, x: int) -> BaseException:
    try:
        fn(x)
    except ValueError as e:
        return e
    raise AssertionError("did not raise")


def test_one_line_per_kind_per_period_with_the_count_and_the_first_traceback(caplog):
    caplog.set_level(logging.INFO, logger="t.ratelog")
    rl = RateLimitedLog(logging.getLogger("t.ratelog"), period_s=3600)
    for i in range(1000):
        rl.exception("answer", f"frame {i} failed", _raised(_boom, i))
    rl.exception("answer", "frame x failed", _raised(_other, 0))  # another raise site: another kind
    for i in range(10):
        rl.warning("stale", f"stale {i}")
    records = [r for r in caplog.records if r.name == "t.ratelog"]
    assert [r.getMessage() for r in records] == ["frame 0 failed", "frame x failed", "stale 0"]
    assert records[0].exc_info is not None and "_boom" in caplog.text  # the first of a kind: its traceback
    assert sum(rl.seen.values()) == 1011
    caplog.clear()
    rl.flush()
    flushed = sorted(r.getMessage() for r in caplog.records)
    assert len(flushed) == 2 and flushed[0].startswith("9 more of stale") and flushed[1].startswith("999 more of")


def test_after_the_period_the_next_line_says_how_many_were_not_shown(caplog):
    caplog.set_level(logging.WARNING, logger="t.ratelog2")
    rl = RateLimitedLog(logging.getLogger("t.ratelog2"), period_s=0.05)
    rl.warning("k", "first")
    for _ in range(5):
        rl.warning("k", "hidden")
    wait_for(lambda: rl.warning("k", "again"), 5, interval_s=0.01, what="the period to pass")
    lines = [r.getMessage() for r in caplog.records]
    hidden = rl.seen["k"] - len(lines)  # the 5 and the tries that came too soon, unless the machine stalled
    assert lines[-1] == f"again ({hidden} more of this kind since its last line)" or hidden == 0


def test_an_exception_s_kind_is_its_type_and_raise_site():
    a, b = _raised(_boom, 1), _raised(_boom, 2)
    assert exception_kind(a) == exception_kind(b) != exception_kind(_raised(_other, 1))
    assert exception_kind(a).startswith("ValueError@test_ratelog.py:")


class Failing(FrameService):
    """A stage whose answer raises on every frame (a bug, or an input the core cannot take)."""

    name = "failing"

    def answer(self, frame: CameraFrame, rgb: np.ndarray) -> None:
        raise ValueError("can't extend empty axis 0")


def test_a_stage_failing_on_every_frame_logs_it_once_per_period_and_counts_every_one(caplog):
    caplog.set_level(logging.INFO)
    frame = rgb_to_frame(np.zeros((6, 8, 3), np.uint8), Stamp(seq=0, sim_time_s=0.0))
    with loopback() as net, running(Failing, net.bus("failing")) as svc:
        t0 = time.monotonic()
        for _ in range(500):
            svc.take(frame)
        elapsed = time.monotonic() - t0
        assert svc.bus.counters.get(svc.camera_key, "errors") == 500
    lines = [r for r in caplog.records if "failed; going on" in r.getMessage()]
    assert 1 <= len(lines) <= 1 + int(elapsed / svc.bus.rejections.period_s) + 1
    assert lines[0].exc_info is not None  # the first one with its traceback


def test_features_fed_8x6_frames_looking_off_the_image_does_not_flood_its_log(caplog):
    """The outside tester's case: 8x6 frames with ahead_px [300, 200] (a fovea off the image)."""
    caplog.set_level(logging.INFO)
    with loopback() as net, running(FeaturesService, net.bus("features")) as svc:
        pub = net.bus("cam").publisher(CAMERA)
        wait_for(lambda: pub.matched, 10, what="the route to features")
        t0 = time.monotonic()
        n = 0

        def fed() -> bool:
            nonlocal n
            for _ in range(20):
                frame = rgb_to_frame(np.zeros((6, 8, 3), np.uint8), Stamp(seq=n, sim_time_s=n / 30))
                pub.put(msgspec.structs.replace(frame, ahead_px=(300.0, 200.0)))
                n += 1
            return svc.bus.counters.get(svc.camera_key, "errors") >= 50

        wait_for(fed, 60, interval_s=0.01, what="50 frames failed")
        elapsed = time.monotonic() - t0
    failed = [r for r in caplog.records if r.name == "deixis.features" and r.levelno >= logging.WARNING]
    assert 1 <= len(failed) <= 1 + int(elapsed / svc.bus.rejections.period_s) + 1
