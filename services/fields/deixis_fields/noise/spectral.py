"""Smoothed field noise synthesised from its spectral modes (noise method "spectral", selectable).

Why: a field's noise is white noise smoothed by a Gaussian of σ_q = 2 samples. Its power spectrum
|Ĝ(ω)|² ≈ exp(−σ_q²ω²) is negligible above ω ≈ 1.2 rad/sample, so the smoothed noise has far fewer degrees of
freedom than the n white normals it was made from. Drawing it as the "convolved" method does costs n normals
per field, a forward FFT, a product and an inverse FFT per field-step; here each field-step draws only the
2K + 1 float32 normals of the K + 1 modes the kernel keeps (K = 59 of 160 on the length-320 circle for σ_q =
2: 119 normals instead of 301), scales them by the kernel's amplitude spectrum and makes one inverse FFT
(in float64 into a full-length spectrum whose upper bins stay 0: pocketfft's complex64 transform and its
zero-padding of a short input were each slower here).

What is kept, exactly: the noise is Gaussian with zero mean; per unit, the variance of the convolved method
(q²·Σ_j g_{i−j}² over the n samples: the same in the interior, lower at the zero-padded edges, by a fixed
per-unit envelope); the spatial correlation is the circular one of G_σq ∗ ξ with the modes above K dropped
(they carry < NOISE_MODE_TOLERANCE = 1e-3 of the variance; the kept modes are rescaled so the variance is
exact). Not kept: the shape of the covariance at the outermost ~8 units (the envelope gives them their
variance, not the zero-padded neighbour correlation: 0.94 for unit 0 against 0.97; tests pin it).
Derivation: for x_m = (1/L)·Re Σ_k X_k e^{iω_k m} (irfft, L points) with X_0 = A_0·a_0 and X_k =
A_k·(a_k + i b_k), a, b ~ N(0, 1), Cov(x_m, x_{m+d}) = (1/L²)[A_0² + 4 Σ_k A_k² cos(ω_k d)]; the circular
smoothed noise has (1/L)[P_0 + 2 Σ_k P_k cos(ω_k d)] with P_k = Ĝ_k², so A_0 = √(L·P_0), A_k = √(L·P_k/2).
Nodes and unsmoothed fields get float32 white normals × q·√Δt. The number of draws per step depends on the
model's structure (which fields are smoothed, σ_q, n), not on q, so a live change of q keeps the stream.
"""

from __future__ import annotations

import threading

import numpy as np

from .. import kernels
from ..spectra import irfft_into, noise_length, wrapped_spectrum
from .block import BlockNoise, Smoothed

NOISE_MODE_TOLERANCE = 1e-3  # share of a smoothed field's noise variance the dropped modes may carry


