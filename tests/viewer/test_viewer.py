"""The viewer: its pure drawing helpers, and the real web viewer in a real headless Chromium."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from deixis_proto import (
    ACTIVATION,
    CAMERA,
    POINTING,
    SACCADE,
    CameraFrame,
    FieldActivation,
    PointingEstimate,
    SaccadeCommand,
    Stamp,
)
from deixis_runtime.testing import free_port, loopback, running, wait_for
from deixis_viewer.browser import chromium_path, screenshot
from deixis_viewer.scene import History, angle_arrow, edge_maps, flow_vectors
from deixis_viewer.service import ViewerService

BLUE = (30, 60, 220)


def test_edge_maps_put_each_orientation_in_its_own_map():
    values = np.zeros(196)
    values[4 * (2 * 7 + 5) + 3] = 1.0  # RF row 2, col 5, orientation 135 deg
    maps = edge_maps(values)
    assert maps.shape == (4, 7, 7) and maps[3, 2, 5] == 1.0 and maps.sum() == 1.0


def test_flow_vectors_are_in_image_axes():
    values = np.zeros(392)
    values[8 * 0 + 2] = 1.0  # RF 0, direction 90 deg (up, y up)
    v = flow_vectors(values)
    assert np.allclose(v[0], [0.0, -1.0], atol=1e-6)  # up on the image is -y in pixels


def test_angle_arrow_points_down_for_the_lower_half():
    origin, vec = angle_arrow(-math.pi / 2, 320, 240, 50)
    assert tuple(origin) == (160, 120) and np.allclose(vec, [0, 50], atol=1e-5)


def test_history_keeps_a_fixed_height():
    h = History(rows=5)
    for i in range(7):
        h.add(np.full(3, i))
    img = h.image()
    assert img.shape == (5, 3) and img[0, 0] == 2 and img[-1, 0] == 6


def _feed(net, viewer) -> None:
    src = net.bus("source")
    cam, act, pt, sac = (src.publisher(t) for t in (CAMERA, ACTIVATION, POINTING, SACCADE))
    wait_for(lambda: cam.matched and act.matched and pt.matched and sac.matched, 5, what="viewer subscriptions")
    x = np.linspace(-math.pi, 0, 301)
    for i in range(40):
        stamp = Stamp(i, i / 30)
        img = np.zeros((240, 320, 3), np.uint8)
        img[140:190, 40 + i : 90 + i] = BLUE
        cam.put(CameraFrame(stamp=stamp, width=320, height=240, encoding="rgb8", data=img.tobytes()))
        bump = -5 + 9 * np.exp(-((x + 2.09) ** 2) / 0.05) * min(1.0, i / 20)
        act.put(FieldActivation(stamp=stamp, step=i * 33, x_min_rad=-math.pi, x_max_rad=0.0, samples=301,
                                fields={n: bump for n in ("p", "ptr", "a", "s")},
                                nodes={"r": -5 + i / 8, "x": 1.0, "g": -2.0}))
        pt.put(PointingEstimate(stamp=stamp, gesture=True, edge_angle_rad=-2.0, edge_strength=0.8,
                                flow_angle_rad=-2.2, flow_strength=0.5))
    sac.put(SaccadeCommand(stamp=stamp, angle_rad=-2.09, onset_step=551))
    # camera frames and activations are newest-only topics (Zenoh may drop them under load, by design); pointing
    # and the saccade are reliable and, on one link, arrive in order, so the saccade marks the end of the feed
    counters = viewer.bus.counters

    def drained() -> bool:
        got = sum(counters.get(t.key(), "in") for t in (ACTIVATION, POINTING, SACCADE))
        return (counters.get(SACCADE.key(), "in") == 1 and counters.get(POINTING.key(), "in") == 40
                and counters.get(ACTIVATION.key(), "in") > 0 and viewer.inbox.empty() and viewer.logged > got)

    try:
        wait_for(drained, 90, what="the viewer to log the feed")  # generous: a loaded 2-core machine logs slowly
    except TimeoutError as e:
        raise TimeoutError(f"{e}: counters {counters.snapshot()}, inbox {viewer.inbox.qsize()}, logged "
                           f"{viewer.logged}, run() failed: {viewer.failed!r}") from None


def _blue_pixels(png: bytes) -> int:
    import cv2

    img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)[..., ::-1].astype(int)
    return int((np.abs(img - np.array(BLUE)).max(axis=2) < 40).sum())


@pytest.mark.browser
@pytest.mark.skipif(chromium_path() is None, reason="needs Chromium (scripts/setup.sh installs it)")
def test_web_viewer_shows_the_camera_in_a_real_browser(tmp_path: Path):
    import cv2

    with loopback() as net:
        with running(ViewerService, net.bus("viewer"), grpc_port=free_port(), web_port=free_port()) as viewer:
            _feed(net, viewer)
            url = f"http://127.0.0.1:{viewer.config.web_port}/?url=" + viewer.url.replace(":", "%3A").replace(
                "/", "%2F")
            shot = tmp_path / "viewer.png"
            console = screenshot(url, shot, settle_s=60, timeout_s=90, ready=lambda png: _blue_pixels(png) > 500)
    assert any("Starting app" in line for line in console), console
    img = cv2.imread(str(shot))
    assert img.shape[0] > 500 and img.shape[1] > 1000
    # the camera frame reached the browser: its blue patch is drawn on the page
    near_blue = _blue_pixels(shot.read_bytes())
    assert near_blue > 500, f"only {near_blue} blue pixels on the page; screenshot at {shot}"


class _Spy:
    """Stands in for the recording stream: keeps every timeline the viewer sets."""

    def __init__(self) -> None:
        self.times: list[tuple[str, int | float]] = []

    def set_time(self, timeline: str, sequence: int | None = None, duration: float | None = None) -> None:
        self.times.append((timeline, sequence if sequence is not None else duration))

    def log(self, *args, **kwargs) -> None:
        pass


def test_every_message_sets_a_trial_timeline_and_a_new_trial_restarts_the_pictures():
    with loopback() as net:
        viewer = ViewerService(ViewerService.config_cls(bus=net.bus_config, serve=False), net.bus("viewer"))
        viewer.setup()
        viewer.rec = _Spy()
        x = np.zeros(11)
        for trial, seq in ((3, 0), (3, 1), (4, 1)):  # trial 4's frame 0 is missing: the trial id still tells
            viewer._dispatch(FieldActivation(stamp=Stamp(seq, seq / 30, trial), step=33 * seq + 33, x_min_rad=-3.0,
                                             x_max_rad=0.0, samples=11, fields={"s": x}, nodes={"r": 0.0}))
        assert ("trial", 4) in viewer.rec.times and ("frame", 1) in viewer.rec.times
        assert [t for t in viewer.rec.times if t[0] == "trial"] == [("trial", 3), ("trial", 3), ("trial", 4)]
        assert len(viewer.histories["s"].rows) == 1  # cleared at trial 4's first snapshot
