"""Kernel couplings and noise smoothing compiled to spectra: linear convolution by zero-padded FFT.

Why FFT: a field of 301 samples meets kernels up to ±135 samples wide; dense convolution matrices make every
step memory-bound (megabytes of weights per trial-step), while one batched real FFT of every source and one
inverse per target field costs a few hundred kilo-flops and stays exact: with a transform length L >= n +
support, the circular transform of zero-padded signals is the linear, non-circular convolution of the IOWA
model (tests compare a step with explicit convolution matrices).

Sources are (field, mask) pairs, so a masked projection (a -> s through the foveal mask) is its own source.

The "spectral" noise's synthesis has its own, shorter transform (noise_length: σ_q = 2 needs n + 9 samples,
not n + 201), applied to whole blocks of pre-drawn noise (noise/spectral.py), outside the per-step work.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

import numpy as np

try:  # pocketfft's ufuncs, as numpy.fft calls them (zero-padding to the output length; no Python wrapper)
    # imported by name: the private module has no stubs, so it is typed as a plain module (attributes Any)
    _pfu = importlib.import_module("numpy.fft._pocketfft_umath")

    def _rfft(x: np.ndarray, out: np.ndarray) -> None:
        """out = rfft(x zero-padded to the even length 2·(out.shape[-1] − 1)) along the last axis."""
        _pfu.rfft_n_even(x, 1.0, axes=[(-1,), (), (-1,)], out=out)

    def _irfft(a: np.ndarray, out: np.ndarray) -> None:
        """out = irfft(a, n=out.shape[-1]) along the last axis (backward normalization, 1/n)."""
        _pfu.irfft(a, 1.0 / out.shape[-1], axes=[(-1,), (), (-1,)], out=out)
except ImportError:  # pragma: no cover - another numpy layout: the public, slower wrapper
    def _rfft(x: np.ndarray, out: np.ndarray) -> None:
        out[...] = np.fft.rfft(x, n=2 * (out.shape[-1] - 1), axis=-1)

    def _irfft(a: np.ndarray, out: np.ndarray) -> None:
        out[...] = np.fft.irfft(a, n=out.shape[-1], axis=-1)

Conv = tuple[str, str, np.ndarray, "np.ndarray | None"]  # source, target, kernel, source mask


def rfft_into(x: np.ndarray, out: np.ndarray) -> None:
    """out = rfft of x zero-padded to 2·(out.shape[-1] − 1), along the last axis, written in place.

    (torch's CPU FFT was tried: 1.5-2x faster alone with one thread, 10x slower with its default threads on
    this loaded 2-core machine, and it would make a batch differ from a single trial in the last bits.)
    """
    _rfft(x, out)


def irfft_into(a: np.ndarray, out: np.ndarray) -> None:
    """out = irfft(a, n=out.shape[-1]) along the last axis, written in place."""
    _irfft(a, out)


@dataclass
class Spectra:
    """What one step needs: the transform length, the sources, each target's products."""

    length: int
    sources: list[tuple[slice, np.ndarray | None]]
    targets: list[tuple[slice, list[tuple[int, np.ndarray]]]]


