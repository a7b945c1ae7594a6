"""The viewer: its pure drawing helpers, and the real web viewer in a real headless Chromium."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from deixis_lab.browser import chromium_path, screenshot
from deixis_proto import (
    ACTIVATION,
    CAMERA,
    POINTING,
    SACCADE,
    CameraFrame,
    EdgeFeatures,
    FieldActivation,
    PointingEstimate,
    SaccadeCommand,
    Stamp,
)
from deixis_runtime.testing import free_port, loopback, running, wait_for
from deixis_viewer.elements import Elements, ordered
from deixis_viewer.layout import ZOOM, ZOOM_FOVEA_PX, blueprint, zoom_transform
from deixis_viewer.scene import (
    TARGET_RGB,
    UNFILLED,
    History,
    angle_arrow,
    angle_column,
    clock_stripe,
    colourise,
    edge_glyphs,
    edge_maps,
    flow_vectors,
    fovea_box,
    fovea_origin,
    read_clock,
    rf_centres,
)
from deixis_viewer.service import ViewerService
from deixis_viewer.throttle import Throttle
from deixis_viewer.urls import web_url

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


def test_history_keeps_a_fixed_height_with_no_nan_and_grey_where_it_has_not_reached():
    h = History(rows=5)
    for i in range(3):
        h.add(np.full(3, i - 1.0))
    img = h.image()
    assert img.shape == (5, 3, 3) and img.dtype == np.uint8
    assert (img[:2] == UNFILLED).all() and not (img[2:] == UNFILLED).all()
    for i in range(7):
        h.add(np.full(3, 9.0 if i == 6 else -5.0), trial_start=i == 3)
    assert (h.image()[-1] == colourise(np.full(3, 9.0))).all()


def test_one_colour_map_with_an_edge_at_u_zero():
    lo, below, above, hi = colourise(np.array([-10.0, -0.01, 0.01, 10.0]))
    assert below[2] > below[0] and above[0] > above[2]  # blue below the threshold, hot above it
    assert np.abs(below.astype(int) - above.astype(int)).sum() > 200  # a jump, not a blend
    assert tuple(colourise(np.array([-30.0]))[0]) == tuple(lo) and tuple(colourise(np.array([30.0]))[0]) == tuple(hi)


def test_marks_land_in_the_angle_s_column():
    col = angle_column(-math.pi / 2, -math.pi, 0.0, 301)
    assert col == 150 and angle_column(1.0, -math.pi, 0.0, 301) is None
    h = History(rows=4)
    h.add(np.full(301, -5.0))
    h.mark_last(TARGET_RGB, col)
    assert tuple(h.image()[-1, col]) == TARGET_RGB


def test_edge_glyphs_sit_on_their_receptive_field_along_their_orientation():
    values = np.zeros(196)
    values[4 * (3 * 7 + 3) + 2] = 0.04  # centre RF, 90 deg: a vertical bar
    segs, strength = edge_glyphs(values, fovea_box(320, 240, 168))
    assert segs.shape == (1, 2, 2) and strength[0] == 1.0
    (x0, y0), (x1, y1) = segs[0]
    assert abs(x0 - x1) < 1e-3 and abs((x0 + x1) / 2 - 160) < 1 and abs(y1 - y0) > 10


def test_clock_stripe_reads_back():
    img = np.zeros((240, 320, 3), np.uint8)
    clock_stripe(img, 1234.56)
    big = np.repeat(np.repeat(img, 2, axis=0), 2, axis=1)  # as a browser scales it
    assert read_clock(big) == 12345 % (1 << 14)


def test_clock_stripe_reads_back_through_jpeg_and_a_scaled_page():
    """A live page gets JPEG: the stripe must survive its ringing and a window that shrinks the picture."""
    import cv2

    rng = np.random.default_rng(7)
    for i in range(20):
        img = cv2.GaussianBlur(rng.integers(0, 255, (240, 320, 3), dtype=np.uint8), (9, 9), 3)
        wall = 1000.0 + 37.3 * i
        clock_stripe(img, wall)
        _ok, buf = cv2.imencode(".jpg", img[..., ::-1].copy(), [cv2.IMWRITE_JPEG_QUALITY, 80])
        back = cv2.imdecode(buf, cv2.IMREAD_COLOR)[..., ::-1]
        for scale in (1.0, 0.7, 0.5, 1.6):
            shown = back if scale == 1.0 else cv2.resize(back, None, fx=scale, fy=scale)
            page = np.full((shown.shape[0] + 40, shown.shape[1] + 80, 3), 240, np.uint8)
            page[20 : 20 + shown.shape[0], 50 : 50 + shown.shape[1]] = shown
            assert read_clock(page) == int(wall * 10) % (1 << 14), (i, scale)


def test_throttle_passes_a_new_trial_and_then_the_rate():
    t = Throttle()
    assert t.due("c", 0, 0.0, 4) and not t.due("c", 0, 0.1, 4) and t.due("c", 0, 0.26, 4)
    assert t.due("c", 1, 0.0, 4)  # a new trial starts at sim time 0 again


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
        bump = -5 + 9 * np.exp(-((x + 2.09) ** 2) / 0.05) * min(1.0, i / 20) + np.random.default_rng(i).normal(
            0, 1.5, x.size)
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
        return (counters.get(SACCADE.key(), "in") == 1 and counters.get(POINTING.key(), "in") == 40
                and counters.get(ACTIVATION.key(), "in") > 0 and viewer.inbox.empty() and viewer.logged > 0)

    try:
        wait_for(drained, 90, what="the viewer to log the feed")  # generous: a loaded 2-core machine logs slowly
    except TimeoutError as e:
        raise TimeoutError(f"{e}: counters {counters.snapshot()}, inbox {viewer.inbox.qsize()}, logged "
                           f"{viewer.logged}, run() failed: {viewer.failed!r}") from None


def _blue_pixels(png: bytes) -> int:
    import cv2

    img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)[..., ::-1].astype(int)
    return int((np.abs(img - np.array(BLUE)).max(axis=2) < 40).sum())


def _fields_varied(png: bytes) -> float:
    """The share of the most common colour among the non-background pixels of the fields grid (the middle of
    the layout): low when the space x time pictures show structure, near 1 when one colour floods them."""
    import cv2

    img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)[..., ::-1]
    h, w = img.shape[:2]
    mid = img[int(0.08 * h) : int(0.92 * h), int(0.30 * w) : int(0.70 * w)].reshape(-1, 3)
    mid = mid[(mid < 235).any(axis=1)]  # drop the panels' light background
    if len(mid) < 2000:  # nothing drawn there
        return 1.0
    _, counts = np.unique(mid >> 4, axis=0, return_counts=True)
    return float(counts.max() / counts.sum())


# The longest wait for the page to show what it must (the first screenshot that does ends it): Rerun's WASM viewer
# compiles and paints in software, 2-4 s quiet here and past 90 s at a load of 40 on 2 cores. How fast the page
# keeps up is the soak's (`python -m deixis_lab.viewer_soak`, the slow tier).
BROWSER_DEADLINE_S = 300


@pytest.mark.browser
@pytest.mark.skipif(chromium_path() is None, reason="needs Chromium (scripts/setup.sh installs it)")
def test_web_viewer_shows_the_camera_and_the_fields_in_a_real_browser(tmp_path: Path):
    import cv2

    with loopback() as net:
        with running(ViewerService, net.bus("viewer"), grpc_port=free_port(), web_port=free_port(),
                     history_rows=30, camera_rate_hz=30.0, spacetime_rate_hz=30.0,
                     # the feed is 1.3 s of sim time: the live page's caps (0.5 Hz pictures) would draw one row
                     live_rate_hz=30.0, live_spacetime_rate_hz=30.0) as viewer:
            _feed(net, viewer)
            assert viewer.web_url == web_url(viewer.config.web_port, viewer.url)
            shot = tmp_path / "viewer.png"
            console = screenshot(viewer.web_url, shot, settle_s=BROWSER_DEADLINE_S, timeout_s=BROWSER_DEADLINE_S + 60,
                                 ready=lambda png: _blue_pixels(png) > 500 and _fields_varied(png) < 0.5)
    assert any("Starting app" in line for line in console), console[:20]
    img = cv2.imread(str(shot))
    assert img.shape[:2] == (1000, 1600)
    # the camera frame reached the browser: its blue ball is drawn on the page
    near_blue = _blue_pixels(shot.read_bytes())
    assert near_blue > 500, f"only {near_blue} blue pixels on the page; screenshot at {shot}"
    top = _fields_varied(shot.read_bytes())
    assert top < 0.5, f"one colour covers {top:.0%} of the fields panels; screenshot at {shot}"


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    """A recording the viewer saved from the feed, for `deixis view`."""
    rrd = tmp_path_factory.mktemp("view") / "run.rrd"
    with loopback() as net:
        with running(ViewerService, net.bus("viewer"), serve=False, save_path=str(rrd), camera_rate_hz=30.0) as v:
            _feed(net, v)
    assert rrd.stat().st_size > 10_000
    return rrd


def _deixis_view(rrd: Path, web: int, grpc: int, seconds: float):
    import subprocess
    import sys

    exe = Path(sys.executable).with_name("deixis")
    return subprocess.Popen([str(exe), "view", str(rrd), "--web-port", str(web), "--grpc-port", str(grpc),
                             "--seconds", str(seconds), "--quiet"], stdout=subprocess.PIPE, text=True)


def test_deixis_view_serves_the_page_and_the_recording(recording: Path):
    """What `deixis view` serves, without a browser (the browser reads it in the slow tier, below): its URL, the
    web viewer's page on the page port, and the recording's data port open."""
    import socket

    web, grpc = free_port(), free_port()
    proc = _deixis_view(recording, web, grpc, 300)
    try:
        url = proc.stdout.readline().strip()
        assert url == web_url(web, f"rerun+http://127.0.0.1:{grpc}/proxy"), url
        page = wait_for(lambda: _get(f"http://127.0.0.1:{web}/"), 60, what="the web viewer's page")
        assert b"<html" in page.lower() and b"wasm" in page.lower(), page[:300]
        wait_for(lambda: _connects(socket, grpc), 60, what="the recording's data port")
    finally:
        proc.terminate()
        proc.wait(10)


def _get(url: str) -> bytes | None:
    import urllib.error
    import urllib.request

    try:
        with urllib.request.urlopen(url, timeout=5) as r:
            return r.read()
    except (urllib.error.URLError, OSError):
        return None


def _connects(socket, port: int) -> bool:
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=2):
            return True
    except OSError:
        return False


@pytest.mark.slow  # the live page in a browser is the default tier's (above); this is the same page on a file
@pytest.mark.browser
@pytest.mark.skipif(chromium_path() is None, reason="needs Chromium (scripts/setup.sh installs it)")
def test_deixis_view_serves_a_recording_to_the_web_viewer(recording: Path, tmp_path: Path):
    web, grpc = free_port(), free_port()
    proc = _deixis_view(recording, web, grpc, BROWSER_DEADLINE_S + 90)
    try:
        url = proc.stdout.readline().strip()
        assert url == web_url(web, f"rerun+http://127.0.0.1:{grpc}/proxy"), url
        shot = tmp_path / "view.png"
        screenshot(url, shot, settle_s=BROWSER_DEADLINE_S, timeout_s=BROWSER_DEADLINE_S + 60,
                   ready=lambda png: _blue_pixels(png) > 500)
        assert _blue_pixels(shot.read_bytes()) > 500, f"the recording's camera is not on the page: {shot}"
    finally:
        proc.terminate()
        proc.wait(10)


def test_serving_and_saving_at_once_opens_the_port_and_writes_the_file(tmp_path: Path):
    import socket

    rrd = tmp_path / "both.rrd"
    with loopback() as net:
        with running(ViewerService, net.bus("viewer"), grpc_port=free_port(), web_port=free_port(),
                     save_path=str(rrd)) as viewer:
            with socket.create_connection(("127.0.0.1", viewer.config.grpc_port), timeout=2):
                pass
            _feed(net, viewer)
    assert rrd.stat().st_size > 10_000


class _Spy:
    """Stands in for the recording stream: keeps every timeline the viewer sets."""

    def __init__(self) -> None:
        self.times: list[tuple[str, int | float]] = []
        self.paths: list[str] = []
        self.last: dict[str, object] = {}  # the newest thing logged at each path
        self.blueprints: list = []
        self.static: dict[str, bool] = {}  # whether the newest log at each path was static

    def set_time(self, timeline: str, sequence: int | None = None, duration: float | None = None) -> None:
        self.times.append((timeline, sequence if sequence is not None else duration))

    def log(self, path: str, *args, **kwargs) -> None:
        self.paths.append(path)
        if args:
            self.last[path] = args[0]
        self.static[path] = bool(kwargs.get("static", False))

    def send_blueprint(self, blueprint, **kwargs) -> None:
        self.blueprints.append(blueprint)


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
        rows = viewer.histories["s"].rows
        assert [r.trial_start for r in rows] == [True, False, True]  # trial 4 draws a line, keeps the strip


@pytest.mark.slow
@pytest.mark.browser
@pytest.mark.skipif(chromium_path() is None, reason="needs Chromium (scripts/setup.sh installs it)")
def test_a_three_minute_soak_keeps_memory_bounded_and_the_page_near_real_time(tmp_path: Path):
    from deixis_lab.viewer_soak import soak

    r = soak(180, tmp_path, every_s=20)
    print(json.dumps({k: v for k, v in r.items() if k != "samples"}))
    late = r["samples"][len(r["samples"]) // 2 :]
    assert r["viewer_mb"][2] < 1000, r  # the gRPC server's buffer is capped; raw images once grew it to 1.2 GB
    assert r["browser_mb"][2] < 4000, r  # 1.6-3.0 GB after 3-4 min here (2 shared cores, software GL)
    assert any(s["lag_s"] is not None for s in late), r


def _drive(viewer, frames: int = 30) -> None:
    """Camera frames, activations and pointing at 30 fps of sim time, straight into the viewer's handlers."""
    x = np.zeros(11)
    for i in range(frames):
        stamp = Stamp(i, i / 30, 1)
        img = np.zeros((240, 320, 3), np.uint8)
        viewer._dispatch(CameraFrame(stamp=stamp, width=320, height=240, encoding="rgb8", data=img.tobytes()))
        viewer._dispatch(FieldActivation(stamp=stamp, step=33 * i, x_min_rad=-3.0, x_max_rad=0.0, samples=11,
                                         fields={"s": x, "a": x}, nodes={"r": 0.0}))
        viewer._dispatch(PointingEstimate(stamp=stamp, gesture=i < 15, edge_angle_rad=-2.0, edge_strength=0.8,
                                          flow_angle_rad=-2.2, flow_strength=0.5))


