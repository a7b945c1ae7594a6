"""The camera service on a real video file that the test writes with OpenCV (MJPG in .avi), through a real
loopback Zenoh router: frames arrive resized, in RGB order, stamped in sequence, at the file's rate, looping."""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from deixis_camera.service import CameraConfig, CameraService
from deixis_camera.source import VideoSource, parse_source
from deixis_proto import CAMERA
from deixis_runtime.config import ConfigError, load_config
from deixis_runtime.frames import frame_to_rgb
from deixis_runtime.testing import Recorder, loopback, running, wait_for


def write_video(path: Path, n: int, fps: float = 20.0, size: tuple[int, int] = (640, 480)) -> Path:
    """Frame i: dark grey, a red square top-left (BGR red), a white bar whose x is 40 + 20 * i (at 640 px)."""
    w, h = size
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (w, h))
    assert vw.isOpened(), "OpenCV cannot write MJPG/avi here"
    for i in range(n):
        img = np.full((h, w, 3), 40, np.uint8)
        img[20:120, 20:120] = (0, 0, 255)  # BGR: red
        x = 40 + 20 * i
        img[200:400, x:x + 30] = 255
        vw.write(img)
    vw.release()
    return path


def bar_x(rgb: np.ndarray) -> float:
    """Centre column of the white bar in a 320x240 frame (it spans rows 100..200 there)."""
    cols = np.flatnonzero(rgb[150, :, 1] > 200)
    return float(cols.mean())


def test_source_reads_resizes_and_orders_rgb(tmp_path: Path) -> None:
    path = write_video(tmp_path / "clip.avi", 6)
    src = VideoSource(str(path), 320, 240)
    assert src.open() and src.fps == pytest.approx(20.0)
    frames = [src.read() for _ in range(7)]
    assert frames[-1] is None and all(f is not None and f.shape == (240, 320, 3) for f in frames[:6])
    r, g, b = frames[0][35, 35].astype(int)
    assert r > 200 and g < 60 and b < 60  # red stays red: BGR was turned into RGB
    assert [round(bar_x(f)) for f in frames[:6]] == [round((40 + 20 * i + 14.5) / 2) for i in range(6)]
    src.close()


def expected_x(i: int) -> float:
    """Centre of frame i's bar at 320 px (written at 640 px)."""
    return (40 + 20 * i + 14.5) / 2


def check_sequence(frames: list, n_min: int) -> list[int]:
    """Frames travel with congestion control DROP (newest-only), so a loaded machine may drop one in transit:
    the seqs seen must rise strictly, with at most a few missing; each frame's content must match its seq."""
    seqs = [f.stamp.seq for f in frames]
    assert seqs == sorted(set(seqs)) and seqs[0] <= 1 and len(seqs) >= n_min, seqs
    return seqs


def test_service_publishes_the_file(tmp_path: Path) -> None:
    path = write_video(tmp_path / "clip.avi", 10, fps=25.0)
    with loopback() as net:
        rec = Recorder(net.bus("rec"), CAMERA)
        t0 = time.monotonic()
        with running(CameraService, net.bus("camera"), source=str(path)) as svc:
            wait_for(lambda: svc.finished, timeout_s=10, what="end of file")
            elapsed = time.monotonic() - t0
            assert svc.info()["frames_published"] == 10
            wait_for(lambda: rec.messages and rec.messages[-1].stamp.seq >= 7, what="the last frames")
        assert not svc.failed
    frames = list(rec.messages)
    seqs = check_sequence(frames, n_min=8)
    assert [f.stamp.sim_time_s for f in frames] == pytest.approx([s / 25 for s in seqs])
    assert all((f.width, f.height, f.encoding, f.camera) == (320, 240, "rgb8", "left") for f in frames)
    for f in frames:  # the bar moves 20 px per frame at 640 px: 10 px at 320
        assert abs(bar_x(frame_to_rgb(f, 320, 240)) - expected_x(f.stamp.seq)) < 1.0
    assert elapsed > 9 / 25 * 0.8  # paced at the file's 25 fps, not as fast as it decodes


def test_service_loops_and_keeps_counting(tmp_path: Path) -> None:
    path = write_video(tmp_path / "short.avi", 4)
    with loopback() as net:
        rec = Recorder(net.bus("rec"), CAMERA)
        with running(CameraService, net.bus("camera"), source=str(path), loop=True, rate_hz=100,
                     width_px=160, height_px=120, encoding="bgr8") as svc:
            wait_for(lambda: rec.messages and rec.messages[-1].stamp.seq >= 12, timeout_s=10, what="3 loops")
        assert svc.source.loops >= 2 and not svc.finished
    frames = list(rec.messages)
    check_sequence(frames, n_min=10)
    assert all(f.encoding == "bgr8" and f.width == 160 for f in frames)
    for f in frames:  # seq keeps counting through the loops; the content starts over every 4 frames
        rgb = frame_to_rgb(f, 160, 120)
        cols = np.flatnonzero(rgb[75, :, 1] > 200)
        assert abs(cols.mean() - expected_x(f.stamp.seq % 4) / 2) < 1.0
        assert rgb[17, 17, 0] > 200 and rgb[17, 17, 2] < 60  # red still red through bgr8


def test_bad_sources_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no such video file"):
        load_config(CameraConfig, ["--source", str(tmp_path / "missing.avi")], "camera", env={})
    with pytest.raises(ConfigError, match="encoding"):
        load_config(CameraConfig, ["--encoding", "yuv"], "camera", env={})
    assert parse_source("2") == 2 and parse_source("rtsp://host/stream") == "rtsp://host/stream"
    junk = tmp_path / "junk.avi"
    junk.write_bytes(b"this is not a video")
    with loopback() as net, pytest.raises(ValueError, match="cannot read"):
        with running(CameraService, net.bus("camera"), source=str(junk)):
            pass


def test_stream_url_reconnects_when_it_ends(tmp_path: Path) -> None:
    """A URL is a live source: when it stops giving frames the service reopens it and keeps counting. FFmpeg
    reads a file:// URL as a stream, which exercises that path with a real file."""
    path = write_video(tmp_path / "stream.avi", 3)
    with loopback() as net:
        rec = Recorder(net.bus("rec"), CAMERA)
        with running(CameraService, net.bus("camera"), source=path.as_uri(), rate_hz=50, reconnect_s=0.2) as svc:
            assert not svc.source.is_file
            wait_for(lambda: svc.seq >= 7, timeout_s=10, what="frames after two reconnects")
        assert not svc.failed and not svc.finished
    frames = list(rec.messages)
    check_sequence(frames, n_min=5)
    for f in frames:  # 3 frames per opening of the stream
        rgb = frame_to_rgb(f, 320, 240)
        assert abs(bar_x(rgb) - expected_x(f.stamp.seq % 3)) < 1.0
        assert f.stamp.sim_time_s == pytest.approx(f.stamp.seq / 50)
