"""The "numba" back end: the numpy back end's chunks, their pointwise work in compiled loops (numba_loops.py).

Why: every chunk (one trial or many, float64 or float32) runs its pointwise work, all but tanh and the two
transforms, as three compiled loops over its rows: 6 calls a step instead of ~16, the same bits as the numpy
calls, so a lone trial is its row of a batch and a trial does not change with the back end it took; in
float64 the transforms run inside the compiled code too (rocket-fft), so a step is two calls: numpy's tanh
and numba_loops.step. A chunk whose layout the loops cannot take (sources or targets not one block, complex
spectra) runs numpy's calls.
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from ...builder.traces import Traces
from .numpy_backend import Couple, NumpyBackend

_LOOPS: Any = None


def _loops() -> Any:
    """numba_loops (compiled on first use, cached on disk); ImportError where numba cannot be imported."""
    global _LOOPS
    if _LOOPS is None:
        _LOOPS = importlib.import_module(f"{__package__}.numba_loops")
    return _LOOPS


class NumbaBackend(NumpyBackend):
    """NumpyBackend whose chunks run numba_loops.py's loops (module docstring)."""

    name = "numba"

    @classmethod
    def check(cls) -> None:
        try:
            _loops()
        except Exception as exc:  # numba missing or its cache unusable
            raise ValueError(f"the numba back end needs numba: {type(exc).__name__}: {exc}") from exc

    @property
    def loops(self) -> Any:
        return _loops()

    def _run(self, lo: int, hi: int, m: int, tagged: list, couple: Couple, pooled: np.ndarray,
             any_sacc: bool) -> None:
        """The chunk's m steps in the compiled loops: the same operations in the same order as numpy's calls,
        so the same bits (tests compare them): per step numpy's tanh, `pre`, rfft, `spectral`, irfft and
        `post`; in float64 all but tanh in one call."""
        if couple.compiled is None:
            super()._run(lo, hi, m, tagged, couple, pooled, any_sacc)
            return
        sim, model = self.sim, self.sim.model
        traces, mem = model.traces, (sim.mem[lo:hi] if sim.mem is not None else None)
        if traces is not None and mem is not None:  # memory traces: their own loop (traces.py)
            self._run_traced(lo, hi, m, tagged, couple, pooled, any_sacc, traces, mem)
            return
        cs, kc = couple.compiled, couple.kc
        r_col, s0, on = model.r_col, model.s_sl.start, model.on
        f, inp, u, acc = couple.f, couple.inp, self.u[lo:hi], self.fs_sum[lo:hi]
        single, f1, r = hi - lo == 1, couple.f[0], couple.f[:, r_col]
        starts, W, decay, half_beta = model.pool_starts, sim.W, model.decay, model.half_beta
        x, spec, sums, y, sv, av, w, (pair_g, pair_t) = (couple.x, couple.spec, couple.acc, couple.y, couple.sv,
                                                         couple.av, couple.w, couple.pairs)
        p0, n_plain, (m_starts, masks), n = kc.plain_block.start, kc.n_plain, kc.masks, kc.n
        noise, k0, zero = sim.noise.block[lo:hi], sim.noise.k, model.dtype(-0.0)
        rfft, irfft, pre, spectral, post = couple.rfft, couple.irfft, cs.pre, cs.spectral, cs.post
        np.multiply(u, half_beta, out=f)
        if couple.fused:
            step, length = cs.step, kc.length
            for j in range(m):
                np.tanh(f, out=f)
                if any_sacc or (f1[r_col] >= on if single else r.max() >= on):
                    any_sacc = sim.saccades(lo, j, f, pooled, acc, tagged)
                step(f, acc, s0, starts, pooled, x, p0, n_plain, m_starts, masks, W, inp, zero, length, pair_g,
                     pair_t, w, u, decay, noise, k0 + j, half_beta)
            return
        for j in range(m):
            np.tanh(f, out=f)  # t = tanh(β·u/2) = 2·f − 1
            if any_sacc or (f1[r_col] >= on if single else r.max() >= on):
                any_sacc = sim.saccades(lo, j, f, pooled, acc, tagged)
            pre(f, acc, s0, starts, pooled, x, p0, n_plain, m_starts, masks, W, inp, zero)
            rfft(x, spec)
            spectral(sv, pair_g, pair_t, w, av)
            irfft(sums, y)
            post(u, decay, inp, y, n, noise, k0 + j, f, half_beta)

    def _run_traced(self, lo: int, hi: int, m: int, tagged: list, couple: Couple, pooled: np.ndarray,
                    any_sacc: bool, traces: Traces, mem: np.ndarray) -> None:
        """_run for a model with memory traces: each step's traces (traces.py) stepped from the outputs, the
        compiled step, then the preshapes added to the state and to the next step's β·u/2."""
        sim, model = self.sim, self.sim.model
        cs, kc = couple.compiled, couple.kc
        r_col, s0, on = model.r_col, model.s_sl.start, model.on
        f, inp, u, acc = couple.f, couple.inp, self.u[lo:hi], self.fs_sum[lo:hi]
        single, f1, r = hi - lo == 1, couple.f[0], couple.f[:, r_col]
        starts, W, decay, half_beta = model.pool_starts, sim.W, model.decay, model.half_beta
        x, spec, sums, y, sv, av, w, (pair_g, pair_t) = (couple.x, couple.spec, couple.acc, couple.y, couple.sv,
                                                         couple.av, couple.w, couple.pairs)
        p0, n_plain, (m_starts, masks), n = kc.plain_block.start, kc.n_plain, kc.masks, kc.n
        noise, k0, zero = sim.noise.block[lo:hi], sim.noise.k, model.dtype(-0.0)
        np.multiply(u, half_beta, out=f)
        for j in range(m):
            np.tanh(f, out=f)
            if any_sacc or (f1[r_col] >= on if single else r.max() >= on):
                any_sacc = sim.saccades(lo, j, f, pooled, acc, tagged)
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
