"""The engine's step: outputs, the saccade detector, inputs, Euler, for a chunk of trials at a time.

Why it is written this way: one trial's step is bound by the number of numpy calls (each 1-8 µs), not by
flops, so every term that can ride on another call does:

* the rate Δt/τ is folded into every coefficient (pooled weights, kernel spectra), so the update is
  u = (1 − Δt/τ)·u + [rated inputs] + noise: two in-place calls and the noise, no `inp − u`;
* h, the timed stimuli and the saccade-gated stimuli are two more rows of the pooled product, whose pooled
  vector ends in [1, gate] with gate = 0 while the trial's saccade runs: one product gives every input but
  the kernel couplings, for a single trial and a chunk alike (a gate per row);
* the saccade integrator c_sacc·Σ x·f(s) is kept as Σ f(s) (one add per step) and weighed by x at offset;
* the outputs are computed as t = tanh(β·u/2) = 2f − 1, two calls instead of four (exp, +1, reciprocal),
  with f's affine part folded into the coefficients (engine.py); the detector compares t with 2θ − 1;
* the kernel couplings' calls are bound once per chunk (_Couple), not looked up every step;
* every chunk (one trial or many, float64 or float32) runs its pointwise work, all but tanh and the two
  transforms, as three compiled loops over its rows (compiled_step.py, numba): 6 calls a step instead of ~16,
  the same bits as the numpy calls, so a lone trial is its row of a batch; in float64 the transforms run
  inside the compiled code too (rocket-fft), so a step is two calls: numpy's tanh and compiled_step.step.

The detector runs before integrating (IOWA §1.8): onset when f(r) ≥ θ_start and no saccade runs, offset when
f(r) < θ_end during one; the landing position is the centroid of f(s) at onset.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .noise import BlockNoise
    from .protocol import Saccade
    from .spectra import KernelCouplings
    from .traces import Traces

COMPILED = True  # the step by compiled_step.py's loops where numba is installed (tests: False, the numpy calls)


@dataclass(frozen=True)
class SaccadeEvent:
    """One detected saccade of one trial: onset and offset steps, IOWA amplitude and landing position."""

    trial: int
    onset: int
    offset: int | None
    amplitude: float | None
    landing: float


class Dynamics:
    """The stepping half of Engine (builder/ builds the arrays it reads; see the module docstring)."""

    # what Engine builds and this half reads (declared for the type checker; engine.py sets them)
    D: int
    t: int
    dtype: type[np.floating[Any]]
    slices: dict[str, slice]
    saccade: Saccade
    first_saccade: bool
    noise: BlockNoise
    kernel_couplings: KernelCouplings
    u: np.ndarray
    W: np.ndarray
    decay: np.ndarray
    half_beta: np.ndarray
    pool_starts: np.ndarray
    sacc_units: np.ndarray
    sacc_x: np.ndarray
    in_sacc: np.ndarray
    done: np.ndarray
    fs_sum: np.ndarray
    onset: np.ndarray
    offset: np.ndarray
    amplitude: np.ndarray
    landing: np.ndarray
    trial_ids: np.ndarray
    events: list[SaccadeEvent]
    _pending: dict[int, tuple[int, float]]
    traces: Traces | None
    mem: np.ndarray | None

    if TYPE_CHECKING:
        def _advance(self, m: int, tagged: list) -> None: ...

    def step(self, n: int = 1) -> list[SaccadeEvent]:
        """Advance every trial by n steps; returns the saccades that ended (or, at onset, began) meanwhile.

        The batch is integrated in chunks of ROWS trials, each for as many steps as the current noise block
        lasts (the next block is drawn on a thread meanwhile, and one block past these n steps for the next
        call: noise.py); events are put back in time order (step, onsets before offsets, row) afterwards.
        """
        tagged: list[tuple[int, int, int, SaccadeEvent]] = []
        with np.errstate(over="ignore"):  # exp overflow at very negative β·u is a harmless output of 0
            while n > 0:
                if self.noise.remaining == 0:
                    self._refill(n)
                m = min(n, self.noise.remaining)
                self._advance(m, tagged)
                self.noise.k, self.t, n = self.noise.k + m, self.t + m, n - m
        tagged.sort(key=lambda e: e[:3])
        new = [e[3] for e in tagged]
        self.events += [e for e in new if e.offset is not None]
        return new

    def _refill(self, horizon: int) -> None:
        """Make the next noise block current (a back end that keeps it elsewhere copies it there too)."""
        self.noise.refill(horizon)

    def _steps(self, lo: int, hi: int, m: int, tagged: list) -> None:
        """m steps of the trials in rows lo:hi (views of the batch state: every update is in place)."""
        r_col, s_sl = self.slices[self.saccade.node].start, self.slices[self.saccade.motor]
        on = 2.0 * self.saccade.onset - 1.0  # f ≥ θ ⟺ t ≥ 2θ − 1 (_saccades)
        u, in_sacc, acc = self.u[lo:hi], self.in_sacc[lo:hi], self.fs_sum[lo:hi]
        block, k0 = self.noise.block[lo:hi], self.noise.k
        rows, P = hi - lo, len(self.pool_starts)
        f, inp = np.empty((rows, self.D), self.dtype), np.empty((rows, self.D), self.dtype)
        pooled = np.empty((rows, P + 2), self.dtype)
        pooled[:, P] = 1.0
        pooled[:, P + 1] = ~in_sacc
        head = pooled[:, :P]
        any_sacc, single = bool(in_sacc.any()), rows == 1
        half_beta, W, decay, starts = self.half_beta, self.W, self.decay, self.pool_starts
        couple = _Couple(self.kernel_couplings, f, inp)
        if couple.compiled is not None:
            self._steps_compiled(lo, hi, m, tagged, couple, pooled, any_sacc)
            return
        traces, mem = self.traces, (self.mem[lo:hi] if self.mem is not None else None)
        for j in range(m):
            np.multiply(u, half_beta, out=f)
            np.tanh(f, out=f)  # t = tanh(β·u/2) = 2·f − 1
            if any_sacc or (f[0, r_col] >= on if single else f[:, r_col].max() >= on):
                any_sacc = self._saccades(lo, j, f, pooled, tagged)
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

    def _steps_compiled(self, lo: int, hi: int, m: int, tagged: list, couple: _Couple, pooled: np.ndarray,
                        any_sacc: bool) -> None:
        """_steps for rows lo:hi, their pointwise work in compiled_step.py's loops.

        The same operations in the same order as _steps' numpy calls, so the same bits (tests compare them):
        per step numpy's tanh, `pre`, rfft, `spectral`, irfft and `post`; in float64 all but tanh in one call.
        """
        traces, mem = self.traces, (self.mem[lo:hi] if self.mem is not None else None)
        if traces is not None and mem is not None:  # memory traces: their own loop (traces.py)
            self._steps_traced(lo, m, tagged, couple, pooled, any_sacc, traces, mem)
            return
        cs, kc = couple.compiled, couple.kc
        r_col, s0 = self.slices[self.saccade.node].start, self.slices[self.saccade.motor].start
        on = 2.0 * self.saccade.onset - 1.0
        f, inp, u, acc = couple.f, couple.inp, self.u[lo:hi], self.fs_sum[lo:hi]
        single, f1, r = hi - lo == 1, couple.f[0], couple.f[:, r_col]
        starts, W, decay, half_beta = self.pool_starts, self.W, self.decay, self.half_beta
        x, spec, sums, y, sv, av, w, (pair_g, pair_t) = (couple.x, couple.spec, couple.acc, couple.y, couple.sv,
                                                         couple.av, couple.w, couple.pairs)
        p0, n_plain, (m_starts, masks), n = kc.plain_block.start, kc.n_plain, kc.masks, kc.n
        noise, k0, zero = self.noise.block[lo:hi], self.noise.k, self.dtype(-0.0)
        rfft, irfft, pre, spectral, post = couple.rfft, couple.irfft, cs.pre, cs.spectral, cs.post
        np.multiply(u, half_beta, out=f)
        if couple.fused:
            step, length = cs.step, kc.length
            for j in range(m):
                np.tanh(f, out=f)
                if any_sacc or (f1[r_col] >= on if single else r.max() >= on):
                    any_sacc = self._saccades(lo, j, f, pooled, tagged)
                step(f, acc, s0, starts, pooled, x, p0, n_plain, m_starts, masks, W, inp, zero, length, pair_g,
                     pair_t, w, u, decay, noise, k0 + j, half_beta)
            return
        for j in range(m):
            np.tanh(f, out=f)  # t = tanh(β·u/2) = 2·f − 1
            if any_sacc or (f1[r_col] >= on if single else r.max() >= on):
                any_sacc = self._saccades(lo, j, f, pooled, tagged)
            pre(f, acc, s0, starts, pooled, x, p0, n_plain, m_starts, masks, W, inp, zero)
            rfft(x, spec)
            spectral(sv, pair_g, pair_t, w, av)
            irfft(sums, y)
            post(u, decay, inp, y, n, noise, k0 + j, f, half_beta)

    def _steps_traced(self, lo: int, m: int, tagged: list, couple: _Couple, pooled: np.ndarray, any_sacc: bool,
                      traces: Traces, mem: np.ndarray) -> None:
        """_steps_compiled for a model with memory traces: each step's traces (traces.py) stepped from the
        outputs, the compiled step, then the preshapes added to the state and to the next step's β·u/2."""
        cs, kc = couple.compiled, couple.kc
        hi = lo + couple.f.shape[0]
        r_col, s0 = self.slices[self.saccade.node].start, self.slices[self.saccade.motor].start
        on = 2.0 * self.saccade.onset - 1.0
        f, inp, u, acc = couple.f, couple.inp, self.u[lo:hi], self.fs_sum[lo:hi]
        single, f1, r = hi - lo == 1, couple.f[0], couple.f[:, r_col]
        starts, W, decay, half_beta = self.pool_starts, self.W, self.decay, self.half_beta
        x, spec, sums, y, sv, av, w, (pair_g, pair_t) = (couple.x, couple.spec, couple.acc, couple.y, couple.sv,
                                                         couple.av, couple.w, couple.pairs)
        p0, n_plain, (m_starts, masks), n = kc.plain_block.start, kc.n_plain, kc.masks, kc.n
        noise, k0, zero = self.noise.block[lo:hi], self.noise.k, self.dtype(-0.0)
        np.multiply(u, half_beta, out=f)
        for j in range(m):
            np.tanh(f, out=f)
            if any_sacc or (f1[r_col] >= on if single else r.max() >= on):
                any_sacc = self._saccades(lo, j, f, pooled, tagged)
            adds = traces.begin(f, mem)
            if couple.fused:
                cs.step(f, acc, s0, starts, pooled, x, p0, n_plain, m_starts, masks, W, inp, zero, kc.length,
                        pair_g, pair_t, w, u, decay, noise, k0 + j, half_beta)
            else:
                cs.pre(f, acc, s0, starts, pooled, x, p0, n_plain, m_starts, masks, W, inp, zero)
                couple.rfft(x, spec)
                cs.spectral(sv, pair_g, pair_t, w, av)
                couple.irfft(sums, y)
                cs.post(u, decay, inp, y, n, noise, k0 + j, f, half_beta)
            traces.end(u, adds, f, half_beta)

    def _saccades(self, lo: int, j: int, f: np.ndarray, pooled: np.ndarray, tagged: list) -> bool:
        """Step j's onsets and offsets of rows lo:lo + len(f) (the gate row of `pooled` follows); any running."""
        rows = f.shape[0]
        in_sacc, done, acc = self.in_sacc[lo:lo + rows], self.done[lo:lo + rows], self.fs_sum[lo:lo + rows]
        on, off = 2.0 * self.saccade.onset - 1.0, 2.0 * self.saccade.offset - 1.0  # f ≥ θ ⟺ t ≥ 2θ − 1
        r = f[:, self.slices[self.saccade.node].start]
        start = (r >= on) & ~in_sacc & ~done
        end = (r < off) & in_sacc
        if start.any() or end.any():
            self._detect(lo, self.t + j + 1, start, end, 0.5 * (1.0 + f[:, self.slices[self.saccade.motor]]),
                         in_sacc, done, acc, tagged)
            pooled[:, -1] = ~in_sacc
        return bool(in_sacc.any())

    def _detect(self, lo: int, t: int, start: np.ndarray, end: np.ndarray, fs: np.ndarray, in_sacc: np.ndarray,
                done: np.ndarray, acc: np.ndarray, tagged: list) -> None:
        """Onsets (landing = centroid of f(s)) and offsets (amplitude = x-weighted Σ f(s)) of rows lo + i."""
        for i in np.flatnonzero(start):
            # math.fsum, correctly rounded, rather than a BLAS dot whose order is the CPU kernel's choice
            row, total = lo + i, math.fsum(fs[i])
            land = math.fsum(fs[i] * self.sacc_x) / total if total > 0 else float("nan")
            self._pending[int(self.trial_ids[row])] = (t, land)
            if self.onset[row] < 0:
                self.onset[row], self.landing[row] = t, land
            tagged.append((t, 0, row, SaccadeEvent(int(self.trial_ids[row]), t, None, None, land)))
        in_sacc |= start
        for i in np.flatnonzero(end):
            row = lo + i
            trial = int(self.trial_ids[row])
            amplitude = 0.5 * math.fsum(acc[i] * self.sacc_units)  # acc = Σ t = Σ (2f − 1); Σ x = 0
            t_on, land = self._pending.pop(trial, (-1, float("nan")))
            if self.offset[row] < 0:
                self.offset[row], self.amplitude[row] = t, amplitude
            tagged.append((t, 1, row, SaccadeEvent(trial, t_on, t, amplitude, land)))
            acc[i] = 0.0
        in_sacc &= ~end
        if self.first_saccade:
            done |= end


