"""The step's pointwise work in compiled loops (numba), bit-identical to the numpy calls, for any chunk.

Why: one trial's step is bound by the number of calls, not by flops, and a chunk's by passes over memory
(numpy_backend.py). Between the calls that stay in numpy (tanh and the two transforms) every other term of a step
is one jitted loop over the chunk's rows, each row's work done while it is in cache:

* `pre`: Σ f(s) for the saccade integrator, the pools (np.add.reduceat's own pairwise summation, to the bit),
  the transform's input rows (the unmasked fields copied, each masked one multiplied by its mask) and the
  pooled product [pools | 1 | gate] · W (einsum's order: k ascending, no fused multiply-adds);
* `spectral`: the kernel spectra's product, summed over the sources that reach each target in einsum's order
  (the pairs with no coupling, 13 of the paper's 20, are skipped: adding their zeros changes no bit);
* `post`: the couplings added to the inputs, u ← (u·(1 − Δt/τ) + inputs) + noise, and the next β·u/2;
* `step` (float64): `pre`, both transforms, `spectral` and `post` in one call, 8 rows at a time
  (`couplings`: its transforms and product alone, which the bench times).
(The "convolved" noise's smoothing has its own compiled loop: noise/compiled.py.)

Every operation is the same IEEE operation in the same order as the numpy path it replaces (tests compare
the two paths bit for bit), so a trial does not change with the path it took, and a lone trial is its row of
a batch. tanh stays numpy's (its SIMD implementation is not libm's, and it is faster), the transforms
pocketfft's: numpy's ufuncs, or in float64 (`step`, one call for all but tanh) numpy.fft inside numba
through rocket-fft, which wraps the same pocketfft and gives the same bits.

Compiled on first use and cached on disk (`cache=True`), so a service pays the compile once per install;
each dtype (float64, float32) is its own compiled version.
"""

from __future__ import annotations

from importlib.util import find_spec

import numpy as np
from numba import njit

FUSED = find_spec("rocket_fft") is not None  # numpy.fft inside numba (`step`); else the ufunc transforms
GROUP_ROWS = 8  # rows per transform call in `step` (see there)
PW_BLOCKSIZE = 128  # numpy's pairwise summation block (numpy/_core/src/umath/loops_utils.h.src)


@njit(cache=True, nogil=True)
def _pairwise(a: np.ndarray, lo: int, n: int, zero: float) -> float:  # pragma: no cover - compiled
    """numpy's pairwise_sum of a[lo:lo + n] (the same association, so the same bits); `zero` is −0 of a's type."""
    if n < 8:
        res = zero
        for i in range(n):
            res += a[lo + i]
        return res
    if n <= PW_BLOCKSIZE:
        r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
        r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
        i = 8
        while i < n - (n % 8):
            r0 += a[lo + i]
            r1 += a[lo + i + 1]
            r2 += a[lo + i + 2]
            r3 += a[lo + i + 3]
            r4 += a[lo + i + 4]
            r5 += a[lo + i + 5]
            r6 += a[lo + i + 6]
            r7 += a[lo + i + 7]
            i += 8
        res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        while i < n:
            res += a[lo + i]
            i += 1
        return res
    n2 = n // 2
    n2 -= n2 % 8
    return _pairwise(a, lo, n2, zero) + _pairwise(a, lo + n2, n - n2, zero)


@njit(cache=True, nogil=True)
def pre(f: np.ndarray, acc: np.ndarray, s0: int, starts: np.ndarray, pooled: np.ndarray, x: np.ndarray,
        p0: int, n_plain: int, m_starts: np.ndarray, masks: np.ndarray, W: np.ndarray, inp: np.ndarray,
        zero: float) -> None:  # pragma: no cover - compiled
    """Per row b: acc += f[s0:]; pools = reduceat(f, starts); x = [f[p0:p0 + n_plain·n] | f[m:m + n]·mask ...];
    inp = pooled · W (pooled's last two columns, 1 and the gate, are set by the caller); `zero`: −0 of f's dtype.
    """
    B, D = f.shape
    P, S, n = starts.size, acc.shape[1], x.shape[2]
    for b in range(B):
        fb, xb, pb = f[b], x[b], pooled[b]
        _add(acc[b], fb[s0:s0 + S])
        for k in range(P):
            s = starts[k]
            e = starts[k + 1] if k + 1 < P else D
            pb[k] = fb[s] + _pairwise(fb, s + 1, e - s - 1, zero) if e - s > 1 else fb[s]
        for j in range(n_plain):
            _copy(xb[j], fb[p0 + j * n:p0 + (j + 1) * n])
        for j in range(m_starts.size):
            o = m_starts[j]
            _mul(xb[n_plain + j], fb[o:o + n], masks[j])
        _product(pb, W, inp[b])


# Loops over whole 1-d views, indexed from 0: the form LLVM vectorizes (offsets into a larger array kept it
# scalar, 3x slower here).
@njit(cache=True, nogil=True, inline="always")
def _add(out: np.ndarray, a: np.ndarray) -> None:  # pragma: no cover - compiled
    for i in range(out.size):
        out[i] += a[i]


@njit(cache=True, nogil=True, inline="always")
def _copy(out: np.ndarray, a: np.ndarray) -> None:  # pragma: no cover - compiled
    for i in range(out.size):
        out[i] = a[i]