def test_a_live_page_gets_the_newest_picture_only_and_the_full_history_keeps_them_on_the_timeline():
    """Live (the default): every picture static (the page's store keeps one of each, so its memory is flat), the
    camera at half size and at most live_rate_hz, the series on the timeline; live = false or a recording: the
    history."""
    import rerun as rr

    from deixis_viewer.settings import ViewerConfig

    assert ViewerConfig().live and ViewerConfig().server_memory_limit() == "2MiB"
    assert ViewerConfig(live=False).server_memory_limit() == "16MiB"
    assert ViewerConfig(memory_limit="8MiB").server_memory_limit() == "8MiB"
    with pytest.raises(ValueError, match="live_rate_hz"):
        ViewerConfig(live_rate_hz=0.0)
    with loopback() as net:
        for live, static in ((True, True), (False, False)):
            viewer = ViewerService(ViewerService.config_cls(bus=net.bus_config, serve=False, live=live),
                                   net.bus("viewer"))
            viewer.setup()
            viewer.rec = _Spy()
            _drive(viewer)
            for path in ("camera/image", "fields/s/spacetime/image", "fields/now/lines", "camera/pointing"):
                assert viewer.rec.static[path] is static, (live, path)
            assert viewer.rec.static["nodes"] is False and viewer.rec.static["angles"] is False
            images = viewer.rec.paths.count("camera/image")
            if live:  # 1 s of sim time at live_rate_hz 2, raw pixels at half size (the page scales them back)
                image = viewer.rec.last["camera/image"]
                assert images == 3 and isinstance(image, rr.Image)  # 2 images and the static scale transform
                assert image.buffer.as_arrow_array()[0].values.to_numpy().size == 160 * 120 * 3
                # the gesture ended: the arrows are taken off with an empty batch (a Clear cannot reach static data)
                assert not isinstance(viewer.rec.last["camera/pointing"], rr.Clear)
            else:  # camera_rate_hz 4, raw pixels
                assert images == 4 and isinstance(viewer.rec.last["camera/image"], rr.Image)
                assert isinstance(viewer.rec.last["camera/pointing"], rr.Clear)
            viewer.bus.close()


