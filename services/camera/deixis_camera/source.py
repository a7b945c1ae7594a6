"""A source of RGB frames through OpenCV's VideoCapture: a video file, a webcam index or a stream URL.

Why a class apart from the service: opening, resizing, colour order and end-of-file looping are what differ
between a file and a live camera, and they test without any bus. Frames come out as (H, W, 3) uint8 RGB at the
configured size (OpenCV reads BGR; INTER_AREA when shrinking, linear when enlarging).
"""

from __future__ import annotations

import logging
from pathlib import Path

import cv2
import numpy as np

log = logging.getLogger("deixis.camera.source")


def parse_source(text: str) -> int | str:
    """A webcam index ("0", "1", ...) as an int; a path or URL as given. Raise ValueError for a missing file."""
    text = str(text).strip()
    if not text:
        raise ValueError("source is empty: give a video file, a webcam index (0) or a stream URL")
    if text.isdigit():
        return int(text)
    if "://" not in text and not Path(text).expanduser().is_file():
        raise ValueError(f"source {text!r}: no such video file (for a webcam give its index, for a stream a URL)")
    return str(Path(text).expanduser()) if "://" not in text else text


class VideoSource:
    """Frames of one source, resized; `read()` gives the next frame or None (end of file, or a dropped stream)."""

    def __init__(self, source: str, width: int, height: int, loop: bool = False) -> None:
        if width <= 0 or height <= 0:
            raise ValueError(f"width and height must be > 0, got {width}x{height}")
        self.spec = parse_source(source)
        self.width, self.height, self.loop = width, height, loop
        self.is_file = isinstance(self.spec, str) and "://" not in self.spec
        self._cap: cv2.VideoCapture | None = None
        self.frames_read = 0
        self.loops = 0

    def open(self) -> bool:
        """Open (or reopen) the source; False if OpenCV cannot."""
        self.close()
        cap = cv2.VideoCapture(self.spec)
        if not cap.isOpened():
            cap.release()
            return False
        self._cap = cap
        return True

    @property
    def opened(self) -> bool:
        return self._cap is not None

    @property
    def fps(self) -> float:
        """The source's own frame rate, 0 when it does not say."""
        if self._cap is None:
            return 0.0
        fps = float(self._cap.get(cv2.CAP_PROP_FPS))
        return fps if np.isfinite(fps) and 0 < fps < 1000 else 0.0

    def read(self) -> np.ndarray | None:
        """The next frame as RGB at width x height; at a file's end, the first again when looping, else None."""
        if self._cap is None:
            return None
        ok, bgr = self._cap.read()
        if not ok and self.is_file and self.loop and self.frames_read > 0:
            self.loops += 1
            if not self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0) or not (got := self._cap.read())[0]:
                self.open()  # some containers do not seek; reopening always starts at frame 0
                got = self._cap.read() if self._cap is not None else (False, None)
            ok, bgr = got
        if not ok or bgr is None:
            return None
        self.frames_read += 1
        return self.to_rgb(bgr)

    def to_rgb(self, bgr: np.ndarray) -> np.ndarray:
        if bgr.ndim == 2:
            bgr = cv2.cvtColor(bgr, cv2.COLOR_GRAY2BGR)
        h, w = bgr.shape[:2]
        if (w, h) != (self.width, self.height):
            shrink = w > self.width or h > self.height
            bgr = cv2.resize(bgr, (self.width, self.height),
                             interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None
