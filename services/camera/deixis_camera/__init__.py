"""deixis_camera: camera frames from a real video file, webcam or stream, and the frame <-> numpy helpers."""

from .frames import FrameRejected, frame_to_rgb, rgb_to_frame

__all__ = ["FrameRejected", "frame_to_rgb", "rgb_to_frame"]