def test_elements_put_the_papers_fields_first_in_its_order_and_new_ones_after():
    assert ordered(["q", "s", "p", "z", "ptr"], ("p", "ptr", "a", "s")) == ("p", "ptr", "s", "q", "z")
    e = Elements()
    assert e.learn(["s", "q", "a"], ["r", "k"]) == (["s", "q", "a"], ["r", "k"])
    assert e.fields == ("a", "s", "q") and e.nodes == ("r", "k")
    assert e.learn(["a", "s", "q", "p"], ["r"]) == (["p"], [])
    assert e.fields == ("p", "a", "s", "q")
    assert (e.field_title("p"), e.field_title("q"), e.node_title("r"), e.node_title("k")) == \
        ("perception field p", "q", "reset r", "k")
    assert e.field_colour("q") == e.field_colour("q") != e.node_colour("k"), "a new name keeps its own colour"


def _all_views(bp) -> list:
    """Every view in a blueprint, depth first."""
    from rerun.blueprint.api import Container

    out, todo = [], [bp.root_container]
    while todo:
        c = todo.pop(0)
        if isinstance(c, Container):
            todo += list(c.contents)
        else:
            out.append(c)
    return out


def _views(bp) -> list[str]:
    """Every view's name in a blueprint, depth first."""
    return [v.name for v in _all_views(bp)]