@njit(cache=True, nogil=True, inline="always")
def _mul(out: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:  # pragma: no cover - compiled
    for i in range(out.size):
        out[i] = a[i] * b[i]


@njit(cache=True, nogil=True)
def _product(a: np.ndarray, M: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """out = Σ_k a[k]·M[k], k ascending from a product (einsum 'bk,kd->bd' on one row; len(a) rows of M)."""
    c, row = a[0], M[0]
    for d in range(out.size):
        out[d] = c * row[d]
    for k in range(1, a.size):
        c, row = a[k], M[k]
        for d in range(out.size):
            out[d] += c * row[d]


@njit(cache=True, nogil=True)
def spectral(s: np.ndarray, pair_g: np.ndarray, pair_t: np.ndarray, w: np.ndarray,
             out: np.ndarray) -> None:  # pragma: no cover - compiled
    """out[b, t] = Σ_g s[b, g]·w[g, t] over the (g, t) pairs, sorted by t then g (einsum over the float pairs)."""
    for b in range(s.shape[0]):
        sb, ob = s[b], out[b]
        for p in range(pair_g.size):
            g, t = pair_g[p], pair_t[p]
            o, a, k = ob[t], sb[g], w[g, t]
            if p == 0 or pair_t[p - 1] != t:
                _mul(o, a, k)
            else:
                for i in range(o.size):
                    o[i] += a[i] * k[i]


@njit(cache=True, nogil=True)
def post(u: np.ndarray, decay: np.ndarray, inp: np.ndarray, y: np.ndarray, n: int, noise: np.ndarray, k: int,
         f: np.ndarray, half_beta: np.ndarray) -> None:  # pragma: no cover - compiled
    """Per row: inp[t·n:(t + 1)·n] += y[t, :n] (the targets are the first fields, in order);
    u = (u·decay + inp) + noise[k]; f = u·β/2 (the next step's tanh input)."""
    for b in range(u.shape[0]):
        ib, yb = inp[b], y[b]
        for t in range(yb.shape[0]):
            _add(ib[t * n:(t + 1) * n], yb[t, :n])
        _update(u[b], decay, ib, noise[b, k], f[b], half_beta)


@njit(cache=True, nogil=True, inline="always")
def _update(u: np.ndarray, decay: np.ndarray, inp: np.ndarray, noise: np.ndarray, f: np.ndarray,
            half_beta: np.ndarray) -> None:  # pragma: no cover - compiled
    for i in range(u.size):
        v = (u[i] * decay[i] + inp[i]) + noise[i]
        u[i] = v
        f[i] = v * half_beta[i]


@njit(cache=True, nogil=True)
def step(f: np.ndarray, acc: np.ndarray, s0: int, starts: np.ndarray, pooled: np.ndarray, x: np.ndarray,
         p0: int, n_plain: int, m_starts: np.ndarray, masks: np.ndarray, W: np.ndarray, inp: np.ndarray,
         zero: float, length: int, pair_g: np.ndarray, pair_t: np.ndarray, w: np.ndarray, u: np.ndarray,
         decay: np.ndarray, noise: np.ndarray, k: int, half_beta: np.ndarray) -> None:  # pragma: no cover
    """One step after tanh, GROUP_ROWS rows at a time: `pre`, the rfft, `spectral`, the irfft and `post`.

    Float64 only. The transforms are numpy.fft's inside numba (rocket-fft: pocketfft, numpy's own library,
    giving numpy's bits in float64; in float32 its twiddles differ, so float32 keeps the ufunc calls): one
    call a step where there were five, and no ufunc set-up (numpy's rfft of a trial's 5 rows took 13 µs,
    this 6). Rows go in groups because each transform call costs ~2 µs besides its rows (0.85 µs each): a
    chunk's couplings took 9.1-13.1 µs a trial one row at a time and 8.0-9.8 in groups of 8 (alternated in
    one process), whose buffers (~400 KB) still stay in cache. A row's bits do not depend on its group.
    """
    n, B = x.shape[2], f.shape[0]
    for b0 in range(0, B, GROUP_ROWS):
        b1 = min(B, b0 + GROUP_ROWS)
        r = slice(b0, b1)
        pre(f[r], acc[r], s0, starts, pooled[r], x[r], p0, n_plain, m_starts, masks, W, inp[r], zero)
        post(u[r], decay, inp[r], _convolve(x[r], length, pair_g, pair_t, w), n, noise[r], k, f[r], half_beta)


@njit(cache=True, nogil=True)
def _convolve(x: np.ndarray, length: int, pair_g: np.ndarray, pair_t: np.ndarray,
              w: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """The kernel couplings of rows x (rows, G, n), float64: the rfft of every source row, `spectral`, the
    irfft of every target row; (rows, T, length)."""
    B, G, n = x.shape
    T = w.shape[1]
    spec = np.fft.rfft(x.reshape(B * G, n), n=length)
    F = spec.shape[1]
    sums = np.empty((B, T, F), spec.dtype)
    spectral(spec.view(np.float64).reshape(B, G, 2 * F), pair_g, pair_t, w, sums.view(np.float64))
    return np.fft.irfft(sums.reshape(B * T, F), n=length).reshape(B, T, length)


@njit(cache=True, nogil=True)
def couplings(x: np.ndarray, length: int, pair_g: np.ndarray, pair_t: np.ndarray, w: np.ndarray,
              y: np.ndarray) -> None:  # pragma: no cover - compiled
    """y = the couplings of x's rows, grouped as `step` groups them (the bench times this part of a step)."""
    for b0 in range(0, x.shape[0], GROUP_ROWS):
        b1 = min(x.shape[0], b0 + GROUP_ROWS)
        y[b0:b1] = _convolve(x[b0:b1], length, pair_g, pair_t, w)
