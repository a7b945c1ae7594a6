"""The "numpy" back end: the step as numpy calls, a chunk of ROWS trials at a time.

Why it is written this way: one trial's step is bound by the number of numpy calls (each 1-8 µs), not by
flops, so every term that can ride on another call does:

* the rate Δt/τ is folded into every coefficient (pooled weights, kernel spectra: builder/), so the update is
  u = (1 − Δt/τ)·u + [rated inputs] + noise: two in-place calls and the noise, no `inp − u`;
* h, the timed stimuli and the saccade-gated stimuli are two more rows of the pooled product, whose pooled
  vector ends in [1, gate] with gate = 0 while the trial's saccade runs: one product gives every input but
  the kernel couplings, for a single trial and a chunk alike (a gate per row);
* the saccade integrator c_sacc·Σ x·f(s) is kept as Σ f(s) (one add per step) and weighed by x at offset;
* the outputs are computed as t = tanh(β·u/2) = 2f − 1, two calls instead of four (exp, +1, reciprocal),
  with f's affine part folded into the coefficients; the detector compares t with 2θ − 1;
* the kernel couplings' calls are bound once per chunk (Couple), not looked up every step.

A batch is integrated in chunks of ROWS trials so that each chunk's arrays stay in cache; every update is in
place on views of the batch state, so trial k of a batch is trial k run alone.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...spectra import irfft_into, rfft_into
from .base import HostBackend

ROWS = 32  # trials integrated together: a chunk's transforms stay in cache (128 rows ran 1.1-1.2x slower)


class NumpyBackend(HostBackend):
    """The step by numpy calls (module docstring)."""

    name = "numpy"

    @property
    def loops(self) -> Any:
        """The compiled loops a chunk runs with (numba_backend.py); None: numpy's calls."""
        return None

    def advance(self, m: int, tagged: list) -> None:
        """m steps of the whole batch, within the current noise block, chunk by chunk."""
        for lo in range(0, self.sim.batch, ROWS):
            self._steps(lo, min(self.sim.batch, lo + ROWS), m, tagged)

    def _steps(self, lo: int, hi: int, m: int, tagged: list) -> None:
        """m steps of the trials in rows lo:hi (views of the batch state: every update is in place)."""
        sim, model = self.sim, self.sim.model
        rows, P, D, dtype = hi - lo, len(model.pool_starts), model.D, model.dtype
        f, inp = np.empty((rows, D), dtype), np.empty((rows, D), dtype)
        pooled = np.empty((rows, P + 2), dtype)
        in_sacc = sim.in_sacc[lo:hi]
        pooled[:, P] = 1.0
        pooled[:, P + 1] = ~in_sacc
        couple = Couple(model.kernel_couplings, f, inp, self.loops)
        self._run(lo, hi, m, tagged, couple, pooled, bool(in_sacc.any()))

    def _run(self, lo: int, hi: int, m: int, tagged: list, couple: Couple, pooled: np.ndarray,
             any_sacc: bool) -> None:
        """The chunk's m steps by numpy's calls."""
        sim, model = self.sim, self.sim.model
        r_col, s_sl, on = model.r_col, model.s_sl, model.on
        u, acc = self.u[lo:hi], self.fs_sum[lo:hi]
        block, k0 = sim.noise.block[lo:hi], sim.noise.k
        f, inp, single = couple.f, couple.inp, hi - lo == 1
        head = pooled[:, :-2]
        half_beta, W, decay, starts = model.half_beta, sim.W, model.decay, model.pool_starts
        traces, mem = model.traces, (sim.mem[lo:hi] if sim.mem is not None else None)
        for j in range(m):
            np.multiply(u, half_beta, out=f)
            np.tanh(f, out=f)  # t = tanh(β·u/2) = 2·f − 1
            if any_sacc or (f[0, r_col] >= on if single else f[:, r_col].max() >= on):
                any_sacc = sim.saccades(lo, j, f, pooled, acc, tagged)
            adds = traces.begin(f, mem) if traces is not None and mem is not None else None
            acc += f[:, s_sl]
            np.add.reduceat(f, starts, axis=1, out=head)
            # not BLAS: with its threads unset, OpenBLAS makes this (rows × 9 × D) product 10-50x slower, and
            # einsum's order (k ascending, no fused multiply-add) is the compiled path's, for any rows
            np.einsum("bk,kd->bd", pooled, W, out=inp)
            couple()
            u *= decay
            u += inp
            u += block[:, k0 + j]
            if adds is not None and traces is not None:
                traces.end(u, adds)


class Couple:
    """KernelCouplings.add_to(f, inp) for fixed f and inp buffers, with every view and buffer bound once.

    Why: a single trial's step is call-bound; binding the views of f, inp and the transform buffers once per
    chunk leaves six ufunc calls per step and no Python lookups. Falls back to add_to for layouts whose
    sources or targets are not one contiguous block, or whose spectra are complex. `loops`: the compiled
    loops (numba_loops) a chunk that can take them runs with, else None (`compiled` says which it got).
    """

    def __init__(self, kc: Any, f: np.ndarray, inp: np.ndarray, loops: Any = None) -> None:
        """`kc`: the model's KernelCouplings."""
        self.kc, self.f, self.inp = kc, f, inp
        B, n = f.shape[0], kc.n
        self.fast = bool(kc.targets) and kc.real and kc.plain_block is not None and kc.block is not None
        self.compiled: Any = None  # the compiled loops where the chunk can take them (numba_backend.py)
        # and its transforms too (loops.step): float64 only, rocket-fft's float32 ones are not numpy's bits
        self.fused = False
        if not self.fast:
            return
        if loops is not None and f.dtype in (np.float64, np.float32):
            self.compiled = loops
            self.fused = bool(loops.FUSED) and f.dtype == np.float64
        x, spec, acc, y = kc._buffers(B)
        k = kc.n_plain
        self.x, self.spec, self.acc, self.y = x, spec, acc, y
        self.plain_src, self.plain_dst = f[:, kc.plain_block].reshape(B, k, n), x[:, :k]
        self.masked = [(f[:, sl], mask, x[:, k + j]) for j, (sl, mask) in enumerate(kc.masked)]
        self.sv, self.av, self.w = spec.view(kc.dtype), acc.view(kc.dtype), kc.dense_pairs
        self.pairs = kc.pairs
        self.tgt, self.ysl = inp[:, kc.block].reshape(B, -1, n), y[:, :, :n]
        self.rfft, self.irfft = rfft_into, irfft_into

    def gather(self) -> None:
        """The transform's input rows from f: the unmasked fields copied, each masked one times its mask."""
        np.copyto(self.plain_dst, self.plain_src)
        for src, mask, out in self.masked:
            np.multiply(src, mask, out=out)

    def convolve(self) -> None:
        """y = the couplings of the gathered rows x, as the compiled step makes them (the bench times this)."""
        cs = self.compiled
        if self.fused:
            cs.couplings(self.x, self.kc.length, *self.pairs, self.w, self.y)
        else:
            self.rfft(self.x, self.spec)
            cs.spectral(self.sv, *self.pairs, self.w, self.av)
            self.irfft(self.acc, self.y)

    def __call__(self) -> None:
        if not self.fast:
            self.kc.add_to(self.f, self.inp)
            return
        self.gather()
        self.rfft(self.x, self.spec)
        np.einsum("bgf,gtf->btf", self.sv, self.w, out=self.av)
        self.irfft(self.acc, self.y)
        np.add(self.tgt, self.ysl, out=self.tgt)