def test_a_field_the_viewer_has_no_code_for_gets_its_panel_axes_and_history():
    with loopback() as net:
        viewer = ViewerService(ViewerService.config_cls(bus=net.bus_config, serve=False), net.bus("viewer"))
        viewer.setup()
        viewer.rec = _Spy()
        x = np.zeros(11)
        paper = {n: x for n in ("p", "ptr", "a", "s")}
        for seq, fields, nodes in ((0, paper, {"r": 0.0, "x": 0.0, "g": 0.0}),
                                   (1, {**paper, "q": x}, {"r": 0.0, "x": 0.0, "g": 0.0, "k": 1.0})):
            viewer._dispatch(FieldActivation(stamp=Stamp(seq, seq / 30, 0), step=33 * seq + 33, x_min_rad=-3.0,
                                             x_max_rad=0.0, samples=11, fields=fields, nodes=nodes))
            if seq == 0:
                assert viewer.rec.blueprints == [], "the paper's elements are already laid out"
        assert len(viewer.rec.blueprints) == 1 and viewer.panels.shown.fields == ("p", "ptr", "a", "s", "q")
        assert viewer.panels.shown.nodes == ("r", "x", "g", "k")
        assert "fields/q/spacetime/ticks" in viewer.rec.paths
        style = viewer.rec.last["nodes"]  # one entity, a series per node (one chunk per flush for the page)
        assert style.names.as_arrow_array().to_pylist() == ["reset r", "fixation x", "gaze change g", "k"]
        assert not any(p.startswith("nodes/") for p in viewer.rec.paths)
        assert len(viewer.rec.last["angles"].scalars.as_arrow_array()) == 4, "object, edge, flow, saccade"
        assert "q" in viewer.histories, "its space x time picture is kept like the others'"


