"""The "convolved" noise's smoothing in one compiled loop (numba), per block on the noise thread.

Why compiled: 17 taps in space cost a few µs a step in one loop over the block; numpy's same sums (convolved.
smooth_noise_numpy, the fallback where numba is missing) are the same IEEE operations in the same order, so the
same bits, slower. Compiled on first use and cached on disk (`cache=True`).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def smooth_noise(raw: np.ndarray, out: np.ndarray, s0: int, n: int,
                 taps: np.ndarray) -> None:  # pragma: no cover - compiled
    """Per trial, step and field f: out[..., s0 + f·n + i] = Σ_k taps[f, k]·raw[..., s0 + f·n + i + k − h], k
    ascending from 0, over the raw samples inside the field (zero-padded, linear convolution; h = K // 2)."""
    F, K = taps.shape
    h = K // 2
    for b in range(raw.shape[0]):
        for j in range(raw.shape[1]):
            for f in range(F):
                o = s0 + f * n
                x, y, g = raw[b, j, o:o + n], out[b, j, o:o + n], taps[f]
                for i in range(n):
                    y[i] = 0.0
                for k in range(K):
                    d = k - h
                    lo, hi = max(0, -d), min(n, n - d)
                    _axpy(y[lo:hi], g[k], x[lo + d:hi + d])


@njit(cache=True, nogil=True, inline="always")
def _axpy(y: np.ndarray, c: float, x: np.ndarray) -> None:  # pragma: no cover - compiled
    for i in range(y.size):
        y[i] += c * x[i]
