"""What the retina engine draws into its fields: the stimuli's patterns, and a field's state shifted by a saccade.

Why here, apart from the engine: these are the two places where a 2-D model's positions meet its samples. An
object is a 2-D Gaussian where it is seen; a pointing estimate is a ray from the hand in the pointed direction
(retina.Grid.ray), so the pointed object is where the ray crosses the perception field's peak. A saccade moves
everything seen by minus its vector, so remapping a field is a shift of its state (Schneegans & Schöner 2012's
shifting account, applied to the fields that hold what was seen).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .spec import SpecError, Stimulus
from .spec.model import BoxInput, GaussInput, LevelInput, RayInput

if TYPE_CHECKING:
    from .retina_engine import RetinaEngine


def draw(eng: RetinaEngine, stimuli: Sequence[Stimulus]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The stimuli summed per element: (fields' fixed, fields' saccade-gated, nodes' fixed, nodes' gated)."""
    g, F, N = eng.grid, len(eng.fields), len(eng.nodes)
    fixedF, suppF = np.zeros((F, g.ny, g.nx)), np.zeros((F, g.ny, g.nx))
    fixedN, suppN = np.zeros(N), np.zeros(N)
    for s in stimuli:
        if s.input not in eng.inputs_spec:
            raise SpecError(f"{eng.spec.source}: unknown input {s.input!r} (known: {', '.join(eng.inputs_spec)})")
        c = eng.inputs_spec[s.input]
        if c.target in eng.nodes:
            level = s.amplitude * (c.amplitude if isinstance(c, GaussInput | RayInput) else 1.0)
            (suppN if c.suppress_in_saccade else fixedN)[eng.nodes.index(c.target)] += level
            continue
        if isinstance(c, LevelInput):
            pat = np.full((g.ny, g.nx), float(s.amplitude))
        elif isinstance(c, GaussInput):
            pat = g.gauss(s.position, s.y, s.amplitude * c.amplitude, c.sigma)
        elif isinstance(c, RayInput):
            pat = g.ray(s.position, s.y, s.direction, s.amplitude * c.amplitude, c.sigma)
        elif isinstance(c, BoxInput):
            raise SpecError(f"{eng.spec.source}: inputs.{s.input}: a box input is 1-D (use a gauss in 2-D)")
        else:
            raise SpecError(f"{eng.spec.source}: cannot draw a {c.SHAPE!r} input")
        (suppF if c.suppress_in_saccade else fixedF)[eng.fields.index(c.target)] += pat
    return fixedF, suppF, fixedN, suppN


def shifted(a: np.ndarray, sx: float, sy: float, fill: float) -> np.ndarray:
    """out(q) = a(q + (sx, sy)) in samples (x along columns, y along rows), bilinear between samples; `fill`
    where q + (sx, sy) lies outside the grid (what comes into view is at rest)."""
    ny, nx = a.shape
    fx, fy = math.floor(sx), math.floor(sy)
    wx, wy = sx - fx, sy - fy

    def take(ox: int, oy: int) -> np.ndarray:
        """a shifted by whole samples (ox, oy), `fill` outside."""
        out = np.full_like(a, fill)
        x0, x1 = max(0, -ox), min(nx, nx - ox)
        y0, y1 = max(0, -oy), min(ny, ny - oy)
        if x0 < x1 and y0 < y1:
            out[y0:y1, x0:x1] = a[y0 + oy:y1 + oy, x0 + ox:x1 + ox]
        return out

    top = take(fx, fy) * (1.0 - wx) + take(fx + 1, fy) * wx
    bottom = take(fx, fy + 1) * (1.0 - wx) + take(fx + 1, fy + 1) * wx
    return top * (1.0 - wy) + bottom * wy