def test_the_layout_names_the_fields_it_is_given_in_their_order():
    e = Elements()
    e.learn(["s", "a", "q"], ["r"])
    names = [n for n in _views(blueprint(elements=e)) if n.endswith("(x, t)")]
    assert names == ["attention field a (x, t)", "saccade motor field s (x, t)", "q (x, t)"], names
    assert len([n for n in _views(blueprint()) if n.endswith("(x, t)")]) == 4, "the paper's four by default"


def test_the_fovea_and_the_arrows_follow_the_head_s_straight_ahead_point():
    """proto v3: the features service cuts the fovea around the frame's ahead_px, and pointing and saccade
    angles are head-centred; the camera panel draws them there."""
    assert fovea_origin(320, 240, 168) == (76, 36) == fovea_origin(320, 240, 168, centre=(159.5, 119.5))
    assert fovea_origin(320, 240, 168, centre=(199.5, 49.5)) == (116, -34)  # up and right, past the top edge
    shifted = rf_centres(fovea_box(320, 240, 168, (199.5, 49.5))) - rf_centres(fovea_box(320, 240, 168))
    assert np.allclose(shifted, [40, -70])
    origin, vec = angle_arrow(-math.pi / 2, 320, 240, 50, (199.5, 49.5))
    assert np.allclose(origin, [199.5, 49.5]) and np.allclose(vec, [0, 50], atol=1e-5)  # straight down


