"""Kernel couplings and noise smoothing compiled to spectra: linear convolution by zero-padded FFT.

Why FFT: a field of 301 samples meets kernels up to ±135 samples wide; dense convolution matrices make every
step memory-bound (megabytes of weights per trial-step), while one batched real FFT of every source and one
inverse per target field costs a few hundred kilo-flops and stays exact: with a transform length L >= n +
support, the circular transform of zero-padded signals is the linear, non-circular convolution of the IOWA
model (tests compare a step with explicit convolution matrices).

Sources are (field, mask) pairs, so a masked projection (a -> s through the foveal mask) is its own source.
The noise smoothing G_σq ∗ ξ has its own, shorter transform (σ_q = 2 needs n + 9 samples, not n + 201): it is
applied to whole blocks of pre-drawn noise (noise.py), outside the per-step work.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Conv = tuple[str, str, np.ndarray, "np.ndarray | None"]  # source, target, kernel, source mask


@dataclass
class Spectra:
    """What one step needs: the transform length, the sources, each target's products."""

    length: int
    sources: list[tuple[slice, np.ndarray | None]]
    targets: list[tuple[slice, list[tuple[int, np.ndarray]]]]


class KernelCouplings:
    """Every kernel coupling of a model as one step: gather sources, one rfft, spectral products, one irfft.

    Why this shape: per step the Python calls, not the flops, dominate a single trial, so the sources are
    gathered with one precomputed index (and one mask product), all transforms are single batched calls, and a
    small batch forms every target's spectrum in one broadcast product; a large batch instead multiplies only
    the non-zero (source, target) pairs, which is less memory traffic.
    """

    SMALL_BATCH = 8

    def __init__(self, sp: Spectra, n: int, dtype: type) -> None:
        self.n, self.length = n, sp.length
        self.idx = np.array([np.arange(sl.start, sl.start + n) for sl, _ in sp.sources], dtype=np.intp)
        masks = [np.ones(n) if m is None else m for _, m in sp.sources]
        self.mask = np.array(masks, dtype=dtype) if any(m is not None for _, m in sp.sources) else None
        self.targets = sp.targets
        starts = [sl.start for sl, _ in sp.targets]
        self.block = slice(0, len(starts) * n) if starts == [k * n for k in range(len(starts))] else None
        cdtype = np.result_type(dtype, np.complex64)
        F = sp.length // 2 + 1
        self.dense = np.zeros((len(sp.sources), len(sp.targets), F), cdtype)
        for t, (_, parts) in enumerate(sp.targets):
            for g, spec in parts:
                self.dense[g, t] += spec

    def add_to(self, f: np.ndarray, inp: np.ndarray) -> None:
        """inp[:, target] += Σ_source K ∗ (mask · f[:, source]) for every kernel coupling (rows are trials)."""
        if not self.targets:
            return
        n, L, B = self.n, self.length, f.shape[0]
        x = f[:, self.idx]
        if self.mask is not None:
            x *= self.mask
        spec = np.fft.rfft(x, n=L, axis=-1)
        if B <= self.SMALL_BATCH:
            acc = (spec[:, :, None, :] * self.dense).sum(axis=1)
        else:
            acc = np.empty((B, len(self.targets), spec.shape[-1]), spec.dtype)
            for t, (_, parts) in enumerate(self.targets):
                out = acc[:, t]
                np.multiply(spec[:, parts[0][0]], parts[0][1], out=out)
                for g, sp in parts[1:]:
                    out += spec[:, g] * sp
        y = np.fft.irfft(acc, n=L, axis=-1)
        if self.block is not None:
            inp[:, self.block].reshape(B, -1, n)[...] += y[:, :, :n]
        else:
            for t, (sl, _) in enumerate(self.targets):
                inp[:, sl] += y[:, t, :n]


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


def compile_spectra(convs: list[Conv], slices: dict[str, slice], n: int, dtype: type) -> Spectra:
    """Group kernel couplings by source and target; cast to the engine's dtype."""
    half = max([k.size // 2 for _, _, k, _ in convs] + [0])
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
    cdtype = np.result_type(dtype, np.complex64)
    targets = list(dict.fromkeys(t for _, t in spectra))
    return Spectra(
        length=length,
        sources=[(slices[s], None if m is None else m.astype(dtype)) for s, m in sources],
        targets=[(slices[t], [(g, sp.astype(cdtype)) for (g, t2), sp in spectra.items() if t2 == t])
                 for t in targets])


def noise_spectra(smoothed: list[tuple[str, np.ndarray]], slices: dict[str, slice], n: int,
                  dtype: type) -> tuple[int, list[tuple[slice, np.ndarray]]]:
    """The noise smoothing G_σq per smoothed field: its own (short) transform length and each kernel's rfft."""
    half = max([g.size // 2 for _, g in smoothed] + [0])
    length = smooth_length(n + half + 1)
    cdtype = np.result_type(dtype, np.complex64)
    return length, [(slices[name], _wrapped_spectrum(g, length).astype(cdtype)) for name, g in smoothed]
