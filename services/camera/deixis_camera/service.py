"""The camera service: a real video file, webcam or stream on the camera key, in place of robot_sim's eye.

Why it can stand in: every consumer knows only the key `camera/left` and the CameraFrame message, so
this service publishes exactly that, resized to the configured size and stamped: `seq` counts published frames
from 0 (it keeps counting through loops, so consumers see no gap), `sim_time_s` is seq / rate when the rate is
known (a file's fps, or `rate_hz`), else the seconds since the first frame of a live source.

Pacing: `rate_hz` > 0 publishes at that rate; 0 uses the file's fps (30 when it has none) and, for a live
source, publishes each frame as it comes. A file that ends without `loop` leaves the service up and idle
(`finished` in `deixis status`); a live source that drops is reopened every `reconnect_s`. A video file is first
published once a subscriber listens (up to `wait_subscriber_s`), so a consumer starting with it sees frame 0.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, cast

from deixis_proto import CAMERA, ENCODINGS, Encoding, Stamp, new_run_id
from deixis_runtime import Service, ServiceConfig
from deixis_runtime.frames import rgb_to_frame

from .source import VideoSource, parse_source

DEFAULT_FILE_FPS = 30.0


@dataclass(frozen=True)
class CameraConfig(ServiceConfig):
    """Which source, at what size and rate."""

    source: str = field(default="0", metadata={"help": "video file path, webcam index (0, 1, ...) or stream URL"})
    width_px: int = field(default=320, metadata={"help": "published frame width (frames are resized)"})
    height_px: int = field(default=240, metadata={"help": "published frame height"})
    rate_hz: float = field(default=0.0, metadata={"help": "publish rate; 0: the file's fps, a live source's own"})
    loop: bool = field(default=False, metadata={"help": "start a video file again at its end"})
    encoding: str = field(default="rgb8", metadata={"help": "published encoding: rgb8, bgr8 or mono8"})
    camera: str = field(default="left", metadata={"help": "camera name carried in each frame"})
    reconnect_s: float = field(default=1.0, metadata={"help": "wait before reopening a live source that dropped"})
    wait_subscriber_s: float = field(
        default=5.0, metadata={"help": "a video file waits up to this long for a subscriber before frame 0"}
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        parse_source(self.source)
        if not (0 < self.width_px <= 8192 and 0 < self.height_px <= 8192):
            raise ValueError(f"width_px x height_px must be within 1..8192, got {self.width_px}x{self.height_px}")
        if not (self.rate_hz >= 0 and self.rate_hz < 1000):
            raise ValueError(f"rate_hz must lie in [0, 1000), got {self.rate_hz}")
        if self.encoding not in ENCODINGS:
            raise ValueError(f"encoding must be one of {', '.join(ENCODINGS)}, got {self.encoding!r}")
        if self.reconnect_s <= 0 or self.wait_subscriber_s < 0:
            raise ValueError("reconnect_s must be > 0 and wait_subscriber_s >= 0")


class CameraService(Service):
    """VideoCapture -> CAMERA, resized, stamped, paced."""

    name = "camera"
    config_cls = CameraConfig
    publishes = (CAMERA,)  # in place of robot_sim's camera
    config: CameraConfig

    def setup(self) -> None:
        cfg = self.config
        self.source = VideoSource(cfg.source, cfg.width_px, cfg.height_px, cfg.loop)
        self.out = self.bus.publisher(CAMERA)
        self.seq = 0
        self.run_id = new_run_id()
        self.finished = False
        if not self.source.open():
            if self.source.is_file:
                raise ValueError(f"cannot read {cfg.source!r} as a video (OpenCV VideoCapture failed)")
            self.log.error("cannot open %r yet; retrying every %.1f s", cfg.source, cfg.reconnect_s)
        fps = self.source.fps
        self.rate_hz = cfg.rate_hz or ((fps or DEFAULT_FILE_FPS) if self.source.is_file else 0.0)
        self.log.info("%r (%s fps) -> %dx%d %s at %s", cfg.source, fps or "?", cfg.width_px,
                      cfg.height_px, cfg.encoding, f"{self.rate_hz:g} Hz" if self.rate_hz else "the source's rate")

    def run(self) -> None:
        cfg = self.config
        if self.source.is_file and cfg.wait_subscriber_s > 0:
            deadline = time.monotonic() + cfg.wait_subscriber_s
            while not self.out.matched and time.monotonic() < deadline and not self.stopping.wait(0.02):
                pass
        period = 1.0 / self.rate_hz if self.rate_hz else 0.0
        t0 = next_t = time.monotonic()
        while not self.stopping.is_set():
            rgb = self.source.read()
            if rgb is None:
                if self.source.is_file:
                    self.finished = True
                    self.log.info("end of %r after %d frames; idle", cfg.source, self.seq)
                    self.stopping.wait()
                    return
                self.log.warning("%r gave no frame; reopening in %.1f s", cfg.source, cfg.reconnect_s)
                if not self.stopping.wait(cfg.reconnect_s):
                    self.source.open()
                next_t = time.monotonic()
                continue
            t_s = self.seq * period if period else time.monotonic() - t0
            stamp = Stamp(seq=self.seq, sim_time_s=t_s, run=self.run_id)
            # __post_init__ checked encoding against ENCODINGS; a str field keeps the config's own error message
            self.out.put(rgb_to_frame(rgb, stamp, cfg.camera, cast(Encoding, cfg.encoding)))
            self.seq += 1
            if period:
                next_t += period
                delay = next_t - time.monotonic()
                if delay < -period:  # fell behind (slow decode): drop the backlog, keep the rate from here
                    next_t = time.monotonic()
                elif delay > 0:
                    self.stopping.wait(delay)

    def teardown(self) -> None:
        self.source.close()

    def info(self) -> dict[str, Any]:
        return {**super().info(), "source": self.config.source, "frames_published": self.seq,
                "loops": self.source.loops, "rate_hz": self.rate_hz, "finished": self.finished}