def _shown_in_image(bp, translation) -> tuple[float, float, float, float]:
    """The image pixels (x0, y0, x1, y1) the zoom panel shows: its bounds, in the coordinates of its origin,
    moved by the translation logged there (the origin's place in the camera image)."""
    (view,) = [v for v in _all_views(bp) if v.name.startswith("fovea")]
    assert view.origin == ZOOM and "/camera/**" in view.contents, (view.origin, view.contents)
    (bounds,) = view.properties["VisualBounds2D"].range.as_arrow_array().to_pylist()
    tx, ty, _ = translation.translation.as_arrow_array().to_pylist()[0]
    k = translation.scale.as_arrow_array().to_pylist()[0][0] if translation.scale is not None else 1.0
    (bx0, bx1), (by0, by1) = bounds["x_range"], bounds["y_range"]
    return tx + k * bx0, ty + k * by0, tx + k * bx1, ty + k * by1


def test_the_zoom_panel_shows_the_fovea_where_the_head_looks_after_a_saccade():
    """The zoom panel's bounds must not sit on the image centre while the fovea moves with ahead_px. After
    frames whose ahead_px moves (a saccade's flight, then landed), it shows the fovea around the new one."""
    assert zoom_transform(fovea_box(320, 240, 168)) == ((72, 32), 1.0)
    assert zoom_transform(fovea_box(320, 240, 168, (199.5, 49.5))) == ((112, -38), 1.0)
    with loopback() as net:
        viewer = ViewerService(ViewerService.config_cls(bus=net.bus_config, serve=False), net.bus("viewer"))
        viewer.setup()
        viewer.rec = _Spy()
        img = np.zeros((240, 320, 3), np.uint8).tobytes()
        path = [(159.5, 119.5), (170.0, 95.0), (190.0, 60.0), (199.5, 49.5), (199.5, 49.5)]
        for seq, ahead in enumerate(path):  # one a second of sim time: each passes the camera's rate limit
            viewer._camera(CameraFrame(stamp=Stamp(seq, float(seq)), width=320, height=240, encoding="rgb8",
                                       data=img, ahead_px=ahead))
            if seq == 0:
                x0, y0, x1, y1 = _shown_in_image(blueprint(), viewer.rec.last[ZOOM])
                assert (x0, y0, x1, y1) == (72, 32, 248, 208), "at rest: the central fovea and its margin"
        assert viewer.rec.blueprints == [], "the zoom follows without sending the layout again"
        fx, fy = fovea_origin(320, 240, 168, (199.5, 49.5))
        x0, y0, x1, y1 = _shown_in_image(viewer.panels.layout(), viewer.rec.last[ZOOM])
        assert x0 <= fx and y0 <= fy and fx + 168 <= x1 and fy + 168 <= y1, (x0, y0, x1, y1)
        assert x1 - x0 <= 168 + 8 and y1 - y0 <= 168 + 8, "zoomed: the fovea, not the whole image"
        assert (x0, y0) == (112, -38), "around the new ahead_px, not the image centre (72, 32)"


