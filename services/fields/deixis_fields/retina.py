"""The retina's geometry: a 2-D retinotopic grid (azimuth × elevation in degrees), its kernels and patterns.

Why a grid of its own: the paper's space is the polar angle around the image centre, so its fovea is a
direction (−π/2) and an object straight below the gaze is "fixated" at any distance. Here a position is where
the object is seen, in degrees of visual angle from the line of sight (x: azimuth, right positive; y:
elevation, up positive), and the fovea is a disk of small eccentricity around (0, 0): every radial pattern
(the foveal mask, the fixation and gaze-change patterns, the fovea's weighting) is a function of the
eccentricity e = √(x² + y²) alone, so nothing depends on the direction an object is in.

Every isotropic Gaussian kernel is separable, exp(−(dx² + dy²)/2σ²) = g(dx)·g(dy), and the sum-normalized
2-D kernel is the outer product of the sum-normalized 1-D one, so a 2-D convolution is two 1-D passes with
a fixed order of sums (retina_step.py). Everything here is built once per parameter or stimulus set, from
kernels.exp (the C library's exp, not numpy's CPU-dispatched one) and elementwise IEEE operations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import kernels
from .spec import SpecError
from .spec.model import Space

# robot_sim's camera (scene.xml `left_eye`: fovy 50°, 320 × 240 px): its focal length in pixels, what turns an
# image position into degrees of visual angle (retina.toml's space spans this camera's field of view)
CAMERA_FOVY_DEG = 50.0
CAMERA_HEIGHT_PX = 240
FOCAL_PX = (CAMERA_HEIGHT_PX / 2.0) / math.tan(math.radians(CAMERA_FOVY_DEG) / 2.0)


def image_to_degrees(dx_px: float, dy_up_px: float, focal_px: float = FOCAL_PX) -> tuple[float, float]:
    """An image position relative to the image centre (pixels, y up) as (azimuth, elevation) in degrees:
    atan(px / f) per axis, the pinhole's angle of that pixel from the optical axis along each image axis."""
    return math.degrees(math.atan2(dx_px, focal_px)), math.degrees(math.atan2(dy_up_px, focal_px))


def polar_to_degrees(angle: float, radius_px: float, focal_px: float = FOCAL_PX) -> tuple[float, float]:
    """The paper's way of placing a thing (an image angle around the centre and a distance in pixels)."""
    return image_to_degrees(radius_px * math.cos(angle), radius_px * math.sin(angle), focal_px)


@dataclass(frozen=True)
class Grid:
    """The sampled 2-D space: nx × ny samples over [x0, x1] × [y0, y1], the same spacing on both axes."""

    nx: int
    ny: int
    x0: float
    x1: float
    y0: float
    y1: float

    @classmethod
    def of(cls, space: Space, where: str = "space") -> Grid:
        if not space.samples_y:
            raise SpecError(f"{where}: a retina model needs a 2-D space (samples_y)")
        grid = cls(space.samples, space.samples_y, space.min, space.max, space.min_y, space.max_y)
        if not (grid.x0 < grid.x1 and grid.y0 < grid.y1):
            raise SpecError(f"{where}: min must be < max and min_y < max_y")
        if not math.isclose(grid.step, (grid.y1 - grid.y0) / (grid.ny - 1), rel_tol=1e-9):
            raise SpecError(f"{where}: both dimensions need the same spacing (isotropic kernels), got "
                            f"{grid.step:g} and {(grid.y1 - grid.y0) / (grid.ny - 1):g}")
        return grid

    @property
    def step(self) -> float:
        """Model units (degrees) per sample."""
        return (self.x1 - self.x0) / (self.nx - 1)

    @property
    def size(self) -> int:
        return self.nx * self.ny

    @property
    def xs(self) -> np.ndarray:
        return np.linspace(self.x0, self.x1, self.nx)

    @property
    def ys(self) -> np.ndarray:
        return np.linspace(self.y0, self.y1, self.ny)

    def index(self, x: float, y: float) -> tuple[float, float]:
        """Fractional (column, row) sample indices of a position in model coordinates."""
        return (x - self.x0) / self.step, (y - self.y0) / self.step

    def _offsets(self, x: float, y: float) -> tuple[np.ndarray, np.ndarray]:
        """Each sample's (dx, dy) from a position, in samples, shape (ny, nx)."""
        cx, cy = self.index(x, y)
        dx = np.arange(self.nx, dtype=np.float64)[None, :] - cx
        dy = np.arange(self.ny, dtype=np.float64)[:, None] - cy
        return np.broadcast_to(dx, (self.ny, self.nx)).copy(), np.broadcast_to(dy, (self.ny, self.nx)).copy()

    def eccentricity2(self) -> np.ndarray:
        """Each sample's squared distance from the fovea (0, 0), in samples²."""
        dx, dy = self._offsets(0.0, 0.0)
        return dx * dx + dy * dy

    def radial(self, offset: float, amplitude: float, sigma: float) -> np.ndarray:
        """offset + amplitude·exp(−e²/2σ²) over the grid: a disk-shaped pattern around the fovea."""
        if sigma <= 0 or amplitude == 0:
            return np.full((self.ny, self.nx), float(offset))
        return offset + amplitude * kernels.exp(-0.5 * self.eccentricity2() / (sigma * sigma))

    def foveal_mask(self, sigma: float) -> np.ndarray:
        """S = 1 − exp(−e²/2σ²): IOWA's foveal suppression mask, a function of the eccentricity alone."""
        return 1.0 - kernels.exp(-0.5 * self.eccentricity2() / (sigma * sigma))

    def gauss(self, x: float, y: float, amplitude: float, sigma: float) -> np.ndarray:
        """An un-normalized 2-D Gaussian of height `amplitude` at (x, y) (an object where it is seen)."""
        dx, dy = self._offsets(x, y)
        if sigma <= 0:
            return np.where((np.abs(dx) < 0.5) & (np.abs(dy) < 0.5), amplitude, 0.0)
        return amplitude * kernels.exp(-0.5 * (dx * dx + dy * dy) / (sigma * sigma))

    def ray(self, x: float, y: float, direction: float, amplitude: float, sigma: float) -> np.ndarray:
        """A ray from (x, y) in image angle `direction`: amplitude·exp(−d²/2σ²) with d the distance from the
        half-line (so its cross-section is a Gaussian of width σ and its start is rounded by the same one)."""
        dx, dy = self._offsets(x, y)
        ux, uy = math.cos(direction), math.sin(direction)
        along = dx * ux + dy * uy
        across = dx * uy - dy * ux
        d2 = across * across + np.where(along < 0.0, along * along, 0.0)
        if sigma <= 0:
            return np.where(d2 < 0.25, amplitude, 0.0)
        return amplitude * kernels.exp(-0.5 * d2 / (sigma * sigma))


def gauss_taps(sigma: float, support: int | None = None) -> np.ndarray:
    """The 1-D sum-normalized Gaussian whose outer product with itself is the 2-D sum-normalized one
    (support default round(4σ), IOWA's kernel width multiplier)."""
    return kernels.gauss_normalized(sigma, kernels.support_of(sigma) if support is None else support)
