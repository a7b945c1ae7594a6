"""The "convolved" noise (the default, every published result): D white normals per step, the smoothed fields'
parts convolved with G_σq's taps in space.
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from .block import BlockNoise, Smoothed


class ConvolvedNoise(BlockNoise):
    """The first method: D float64 white normals per step; smoothed fields get q·√Δt·(G_σq ∗ ξ) directly.

    The smoothing is the zero-padded linear convolution with the 2·round(4σ_q) + 1 taps (17 for σ_q = 2), the
    amplitude folded into the taps, in one compiled loop per block (compiled.smooth_noise; without numba
    the same sums in the same order by numpy, slower). Why not an FFT of the block, as before: 17 taps cost a
    few µs a step, the transforms twice that, and pocketfft on this thread slowed the integrating thread's own
    transforms by a fifth (a process of its own did not: contention inside the one process).
    """

    method = "convolved"

    def __init__(self, rngs: list[np.random.Generator], D: int, dtype: type, prefetch: bool = True,
                 lookahead: int | None = None) -> None:
        super().__init__(rngs, D, dtype, prefetch, lookahead)
        self.white_runs = [slice(0, D)]  # the white units as runs of adjacent ones (slices, not a fancy index)
        self.smooth: list[tuple[int, int, np.ndarray]] = []  # runs of fields: first unit, size n, taps × q

    def _layout(self, smoothed: Smoothed) -> None:
        """Runs of adjacent fields of one size and kernel width share one loop, each field's q in its taps."""
        white = np.ones(self.D, bool)
        runs: list[tuple[int, int, list[np.ndarray]]] = []
        for sl, g in sorted(smoothed, key=lambda p: p[0].start):
            white[sl] = False
            n, taps = sl.stop - sl.start, g * float(self.amp[sl.start])
            s0, n0, prev = runs[-1] if runs else (0, 0, [])
            if runs and s0 + n0 * len(prev) == sl.start and n0 == n and prev[0].size == taps.size:
                prev.append(taps)
            else:
                runs.append((sl.start, n, [taps]))
        edges = np.flatnonzero(np.diff(np.r_[0, white.astype(np.int8), 0]))  # white runs' starts and stops
        self.white_runs = [slice(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]
        self.smooth = [(s0, n, np.array(taps, self.dtype)) for s0, n, taps in runs]

    def _derive(self, raw: np.ndarray, out: np.ndarray) -> None:
        """out = q·√Δt · (G ∗ raw) for smoothed fields, q·√Δt · raw elsewhere."""
        for st in self.white_runs:
            np.multiply(raw[..., st], self.amp[st], out=out[..., st])
        compiled = _compiled_smooth()
        for s0, n, taps in self.smooth:
            if compiled is not None:
                compiled(raw, out, s0, n, taps)
            else:
                smooth_noise_numpy(raw, out, s0, n, taps)


def smooth_noise_numpy(raw: np.ndarray, out: np.ndarray, s0: int, n: int, taps: np.ndarray) -> None:
    """compiled.smooth_noise by numpy: per field, y = 0, then y[i] += taps[k]·x[i + k − h], k ascending."""
    K = taps.shape[1]
    h = K // 2
    for f in range(taps.shape[0]):
        x, y = raw[..., s0 + f * n:s0 + (f + 1) * n], out[..., s0 + f * n:s0 + (f + 1) * n]
        y[...] = 0.0
        for k in range(K):
            d = k - h
            lo, hi = max(0, -d), min(n, n - d)
            y[..., lo:hi] += taps[f, k] * x[..., lo + d:hi + d]


def _compiled_smooth() -> Any:
    """compiled.smooth_noise (numba, compiled on first use), or None where numba cannot be imported (the numpy
    sums, the same bits)."""
    global _SMOOTH
    if _SMOOTH is False:
        try:
            _SMOOTH = importlib.import_module(f"{__package__}.compiled").smooth_noise
        except Exception:  # pragma: no cover - numba missing or its cache unusable: the numpy sums, same bits
            _SMOOTH = None
    return _SMOOTH


_SMOOTH: Any = False