def test_the_fovea_is_drawn_where_and_as_large_as_the_features_service_says():
    """`--set features.fovea_px=...` must move the box, the glyphs and the zoom: the viewer states no fovea size
    of its own. Before the features say, the box is their config's default (168 of 240 rows) scaled to the
    frame; after, each EdgeFeatures' `fovea_box_px`."""
    with loopback() as net:
        viewer = ViewerService(ViewerService.config_cls(bus=net.bus_config, serve=False), net.bus("viewer"))
        viewer.setup()
        viewer.rec = _Spy()
        img = np.zeros((480, 640, 3), np.uint8).tobytes()
        viewer._camera(CameraFrame(stamp=Stamp(0, 0.0), width=640, height=480, encoding="rgb8", data=img))
        box = viewer.rec.last["camera/fovea"]
        assert box.half_sizes.as_arrow_array().to_pylist()[0] == [168, 168], "the default fovea, at twice the size"
        values = np.zeros(196)
        values[4 * (3 * 7 + 3) + 2] = 0.04  # the centre field's vertical bar
        viewer._edges(EdgeFeatures(stamp=Stamp(1, 1.0), values=values.tolist(), fovea_box_px=(60.0, 40.0, 140.0)))
        box = viewer.rec.last["camera/fovea"]
        assert box.centers.as_arrow_array().to_pylist()[0] == [130, 110]
        assert box.half_sizes.as_arrow_array().to_pylist()[0] == [70, 70]
        (x0, _), (x1, _) = viewer.rec.last["camera/features/edges"].strips.as_arrow_array().to_pylist()[0]
        assert abs(x0 - x1) < 1e-3 and abs(x0 - (60 + 70)) < 1e-3, "the bar at the centre of the said fovea"
        zx0, zy0, zx1, zy1 = _shown_in_image(viewer.panels.layout(), viewer.rec.last[ZOOM])
        assert zx0 <= 60 and zy0 <= 40 and 200 <= zx1 and 180 <= zy1, (zx0, zy0, zx1, zy1)
        assert zx1 - zx0 < 140 * (ZOOM_FOVEA_PX + 9) / ZOOM_FOVEA_PX, "zoomed on the said fovea, its margin"


def test_the_flush_period_is_a_setting_and_a_bad_one_is_named():
    from deixis_viewer.settings import ViewerConfig

    assert ViewerConfig().flush_tick_s == 1.0
    with pytest.raises(ValueError, match="flush_tick_s"):
        ViewerConfig(flush_tick_s=0.0)


def _listening_on(port: int) -> set[str]:
    """The IPv4 addresses a socket LISTENs on at `port` (from /proc/net/tcp: no tool needed)."""
    out = set()
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        addr, hexport = local.split(":")
        if state == "0A" and int(hexport, 16) == port:
            out.add(".".join(str(int(addr[i:i + 2], 16)) for i in (6, 4, 2, 0)))
    return out