class KernelCouplings:
    """Every kernel coupling of a model as one step: gather sources, one rfft, spectral products, one irfft.

    Why this shape: per step the Python calls, not the flops, dominate a single trial, so the unmasked sources
    (fields in state order) are gathered with one copy and each masked one with one product into a reused
    buffer, the transforms are pocketfft's own ufuncs writing into reused buffers (numpy.fft's wrapper costs
    about 5 µs per call, as much as the transform of a trial's five rows), and every target's spectrum is
    formed in one broadcast product and one sum.
    """

    def __init__(self, sp: Spectra, n: int, dtype: type, scale: np.ndarray | None = None) -> None:
        """`scale` (per state element, e.g. the engine's Δt/τ) multiplies each target's couplings."""
        self.n, self.length, self.dtype = n, sp.length, dtype
        self.cdtype = np.result_type(dtype, np.complex64)
        order = sorted(range(len(sp.sources)), key=lambda g: (sp.sources[g][1] is not None, sp.sources[g][0].start))
        plain = [g for g in order if sp.sources[g][1] is None]
        self.plain = [sp.sources[g][0] for g in plain]
        s0 = self.plain[0].start if plain else 0
        contiguous = [sl.start for sl in self.plain] == [s0 + k * n for k in range(len(plain))]
        self.plain_block = slice(s0, s0 + len(plain) * n) if contiguous else None
        self.n_plain = len(plain)
        # `order` puts the unmasked sources first, so every source past them has a mask
        masked = [sp.sources[g] for g in order[len(plain):]]
        self.masked: list[tuple[slice, np.ndarray]] = [(sl, mask.astype(dtype)) for sl, mask in masked
                                                       if mask is not None]
        # the same as arrays (for the compiled single-trial step): each one's first state index, masks × n
        self.masks: tuple[np.ndarray, np.ndarray] = (
            np.array([sl.start for sl, _ in self.masked], np.intp),
            np.array([mask for _, mask in self.masked], dtype).reshape(len(self.masked), n))
        rank = {g: i for i, g in enumerate(order)}  # spectra rows follow `order`
        k = [1.0 if scale is None else float(scale[sl.start]) for sl, _ in sp.targets]
        self.targets = [(sl, [(rank[g], spec * k[t]) for g, spec in parts]) for t, (sl, parts) in enumerate(sp.targets)]
        tstarts = [sl.start for sl, _ in sp.targets]
        self.block = slice(0, len(tstarts) * n) if tstarts == [k * n for k in range(len(tstarts))] else None
        F = sp.length // 2 + 1
        self.dense = np.zeros((len(order), len(sp.targets), F), self.cdtype)
        for t, (_, parts) in enumerate(self.targets):
            for g, spec in parts:
                self.dense[g, t] += spec
        # Symmetric kernels (every eq. (3) kernel) have real spectra: then the product is one real einsum over
        # the complex spectra viewed as float pairs (one trial: ~3x faster than the complex broadcast sum; a
        # chunk of 128: ~10 % faster than the per-pair complex products; the compiled step skips the zero pairs).
        peak = float(np.abs(self.dense).max(initial=0.0)) or 1.0
        self.real = bool(np.abs(self.dense.imag).max(initial=0.0) <= 1e-12 * peak)
        self.dense_pairs: np.ndarray | None = (np.ascontiguousarray(
            np.repeat(self.dense.real[..., None], 2, -1).reshape(*self.dense.shape[:2], 2 * F).astype(dtype))
            if self.real else None)
        # the (source, target) pairs that carry a coupling, by target then source (numba_loops.spectral's order)
        pair_t, pair_g = np.nonzero(np.abs(self.dense).max(axis=2).T)
        self.pairs = (np.ascontiguousarray(pair_g, np.intp), np.ascontiguousarray(pair_t, np.intp))
        self._bufs: dict[int, tuple[np.ndarray, ...]] = {}

    def _buffers(self, B: int) -> tuple[np.ndarray, ...]:
        if B not in self._bufs:
            G, T, F = self.dense.shape
            self._bufs[B] = (np.empty((B, G, self.n), self.dtype), np.empty((B, G, F), self.cdtype),
                             np.empty((B, T, F), self.cdtype), np.empty((B, T, self.length), self.dtype))
        return self._bufs[B]

    def add_to(self, f: np.ndarray, inp: np.ndarray) -> None:
        """inp[:, target] += Σ_source K ∗ (mask · f[:, source]) for every kernel coupling (rows are trials)."""
        if not self.targets:
            return
        n, B, k = self.n, f.shape[0], self.n_plain
        x, spec, acc, y = self._buffers(B)
        if self.plain_block is not None:
            x[:, :k] = f[:, self.plain_block].reshape(B, k, n)
        else:
            for j, sl in enumerate(self.plain):
                x[:, j] = f[:, sl]
        for j, (sl, mask) in enumerate(self.masked):
            np.multiply(f[:, sl], mask, out=x[:, k + j])
        rfft_into(x, spec)
        if self.dense_pairs is not None:  # set exactly when self.real
            np.einsum("bgf,gtf->btf", spec.view(self.dtype), self.dense_pairs, out=acc.view(self.dtype))
        elif B <= 8:
            np.sum(spec[:, :, None, :] * self.dense, axis=1, out=acc)
        else:  # only the non-zero pairs: less memory traffic for a chunk of many trials
            for t, (_, parts) in enumerate(self.targets):
                out = acc[:, t]
                np.multiply(spec[:, parts[0][0]], parts[0][1], out=out)
                for g, sp in parts[1:]:
                    out += spec[:, g] * sp
        irfft_into(acc, y)
        if self.block is not None:
            inp[:, self.block].reshape(B, -1, n)[...] += y[:, :, :n]
        else:
            for t, (sl, _) in enumerate(self.targets):
                inp[:, sl] += y[:, t, :n]


def _length(half: int, n: int) -> int:
    length = smooth_length(n + half + 1)
    while length % 2:
        length = smooth_length(length + 1)
    return length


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
    length = _length(half, n)  # the real transforms here take even lengths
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


def noise_length(kernels: list[np.ndarray], n: int) -> int:
    """The noise smoothing's own (short) even transform length: n + the widest σ_q kernel's half-width + 1."""
    half = max([g.size // 2 for g in kernels] + [0])
    length = smooth_length(n + half + 1)
    while length % 2:
        length = smooth_length(length + 1)
    return length


def wrapped_spectrum(kernel: np.ndarray, length: int) -> np.ndarray:
    """rfft of a centred odd kernel placed with its centre at index 0 (the spectrum of K ∗ on a circle)."""
    return _wrapped_spectrum(kernel, length)
