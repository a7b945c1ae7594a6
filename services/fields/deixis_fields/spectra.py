"""Kernel couplings and noise smoothing compiled to spectra: linear convolution by zero-padded FFT.

Why FFT: a field of 301 samples meets kernels up to ±135 samples wide; dense convolution matrices make every
step memory-bound (megabytes of weights per trial-step), while one batched real FFT of every source and one
inverse per target field costs a few hundred kilo-flops and stays exact: with a transform length L >= n +
support, the circular transform of zero-padded signals is the linear, non-circular convolution of the IOWA
model (tests compare a step with explicit convolution matrices).

Sources are (field, mask) pairs, so a masked projection (a -> s through the foveal mask) is its own source.
Smoothed field noise is a source too: white ξ of that field with its kernel G_σq scaled by q·√Δt·τ/Δt, so
that the Euler step Δt/τ·(… + (τ/Δt)·q√Δt·G∗ξ) adds exactly q·√Δt·(G∗ξ), outside the 1/τ factor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Conv = tuple[str, str, np.ndarray, "np.ndarray | None"]  # source, target, kernel, source mask


@dataclass
class Spectra:
    """What one step needs: the transform length, the sources, the noisy fields, each target's products."""

    length: int
    sources: list[tuple[slice, np.ndarray | None]]
    noise: list[slice]
    targets: list[tuple[slice, list[tuple[int, np.ndarray]]]]


def smooth_length(n: int) -> int:
    """The smallest 2·3·5-smooth FFT length >= n (pocketfft is fastest on those)."""
    m = n
    while True:
        k = m
        for p in (2, 3, 5):
            while k % p == 0:
                k //= p
        if k == 1:
            return m
        m += 1


def _wrapped_spectrum(kernel: np.ndarray, length: int) -> np.ndarray:
    """rfft of a centred odd kernel placed with its centre at index 0 (negative offsets wrapped to the end)."""
    h = kernel.size // 2
    wrapped = np.zeros(length)
    wrapped[: h + 1] = kernel[h:]
    if h:
        wrapped[-h:] = kernel[:h]
    return np.fft.rfft(wrapped)


def compile_spectra(convs: list[Conv], smoothed: list[tuple[str, np.ndarray, float]], tau_steps: np.ndarray,
                    slices: dict[str, slice], n: int, dtype: type) -> Spectra:
    """Group kernel couplings by source and target; add the noise sources; cast to the engine's dtype."""
    half = max([k.size // 2 for _, _, k, _ in convs] + [g.size // 2 for _, g, _ in smoothed] + [0])
    length = smooth_length(n + half + 1)
    sources: list[tuple[str, np.ndarray | None]] = []
    spectra: dict[tuple[int, str], np.ndarray] = {}
    for src, tgt, k, mask in convs:
        g = next((i for i, (s2, m2) in enumerate(sources) if s2 == src and (
            m2 is mask or (m2 is not None and mask is not None and np.array_equal(m2, mask)))), None)
        if g is None:
            sources.append((src, mask))
            g = len(sources) - 1
        spec = _wrapped_spectrum(k, length)
        spectra[(g, tgt)] = spectra[(g, tgt)] + spec if (g, tgt) in spectra else spec
    n_conv = len(sources)
    noise = []
    for name, g, q in smoothed:
        sl = slices[name]
        noise.append(sl)
        spectra[(n_conv + len(noise) - 1, name)] = _wrapped_spectrum(g, length) * q * float(tau_steps[sl.start])
    cdtype = np.result_type(dtype, np.complex64)
    targets = list(dict.fromkeys(t for _, t in spectra))
    return Spectra(
        length=length,
        sources=[(slices[s], None if m is None else m.astype(dtype)) for s, m in sources],
        noise=noise,
        targets=[(slices[t], [(g, sp.astype(cdtype)) for (g, t2), sp in spectra.items() if t2 == t])
                 for t in targets])
