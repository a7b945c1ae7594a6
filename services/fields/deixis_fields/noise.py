"""The engine's noise: per-trial white normals, drawn and smoothed in blocks of steps, ahead of the dynamics.

Why blocks: a trial-step needs D fresh normals (one per field unit and node). Drawing them from one
`default_rng([seed, trial])` per trial is fixed by the model's noise convention, but *when* they are drawn is
not: a generator's standard_normal fills its output sequentially, so one (C, D) draw gives exactly the numbers
of C successive (1, D) draws. Drawing a block of C steps at once, and smoothing its field parts G_σq ∗ ξ in
one batched FFT (all C steps, all trials), removes the smoothing from the per-step work and amortizes the
Python calls of the draw. The block is kept raw too, so that a live parameter change (q, σ_q, Δt) re-smooths
the steps not yet used. Trials are independent, so the draw runs on a small thread pool (numpy's generators
and FFTs release the GIL): trial k of a batch still sees exactly the noise of trial k run alone.
"""

from __future__ import annotations

import os
from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np

from .spectra import irfft_into, rfft_into

DERIVE_TRIAL_STEPS = 128  # trial-steps drawn and smoothed together (cache-sized)
BLOCK_TRIAL_STEPS = 4096  # trial-steps per block: the block (B × C × D doubles) stays a few tens of MB
MAX_BLOCK_STEPS = 256
_POOL: ThreadPoolExecutor | None = None


def _pool() -> ThreadPoolExecutor:
    global _POOL
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max(1, min(8, os.cpu_count() or 1)), thread_name_prefix="deixis-noise")
    return _POOL


class NoiseBlocks:
    """Blocks of q·√Δt-scaled noise per trial and step: smoothed for smoothed fields, white elsewhere.

    Double-buffered: while the engine integrates one block, the next one is drawn and smoothed on a
    background thread (`prefetch`), so on a 2-core CPU the noise costs little wall time. Only that thread
    touches the generators while it runs; everything that changes them or the block waits for it first.
    """

    def __init__(self, rngs: list[np.random.Generator], D: int, dtype: type, prefetch: bool = True) -> None:
        self.rngs, self.D, self.dtype, self.prefetch = rngs, D, dtype, prefetch
        self.C = int(max(8, min(MAX_BLOCK_STEPS, BLOCK_TRIAL_STEPS // max(1, len(rngs)))))
        self.k = self.C  # steps of the current block used: C = empty, draw on next use
        shape = (len(rngs), self.C, D)
        self.raw, self.block = np.zeros(shape, dtype), np.zeros(shape, dtype)
        self._next: tuple[np.ndarray, np.ndarray] | None = None
        self._future: Future | None = None
        self.amp = np.zeros(D, dtype)
        self.white = np.arange(D)
        self.smooth: list[tuple[slice, np.ndarray, int]] = []  # run of fields, spectra × q, field size
        self.length = 0

    def _wait(self) -> None:
        if self._future is not None:
            self._future.result()
            self._future = None

    def configure(self, amp: np.ndarray, smooth: list[tuple[slice, np.ndarray]], length: int) -> None:
        """New amplitudes and smoothing kernels (compile / live change): re-derive the unused steps.

        `smooth` is (field slice, rfft of its σ_q kernel) per smoothed field; runs of adjacent fields become
        one transform with the amplitude folded into each field's spectrum.
        """
        self._wait()
        self.amp, self.length = amp.astype(self.dtype), length
        white = np.ones(self.D, bool)
        runs: list[tuple[slice, list[np.ndarray], int]] = []
        for sl, spec in smooth:
            white[sl] = False
            n = sl.stop - sl.start
            scaled = spec * self.amp[sl.start]
            if runs and runs[-1][0].stop == sl.start and runs[-1][2] == n:
                runs[-1] = (slice(runs[-1][0].start, sl.stop), [*runs[-1][1], scaled], n)
            else:
                runs.append((sl, [scaled], n))
        self.white = np.flatnonzero(white)
        self.smooth = [(sl, np.array(specs), n) for sl, specs, n in runs]
        if self.k < self.C:
            self._derive(self.raw, self.block, self.k)
        if self._next is not None:
            self._derive(*self._next, 0)

    def select(self, keep: np.ndarray) -> None:
        self._wait()
        self.rngs = [self.rngs[i] for i in keep]
        self.raw, self.block = self.raw[keep], self.block[keep]
        if self._next is not None:
            self._next = (self._next[0][keep], self._next[1][keep])

    @property
    def remaining(self) -> int:
        """Steps left in the current block before the next draw."""
        return self.C - self.k

    def refill(self) -> None:
        """Make the next C steps of every trial current (drawn ahead when prefetching), then draw ahead."""
        self._wait()
        if self._next is None:
            self._fill(self.raw, self.block)
        else:
            (self.raw, self.block), self._next = self._next, (self.raw, self.block)
        self.k = 0
        if self.prefetch:
            if self._next is None:
                self._next = (np.empty_like(self.raw), np.empty_like(self.block))
            self._future = _pool().submit(self._fill, *self._next)

    def _fill(self, raw: np.ndarray, block: np.ndarray) -> None:
        """Draw C steps of every trial from its own generator (in order: the stream is the per-step one).

        Trials go in groups of about DERIVE_TRIAL_STEPS trial-steps, drawn and smoothed at once, so that a
        group's raw and smoothed noise stay in cache between the draw and the transform.
        """
        g = max(1, DERIVE_TRIAL_STEPS // self.C)
        for lo in range(0, len(self.rngs), g):
            hi = min(len(self.rngs), lo + g)
            for i in range(lo, hi):
                self.rngs[i].standard_normal((self.C, self.D), dtype=self.dtype, out=raw[i])
            self._derive(raw[lo:hi], block[lo:hi], 0)

    def _derive(self, raw: np.ndarray, block: np.ndarray, k0: int) -> None:
        """block[:, k0:] = q·√Δt · (G ∗ raw) for smoothed fields, q·√Δt · raw elsewhere."""
        raw, out = raw[:, k0:], block[:, k0:]
        out[..., self.white] = raw[..., self.white] * self.amp[self.white]  # (fancy index: not an out=)
        L = self.length
        for sl, spec, n in self.smooth:  # runs of fields: spec is (fields, L//2+1), scaled by each field's q
            x = np.ascontiguousarray(raw[..., sl].reshape(*raw.shape[:-1], -1, n))
            s = np.empty((*x.shape[:-1], L // 2 + 1), spec.dtype)
            rfft_into(x, s)
            s *= spec
            y = np.empty((*x.shape[:-1], L), self.dtype)
            irfft_into(s, y)
            out[..., sl].reshape(x.shape)[...] = y[..., :n]
