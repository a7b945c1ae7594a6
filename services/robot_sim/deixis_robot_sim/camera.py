"""The eye camera as a pinhole: world points to pixels, pixels to world rays, and image-plane angles.

Why here and not in MuJoCo calls scattered around: the scene placement (a ball put at an image angle), the
ground truth (the pointed angle from the fingertip to the projected target) and the motor control (a point on
the image semicircle becomes a scene point to fixate) must all use one and the same projection, the one
MuJoCo renders with.

Conventions: pixel coordinates are (x right, y down) in pixel-index units, so the centre of pixel (col, row)
is (col, row) and the image centre is ((W-1)/2, (H-1)/2), which is what a centroid of pixel indices gives.
Image-plane angles are measured around the image centre with y up (proto/'s convention): the lower half of
the image, where the table is, is ]-pi, 0[.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

REF_HEIGHT = 240.0


@dataclass(frozen=True)
class Pinhole:
    """A camera pose (position, world-from-camera rotation with MuJoCo's axes) and its intrinsics.

    MuJoCo cameras look along their local -z with x to the image right and y to the image top.
    """

    pos: np.ndarray
    rot: np.ndarray
    width: int
    height: int
    fovy_deg: float

    @property
    def focal_px(self) -> float:
        return (self.height / 2.0) / math.tan(math.radians(self.fovy_deg) / 2.0)

    @property
    def ref_scale(self) -> float:
        """Pixels of this image per reference pixel: scenario and motor distances are written for a 240-px-high
        image (the paper's 320x240) and scale with the height, so a scene looks the same at any resolution."""
        return self.height / REF_HEIGHT

    @property
    def centre_px(self) -> tuple[float, float]:
        return ((self.width - 1) / 2.0, (self.height - 1) / 2.0)

    @property
    def gaze(self) -> np.ndarray:
        """The optical axis in world coordinates (unit)."""
        return -self.rot[:, 2]

    def project(self, point: np.ndarray) -> tuple[float, float] | None:
        """Pixel of a world point, or None if it lies behind the camera."""
        c = self.rot.T @ (np.asarray(point, dtype=float) - self.pos)
        depth = -c[2]
        if depth <= 1e-9:
            return None
        f = self.focal_px
        cx, cy = self.centre_px
        return (cx + f * c[0] / depth, cy - f * c[1] / depth)

    def ray(self, px: tuple[float, float]) -> np.ndarray:
        """Unit world direction of the ray through pixel `px`."""
        f = self.focal_px
        cx, cy = self.centre_px
        d_cam = np.array([(px[0] - cx) / f, -(px[1] - cy) / f, -1.0])
        d = self.rot @ d_cam
        return d / np.linalg.norm(d)

    def hit_plane_z(self, px: tuple[float, float], z: float) -> np.ndarray:
        """Where the ray through `px` meets the horizontal plane at height `z`; ValueError if it never does."""
        d = self.ray(px)
        if d[2] > -1e-6 or self.pos[2] <= z:
            raise ValueError(f"pixel {px} does not look down onto the plane z = {z:.3f} m")
        s = (z - self.pos[2]) / d[2]
        return self.pos + s * d


def px_at_angle(centre: tuple[float, float], angle_rad: float, radius_px: float) -> tuple[float, float]:
    """The pixel `radius_px` from the image centre in direction `angle_rad` (y up)."""
    return (centre[0] + radius_px * math.cos(angle_rad), centre[1] - radius_px * math.sin(angle_rad))


def image_angle(origin: tuple[float, float], to: tuple[float, float]) -> float:
    """The image-plane angle (y up) of the vector from pixel `origin` to pixel `to`, in ]-pi, pi]."""
    return math.atan2(-(to[1] - origin[1]), to[0] - origin[0])


def angle_between_deg(a: np.ndarray, b: np.ndarray) -> float:
    """The angle between two 3-D vectors, in degrees."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    c = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))
