"""The base of every stage that answers camera frames: newest-only intake, rejection and fault handling.

Why a base: perception and features (and any stage a user adds) share the same loop: take the newest frame,
turn it into an RGB array the stage accepts, answer it, and when the frame does not fit (size, encoding) count
it, log it rate-limited and go on; when answering raises, count it, log it and go on. A subclass says what it
accepts (`accepts`) and answers one frame (`answer`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from deixis_proto import CAMERA, CameraFrame

from .frames import FrameRejected, frame_to_rgb
from .service import Service


class FrameService(Service):
    """Answers each camera frame it takes; a slow stage skips to the newest frame rather than queue them."""

    def accepts(self) -> tuple[int | None, int | None, tuple[str, ...]]:
        """(width, height, encodings) accepted; None accepts any size."""
        return None, None, ("rgb8", "bgr8")

    def answer(self, frame: CameraFrame, rgb: np.ndarray) -> None:
        """Publish this stage's answer to one accepted frame, stamped with `frame.stamp`."""
        raise NotImplementedError

    def on_skip(self, frame: CameraFrame) -> None:
        """Called when a frame was rejected or failed (e.g. to forget state that assumed a continuous stream)."""

    def setup(self) -> None:
        self.frames = self.bus.mailbox(CAMERA)
        self.camera_key = self.bus.key(CAMERA)
        self.processed = 0
        self.rejected = 0

    def run(self) -> None:
        while not self.stopping.is_set():
            frame = self.frames.get(timeout_s=0.1)
            if frame is not None:
                self.take(frame)

    def take(self, frame: CameraFrame) -> None:
        """Answer one frame, or count and log why not; never raises."""
        width, height, encodings = self.accepts()
        try:
            rgb = frame_to_rgb(frame, width, height, encodings)
        except FrameRejected as e:
            self.rejected += 1
            self.bus.counters.add(self.camera_key, "rejected")
            self.bus.rejections.warning(f"{self.camera_key}:{e.reason}", f"rejected: {e}")
            self.on_skip(frame)
            return
        try:
            self.answer(frame, rgb)
            self.processed += 1
        except Exception:  # a bug on one frame must not take the service down
            self.bus.counters.add(self.camera_key, "errors")
            self.log.exception("frame %d failed; going on", frame.stamp.seq)
            self.on_skip(frame)

    def info(self) -> dict[str, Any]:
        return {**super().info(), "frames_processed": self.processed, "frames_rejected": self.rejected}
