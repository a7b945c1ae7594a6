"""The perception service on a real loopback Zenoh router: one Objects per frame with the frame's stamp, an empty
list when nothing is seen, and frames it cannot use rejected, counted, logged, the service going on."""

from __future__ import annotations

import logging
import math

import cv2
import numpy as np
import pytest
from params_query import params_reply
from resend import send_until_received

from deixis_perception.service import PerceptionConfig, PerceptionService
from deixis_proto import CAMERA, OBJECTS, Stamp
from deixis_runtime.config import ConfigError, load_config
from deixis_runtime.frames import rgb_to_frame
from deixis_runtime.testing import Recorder, loopback, running, wait_for

W, H = 320, 240


def table(ball_xy: tuple[int, int] | None) -> np.ndarray:
    img = np.full((H, W, 3), (185, 165, 135), np.uint8)
    if ball_xy is not None:
        cv2.circle(img, ball_xy, 10, (20, 40, 205), -1, cv2.LINE_AA)
    return img


def test_objects_per_frame(caplog) -> None:
    caplog.set_level(logging.WARNING)
    with loopback() as net:
        rec = Recorder(net.bus("rec"), OBJECTS)
        pub = net.bus("cam").publisher(CAMERA)

        def send(img: np.ndarray, seq: int, encoding: str = "rgb8") -> None:
            f = rgb_to_frame(img, Stamp(seq=seq, sim_time_s=seq / 30), encoding=encoding)
            send_until_received(pub, f, svc, lambda: any(m.stamp == f.stamp for m in rec.messages))

        with running(PerceptionService, net.bus("perception")) as svc:
            wait_for(lambda: pub.matched and svc.out.matched, 10, what="routes")
            send(table((80, 200)), 0)
            send(table(None), 1)
            send(table((80, 200)), 2, encoding="mono8")  # no colour: answered with "nothing seen"
            pub.put(rgb_to_frame(np.zeros((100, 160, 3), np.uint8), Stamp(seq=3, sim_time_s=0.1)))
            wait_for(lambda: svc.rejected == 1, what="160x100 rejected")
            pub.put(rgb_to_frame(np.zeros((100, 160, 3), np.uint8), Stamp(seq=3, sim_time_s=0.1)))
            wait_for(lambda: svc.rejected == 2, what="160x100 rejected again")
            send(table((250, 100)), 4, encoding="bgr8")
        assert not svc.failed

    seen = {m.stamp.seq: m.objects for m in rec.messages}
    assert sorted(seen) == [0, 1, 2, 4] and seen[2] == []
    (ball,) = seen[0]
    assert ball.name == "blue" and not ball.above_midline  # told no colours: named by its hue class
    assert abs(ball.angle_rad - math.atan2(119.5 - 200, 80 - 159.5)) < 0.01
    assert seen[1] == []
    (high,) = seen[4]
    assert high.above_midline and high.angle_rad > 0
    assert svc.bus.counters.get(svc.camera_key, "rejected") == 2
    assert "mono8 has no colour" in caplog.text and "size 160x100 px has another aspect ratio" in caplog.text


def test_a_640x480_frame_is_answered_in_its_own_pixels() -> None:
    big = cv2.resize(table((80, 200)), (640, 480), interpolation=cv2.INTER_NEAREST)
    with loopback() as net:
        rec = Recorder(net.bus("rec"), OBJECTS)
        pub = net.bus("cam").publisher(CAMERA)
        with running(PerceptionService, net.bus("perception")) as svc:
            wait_for(lambda: pub.matched and svc.out.matched, 10, what="routes")
            send_until_received(pub, rgb_to_frame(big, Stamp(seq=0, sim_time_s=0.0)), svc, lambda: rec.messages)
    (ball,) = rec.messages[0].objects
    assert abs(ball.px[0] - 160) < 3 and abs(ball.px[1] - 400) < 3  # the 640x480 frame's pixels
    assert abs(ball.angle_rad - math.atan2(239.5 - 400, 160 - 319.5)) < 0.02
    assert svc.info()["frames_resized"] == 1


def test_config_is_checked() -> None:
    with pytest.raises(ConfigError, match="colour range"):
        load_config(PerceptionConfig, ["--objects", "ball:q1-2"], "perception", env={})
    with pytest.raises(ConfigError, match="colour is needed"):
        load_config(PerceptionConfig, ["--encodings", "mono8"], "perception", env={})
    cfg = load_config(PerceptionConfig, [], "perception",
                      env={"DEIXIS_PERCEPTION_OBJECTS": "ball:h100-130,cup:h170-8:s100-255"})
    assert list(cfg.params.ranges) == ["ball", "cup"]
    plain = load_config(PerceptionConfig, [], "perception", env={})
    assert plain.objects == () and plain.params.by_hue and "red" in plain.params.names
    with pytest.raises(ConfigError, match="may exceed"):  # 8 hue classes x 9 blobs > what Objects holds
        load_config(PerceptionConfig, ["--max-blobs", "9"], "perception", env={})
    with pytest.raises(ConfigError, match="max_elongation"):
        load_config(PerceptionConfig, ["--max-elongation", "0.5"], "perception", env={})


def test_params_query_reports_the_settings() -> None:
    """The detector's parameters stay apart from Service.params(), the params queryable's answer."""
    got = params_reply(PerceptionService, max_blobs=2)
    assert got["service"] == "perception" and got["error"] is None and got["params"]["max_blobs"] == 2