def _compiled_step() -> Any:
    """compiled_step (numba's loops, compiled on first use), or None where numba cannot be imported."""
    global _COMPILED_STEP
    if _COMPILED_STEP is False:
        try:
            _COMPILED_STEP = importlib.import_module(f"{__package__}.compiled_step")
        except Exception:  # pragma: no cover - numba missing or its cache unusable: the numpy path, same bits
            _COMPILED_STEP = None
    return _COMPILED_STEP


_COMPILED_STEP: Any = False


class _Couple:
    """KernelCouplings.add_to(f, inp) for fixed f and inp buffers, with every view and buffer bound once.

    Why: a single trial's step is call-bound; binding the views of f, inp and the transform buffers once per
    chunk leaves six ufunc calls per step and no Python lookups. Falls back to add_to for layouts whose
    sources or targets are not one contiguous block, or whose spectra are complex.
    """

    def __init__(self, kc, f: np.ndarray, inp: np.ndarray) -> None:
        from .spectra import irfft_into, rfft_into

        self.kc, self.f, self.inp = kc, f, inp
        B, n = f.shape[0], kc.n
        self.fast = bool(kc.targets) and kc.real and kc.plain_block is not None and kc.block is not None
        self.compiled: Any = None  # compiled_step (numba) where the chunk can take Dynamics._steps_compiled
        # and its transforms too (compiled_step.step): float64 only, rocket-fft's float32 ones are not numpy's bits
        self.fused = False
        if not self.fast:
            return
        if COMPILED and f.dtype in (np.float64, np.float32):
            self.compiled = _compiled_step()
            self.fused = self.compiled is not None and self.compiled.FUSED and f.dtype == np.float64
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
