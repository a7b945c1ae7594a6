"""The single-trial step's pointwise work in three compiled loops (numba), bit-identical to the numpy calls.

Why: one trial's step is bound by the number of calls, not by flops (dynamics.py). Between the calls that stay
in numpy (tanh, the pooled product, the two transforms) every other term of a step is one jitted loop:

* `pre`: Σ f(s) for the saccade integrator, the pools (np.add.reduceat's own pairwise summation, to the bit)
  and the transform's input rows (the unmasked fields copied, each masked one multiplied by its mask);
* `spectral`: the kernel spectra's product, summed over sources in einsum's order (no fused multiply-adds);
* `post`: the couplings added to the inputs, u ← (u·(1 − Δt/τ) + inputs) + noise, and the next β·u/2.

Every operation is the same IEEE operation in the same order as the numpy path it replaces (tests compare
the two paths bit for bit), so a trial does not change with the path it took. tanh stays numpy's (its SIMD
implementation is not libm's), the pooled product stays BLAS's (its summation order is OpenBLAS's own).

Compiled on first use and cached on disk (`cache=True`), so a service pays the compile once per install.
"""

from __future__ import annotations

import numpy as np
from numba import njit

PW_BLOCKSIZE = 128  # numpy's pairwise summation block (numpy/_core/src/umath/loops_utils.h.src)


@njit(cache=True, nogil=True)
def _pairwise(a: np.ndarray, lo: int, n: int) -> float:  # pragma: no cover - compiled
    """numpy's pairwise_sum of a[lo:lo + n] (the same association, so the same bits)."""
    if n < 8:
        res = -0.0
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
    return _pairwise(a, lo, n2) + _pairwise(a, lo + n2, n - n2)


@njit(cache=True, nogil=True)
def pre(f: np.ndarray, acc: np.ndarray, s0: int, starts: np.ndarray, head: np.ndarray, x: np.ndarray,
        p0: int, n_plain: int, m_starts: np.ndarray, masks: np.ndarray) -> None:  # pragma: no cover - compiled
    """acc += f[s0:]; head = np.add.reduceat(f, starts); x = [f[p0:p0 + n_plain] | f[m:m + n]·mask ...]."""
    for i in range(acc.size):
        acc[i] += f[s0 + i]
    P, D = starts.size, f.size
    for k in range(P):
        s = starts[k]
        e = starts[k + 1] if k + 1 < P else D
        head[k] = f[s] + _pairwise(f, s + 1, e - s - 1) if e - s > 1 else f[s]
    for i in range(n_plain):
        x[i] = f[p0 + i]
    n = masks.shape[1]
    for j in range(m_starts.size):
        o, m = n_plain + j * n, m_starts[j]
        for i in range(n):
            x[o + i] = f[m + i] * masks[j, i]


@njit(cache=True, nogil=True)
def spectral(s: np.ndarray, w: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """out[t] = Σ_g s[g]·w[g, t] in g order (einsum 'gf,gtf->tf' on the spectra's float pairs)."""
    G, T, F = w.shape
    for t in range(T):
        for i in range(F):
            out[t, i] = s[0, i] * w[0, t, i]
        for g in range(1, G):
            for i in range(F):
                out[t, i] += s[g, i] * w[g, t, i]


@njit(cache=True, nogil=True)
def post(u: np.ndarray, decay: np.ndarray, inp: np.ndarray, y: np.ndarray, n: int, noise: np.ndarray, k: int,
         f: np.ndarray, half_beta: np.ndarray) -> None:  # pragma: no cover - compiled
    """inp[t·n:(t + 1)·n] += y[t, :n]; u = (u·decay + inp) + noise[k]; f = u·β/2 (the next step's tanh input)."""
    for t in range(y.shape[0]):
        o = t * n
        for i in range(n):
            inp[o + i] += y[t, i]
    for i in range(u.size):
        u[i] = (u[i] * decay[i] + inp[i]) + noise[k, i]
        f[i] = u[i] * half_beta[i]