def test_the_data_port_and_the_page_bind_loopback_by_default():
    """The data port re-serves everything the viewer sees with no authentication, and the page is the way to it:
    by default only this machine reaches either (compose asks for 0.0.0.0 inside its container and publishes both
    on the host's loopback). Both come from the viewer's Rerun server child, which is gone once the viewer stops."""
    from deixis_viewer.settings import ViewerConfig

    assert ViewerConfig().bind_ip == "127.0.0.1"
    with loopback() as net:
        grpc, web = free_port(), free_port()
        with running(ViewerService, net.bus("viewer"), grpc_port=grpc, web_port=web) as viewer:
            wait_for(lambda: _listening_on(grpc) and _listening_on(web), 10, what="the data port and page listening")
            assert _listening_on(grpc) == {"127.0.0.1"}
            assert _listening_on(web) == {"127.0.0.1"}
            assert viewer.url is not None and "127.0.0.1" in viewer.url
            assert viewer.web_url is not None and viewer.web_url.startswith(f"http://127.0.0.1:{web}/")
            child = viewer.server.pid
            assert child is not None and viewer.info()["server_pid"] == child
        assert not _listening_on(grpc) and not _listening_on(web)
        assert _state(child) == "gone"


def test_the_bind_address_moves_the_page_too():
    """`--bind-ip` is one address for both ports (compose gives 0.0.0.0 inside the container)."""
    with loopback() as net:
        grpc, web = free_port(), free_port()
        with running(ViewerService, net.bus("viewer"), grpc_port=grpc, web_port=web, bind_ip="0.0.0.0") as viewer:
            wait_for(lambda: _listening_on(grpc) and _listening_on(web), 10, what="the data port and page listening")
            assert _listening_on(grpc) == {"0.0.0.0"} and _listening_on(web) == {"0.0.0.0"}
            assert viewer.url == f"rerun+http://127.0.0.1:{grpc}/proxy"  # what a browser on this machine dials


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/status").read_text().split("State:", 1)[1].split("\n", 1)[0]
    except (OSError, IndexError):
        return "gone"


@pytest.mark.system
def test_a_sigkilled_viewer_takes_its_rerun_server_with_it_and_its_successor_serves_on_the_same_ports():
    """The page and the data come from a child of the viewer: a viewer killed with no chance to stop it must not
    leave that child holding the ports (the parent-death signal, server.py), and the viewer started at once in
    its place (as `deixis up` promotes a spare) serves on the same ports, not refused as if another held them."""
    import os
    import signal
    import subprocess
    import sys

    def viewer_process(endpoint: str, grpc: int, web: int) -> subprocess.Popen:
        exe = Path(sys.executable).with_name("deixis")
        return subprocess.Popen([str(exe), "service", "viewer", "--bus.connect", endpoint, "--grpc-port", str(grpc),
                                 "--web-port", str(web)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    with loopback() as net:
        grpc, web = free_port(), free_port()
        first = viewer_process(net.endpoint, grpc, web)
        second = None
        try:
            wait_for(lambda: _listening_on(grpc) and _listening_on(web) and len(_children(first.pid)) == 1, 60,
                     interval_s=0.1, what="the viewer's ports listening")
            (server,) = _children(first.pid)
            os.kill(first.pid, signal.SIGKILL)
            first.wait(10)
            second = viewer_process(net.endpoint, grpc, web)
            wait_for(lambda: _state(server) == "gone", 10, interval_s=0.1, what="the first Rerun server gone")
            wait_for(lambda: len(_children(second.pid)) == 1 and _listening_on(grpc) and _listening_on(web), 60,
                     interval_s=0.1, what="the successor serving on the same ports")
            assert second.poll() is None, f"the successor exited with {second.returncode}"
        finally:
            for proc in (first, second):
                if proc is not None and proc.poll() is None:
                    proc.kill()
                    proc.wait(10)


def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    out.append(int(entry.name))
            except (OSError, IndexError, ValueError):
                continue
    return out