def mode_amplitudes(g: np.ndarray, length: int, tol: float = NOISE_MODE_TOLERANCE) -> np.ndarray:
    """A_0..A_K for unit q: the fewest modes keeping ≥ 1 − tol of the variance, rescaled to keep it all."""
    P = np.abs(wrapped_spectrum(g, length)) ** 2  # bins 0..L/2
    var = float((g**2).sum())  # = (1/L)[P_0 + 2 Σ P_k + P_{L/2}] (Parseval, L ≥ the kernel's width)
    kept = (P[0] + 2 * np.cumsum(np.r_[0.0, P[1:length // 2]])) / length  # variance with modes 0..K
    K = min(int(np.searchsorted(kept, (1 - tol) * var)), length // 2 - 1)
    A = np.sqrt(np.r_[length * P[0], length * P[1:K + 1] / 2])
    return A * np.sqrt(var / kept[K])


def edge_envelope(g: np.ndarray, n: int) -> np.ndarray:
    """Per unit: SD of the zero-padded linear G ∗ ξ over n samples / its interior SD (1 inside, < 1 at edges)."""
    v = (kernels.conv_matrix(g, n) ** 2).sum(axis=0)
    return np.sqrt(v / float((g**2).sum()))


class SpectralNoise(BlockNoise):
    """Noise blocks whose smoothed fields are synthesised from their spectral modes (module docstring)."""

    method = "spectral"

    def __init__(self, rngs: list[np.random.Generator], D: int, dtype: type, prefetch: bool = True,
                 lookahead: int | None = None) -> None:
        super().__init__(rngs, D, dtype, prefetch, lookahead)
        self.raw_dtype = np.float32
        self.white: list[tuple[slice, slice]] = []  # (state slice, draw slice) of white units
        # runs of adjacent smoothed fields with the same n and K: state slice, draw offset, fields, n, K,
        # per-field mode amplitudes [A_0, 0, A_1, A_1, ...] (× q·√Δt), per-field envelope
        self.runs: list[tuple[slice, int, int, int, int, np.ndarray, np.ndarray]] = []
        self.length = 0
        self._spec: dict[tuple, np.ndarray] = {}  # full-length spectra by shape and thread; bins above K stay 0

    def _layout(self, smoothed: Smoothed) -> None:
        fields = sorted(smoothed, key=lambda p: p[0].start)
        n_max = max([sl.stop - sl.start for sl, _ in fields] + [0])
        self.length = L = noise_length([g for _, g in fields], n_max) if fields else 0
        cdt = np.float64  # whatever the engine's dtype: numpy's complex64 inverse FFT was 4x slower here
        groups: list[list] = []  # [state slice, n, K, [pairs rows], [envelopes]]
        for sl, g in fields:
            n = sl.stop - sl.start
            A = mode_amplitudes(g, L) * float(self.amp[sl.start])
            K = A.size - 1
            row = np.zeros(2 * K + 2)
            row[0], row[2::2], row[3::2] = A[0], A[1:], A[1:]
            env = edge_envelope(g, n)
            if groups and groups[-1][0].stop == sl.start and groups[-1][1:3] == [n, K]:
                groups[-1][0] = slice(groups[-1][0].start, sl.stop)
                groups[-1][3].append(row)
                groups[-1][4].append(env)
            else:
                groups.append([sl, n, K, [row], [env]])
        self.runs, off, smooth = [], 0, np.zeros(self.D, bool)
        for sl, n, K, rows, envs in groups:
            smooth[sl] = True
            F = len(rows)
            self.runs.append((sl, off, F, n, K, np.array(rows, cdt), np.array(envs, cdt)))
            off += F * (2 * K + 1)
        self.white = []
        idx = np.flatnonzero(~smooth)
        for chunk in np.split(idx, np.flatnonzero(np.diff(idx) != 1) + 1) if idx.size else []:
            a, b = int(chunk[0]), int(chunk[-1]) + 1
            self.white.append((slice(a, b), slice(off, off + b - a)))
            off += b - a
        self.Z = off
        self._spec = {}

    def _derive(self, raw: np.ndarray, out: np.ndarray) -> None:
        """out = the q·√Δt-scaled noise of these draws: modes → inverse FFT → envelope; white × q·√Δt."""
        lead = raw.shape[:-1]
        for st, dr in self.white:
            np.multiply(raw[..., dr], self.amp[st], out=out[..., st])
        L = self.length
        for sl, off, F, n, K, rows, env in self.runs:
            z = raw[..., off:off + F * (2 * K + 1)].reshape(*lead, F, 2 * K + 1)
            key = (*lead, F, off, threading.get_ident())  # a big batch is derived on several threads at once
            if key not in self._spec:
                self._spec[key] = np.zeros((*lead, F, L // 2 + 1), np.result_type(rows.dtype, np.complex64))
            spec = self._spec[key]
            flat = spec.view(rows.dtype)  # (…, F, L + 2): re_0, im_0 (= 0), re_1, im_1, …; above 2K + 2: 0
            np.multiply(z[..., :1], rows[:, :1], out=flat[..., :1])
            np.multiply(z[..., 1:], rows[:, 2:], out=flat[..., 2:2 * K + 2])
            y = np.empty((*lead, F, L), rows.dtype)
            irfft_into(spec, y)
            np.multiply(y[..., :n], env, out=out[..., sl].reshape(*lead, F, n))
