"""The retina model's steps as one compiled loop (numba): m steps of a chunk of trials in a single call.

Why one call for many steps: a 2-D trial-step is ~4,000 units and ~10 separable convolutions, a few hundred
µs of arithmetic, so Python's per-call overhead would be a large share; here the detector, the inputs, the
convolutions, the noise's smoothing and the Euler update of every row and step run inside numba, and Python
only draws the noise (one numpy Generator per trial, as the 1-D engine) and reads the events.

Why these loops: every sum has a fixed order (k ascending in a convolution, samples in index order in a
field's total), there is no BLAS, no fast-math and so no fused multiply-adds or reassociation, so the same
inputs give the same bits on any x86-64 whatever OPENBLAS_CORETYPE says; the innermost loops run over a
contiguous row of samples, the form LLVM vectorizes. Convolutions are linear (zero-padded): the padded
buffers' borders are zero and only their middle is written.

The step is IOWA's (iowa-model.md §1.2, §1.8): outputs; the detector on f(r) before integrating (onset:
landing = centroid of f(s); offset: amplitude = c_sacc·Σ offset·f(s) since the last offset); inputs with the
gated stimuli off while a saccade runs; u ← u·(1 − Δt/τ) + Δt/τ·inputs + q·√Δt·(G_σq ∗ ξ). Every Δt/τ is
folded into the coefficients by the engine (retina_engine.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit

# exp in plain IEEE multiplies and adds, no libm call, so the sigmoid's loop vectorizes (891 outputs in 2.7 µs
# where math.exp's took 9.5) and gives the same bits on every x86-64: exp(x) = exp(x/64)^64, exp(x/64) by its
# Taylor series to degree 14 on |x/64| <= 0.625 (truncation < 1e-15), six squarings (relative error < 1e-14).
# x is clamped to [-40, 40]: the sigmoid is then 1 - 4e-18 or 4e-18 at most, where its true value is closer to
# 1 or 0 (a difference no sum of outputs sees). error_model="numpy" on every loop: Python's division check
# (ZeroDivisionError) keeps LLVM from vectorizing any loop that divides.
EXP_CLAMP = 40.0


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _exp(x: float) -> float:  # pragma: no cover - compiled
    x = x if x > -EXP_CLAMP else -EXP_CLAMP
    x = (x if x < EXP_CLAMP else EXP_CLAMP) * 0.015625
    p = 1.0 / 87178291200.0
    p = p * x + 1.0 / 6227020800.0
    p = p * x + 1.0 / 479001600.0
    p = p * x + 1.0 / 39916800.0
    p = p * x + 1.0 / 3628800.0
    p = p * x + 1.0 / 362880.0
    p = p * x + 1.0 / 40320.0
    p = p * x + 1.0 / 5040.0
    p = p * x + 1.0 / 720.0
    p = p * x + 1.0 / 120.0
    p = p * x + 1.0 / 24.0
    p = p * x + 1.0 / 6.0
    p = p * x + 0.5
    p = p * x + 1.0
    p = p * x + 1.0
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    return p * p


@njit(cache=True, nogil=True, error_model="numpy")
def sigmoid(u: np.ndarray, beta: float, f: np.ndarray) -> None:  # pragma: no cover - compiled
    """f = 1/(1 + exp(−β·u)) elementwise (1-d views), with _exp."""
    for i in range(u.size):
        f[i] = 1.0 / (1.0 + _exp(-beta * u[i]))


@njit(cache=True, nogil=True, error_model="numpy")
def _separable(src: np.ndarray, taps: np.ndarray, S: int, pads: np.ndarray, tmps: np.ndarray, H: np.ndarray,
               a: np.ndarray) -> None:  # pragma: no cover - compiled
    """a[:ny·nx] = (taps ⊗ taps) ∗ src, zero-padded: a pass along x, then one along y, each as one long loop; the
    caller adds it or puts it where it goes (why not a flag here: a constant flag is a numba literal, and each
    literal value compiled the whole function again, seconds of a cold start).

    Why long loops: over a 33-sample row a vectorized loop is mostly its set-up (a 891 × 13 pass took 13 µs
    row by row, 3 µs as one loop). So the x pass runs over the rows laid end to end with 2·S zeros between
    them (pads[S], row stride nx + 2S; the values that straddle two rows are computed and never read), the
    y pass over the rows of tmps[S], (ny + 2S) × nx with S zero rows above and below. Each S has its own
    buffers, whose padding is never written and stays zero; sums run over k ascending, as a direct sum."""
    ny, nx = src.shape
    P, K = nx + 2 * S, 2 * S + 1
    pad, tmp = pads[S], tmps[S]
    for y in range(ny):
        _put(pad[y * P + S:y * P + S + nx], src[y])
    _taps(pad, taps, H, ny * P - 2 * S, K, S - S + 1)  # stride 1 as an int64, not a literal: one compile of _taps
    for y in range(ny):
        _put(tmp[(S + y) * nx:(S + y + 1) * nx], H[y * P:y * P + nx])
    _taps(tmp, taps, a, ny * nx, K, nx)


@njit(cache=True, nogil=True, error_model="numpy")
def _put(out: np.ndarray, a: np.ndarray) -> None:  # pragma: no cover - compiled
    for i in range(out.size):
        out[i] = a[i]


@njit(cache=True, nogil=True, error_model="numpy")
def _taps(a: np.ndarray, taps: np.ndarray, out: np.ndarray, L: int, K: int,
          stride: int) -> None:  # pragma: no cover - compiled
    """out[i] = Σ_k taps[k]·a[i + k·stride] for i < L, k ascending (one pass of a separable convolution).

    Tap by tap over the whole row, each tap's input a view of `a` that starts at its offset, so the inner loop
    indexes both arrays by the range's own variable: numba then knows the index is not negative (no wraparound
    select per access) and LLVM vectorizes the loop. Indexed as a[i + k·stride] it stayed scalar (the model's
    four pass shapes: 14.6 µs of CPU against 58.7, alternated in one process; the same bits)."""
    c, o = taps[0], out[:L]
    a0 = a[:L]
    for i in range(L):
        o[i] = c * a0[i]
    for k in range(1, K):
        c = taps[k]
        ak = a[k * stride:k * stride + L]
        for i in range(L):
            o[i] += c * ak[i]


def scratch(ny: int, nx: int, smax: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """_separable's buffers for supports up to smax: pads, tmps (one per S, zero), H and a row of the field."""
    return (np.zeros((smax + 1, ny * (nx + 2 * smax))), np.zeros((smax + 1, (ny + 2 * smax) * nx)),
            np.zeros(ny * (nx + 2 * smax)), np.zeros(ny * nx))


@njit(cache=True, nogil=True, error_model="numpy")
def smooth(raw: np.ndarray, F: int, ny: int, nx: int, nz_S: np.ndarray, nz_taps: np.ndarray, nz_on: np.ndarray,
           pads: np.ndarray, tmps: np.ndarray, H: np.ndarray, a: np.ndarray) -> None:  # pragma: no cover - compiled
    """raw (m, D) of one trial: each step's field noise replaced by G_σq ∗ ξ, field by field, in place (the
    noise thread runs this while the step integrates). A field whose noise is 0 (nz_on[f] == 0) is skipped: its
    normals are drawn all the same, so every other field's noise is the same bits, and multiplied by 0."""
    n = ny * nx
    for j in range(raw.shape[0]):
        rj = raw[j]
        for f in range(F):
            if nz_on[f] == 0:
                continue
            seg = rj[f * n:(f + 1) * n]
            _separable(seg.reshape(ny, nx), nz_taps[f], nz_S[f], pads, tmps, H, a)
            _put(seg, a[:n])


@njit(cache=True, nogil=True, error_model="numpy")
def _total(a: np.ndarray) -> float:  # pragma: no cover - compiled
    s = 0.0
    for v in a.ravel():
        s += v
    return s


@njit(cache=True, nogil=True, error_model="numpy")
def run(U, V, in_sacc, done, acc, t0, m, raw, decF, betaF, ampF, decN, betaN, ampN, extF, suppF, extN, suppN,
        GI, NN, FN, pat_node, pat_field, pat, fov_field, fov_node, fov_w, g_tgt, g_S, g_taps, gs_group, gs_src,
        gs_coef, gs_mask, masks, r_idx, s_idx, on, off, first, offx, offy, xs, ys, ev, pads, tmps, H, row):
    # pragma: no cover - compiled
    """m steps (t0 + 1 .. t0 + m) of every row of U (B, F, ny, nx) and V (B, N); events into ev, their count
    returned (columns: row, step, kind 0 onset / 1 offset, landing x, landing y, amplitude x, amplitude y).
    raw (B, m, D): each step's noise, the fields' already smoothed (`smooth`); pads..row: `scratch`'s."""
    B, F, ny, nx = U.shape
    N = V.shape[1]
    buf = np.empty((ny, nx))
    fF = np.empty((F, ny, nx))
    inpF = np.empty((F, ny, nx))
    fN, inpN, sumF = np.empty(N), np.empty(N), np.empty(F)
    n_ev = 0
    G, P, Q = g_tgt.size, pat_node.size, fov_node.size
    for b in range(B):
        for j in range(m):
            if done[b]:
                break
            t = t0 + j + 1
            u, v = U[b], V[b]
            for f in range(F):
                sigmoid(u[f].ravel(), betaF[f], fF[f].ravel())
            for n in range(N):
                fN[n] = 1.0 / (1.0 + _exp(-betaN[n] * v[n]))
            fs = fF[s_idx]
            r = fN[r_idx]
            if not in_sacc[b] and r >= on:
                tot, lx, ly = _total(fs), 0.0, 0.0
                for y in range(ny):
                    for x in range(nx):
                        lx += fs[y, x] * xs[x]
                        ly += fs[y, x] * ys[y]
                in_sacc[b] = True
                ev[n_ev, 0], ev[n_ev, 1], ev[n_ev, 2] = b, t, 0
                ev[n_ev, 3], ev[n_ev, 4] = (lx / tot, ly / tot) if tot > 0 else (np.nan, np.nan)
                ev[n_ev, 5], ev[n_ev, 6] = np.nan, np.nan
                n_ev += 1
            elif in_sacc[b] and r < off:
                in_sacc[b] = False
                ev[n_ev, 0], ev[n_ev, 1], ev[n_ev, 2] = b, t, 1
                ev[n_ev, 3], ev[n_ev, 4] = np.nan, np.nan
                ev[n_ev, 5], ev[n_ev, 6] = acc[b, 0], acc[b, 1]
                n_ev += 1
                acc[b, 0], acc[b, 1] = 0.0, 0.0
                if first:
                    done[b] = True
                    break
            ax, ay = 0.0, 0.0
            for y in range(ny):
                for x in range(nx):
                    ax += offx[x] * fs[y, x]
                    ay += offy[y] * fs[y, x]
            acc[b, 0] += ax
            acc[b, 1] += ay
            gate = 0.0 if in_sacc[b] else 1.0
            for f in range(F):
                sumF[f] = _total(fF[f])
            for n in range(N):
                s = extN[n] + gate * suppN[n]
                for k in range(N):
                    s += NN[k, n] * fN[k]
                for k in range(F):
                    s += FN[k, n] * sumF[k]
                inpN[n] = s
            for q in range(Q):
                w, ff = fov_w[q].ravel(), fF[fov_field[q]].ravel()
                s = 0.0
                for i in range(w.size):
                    s += w[i] * ff[i]
                inpN[fov_node[q]] += s
            for f in range(F):
                g = 0.0
                for k in range(F):
                    g += GI[k, f] * sumF[k]
                e, sp, o = extF[f].ravel(), suppF[f].ravel(), inpF[f].ravel()
                for i in range(o.size):
                    o[i] = (e[i] + gate * sp[i]) + g
            for p in range(P):
                c, pt, o = fN[pat_node[p]], pat[p].ravel(), inpF[pat_field[p]].ravel()
                for i in range(o.size):
                    o[i] += c * pt[i]
            for gi in range(G):
                first_src = True
                for si in range(gs_group.size):
                    if gs_group[si] != gi:
                        continue
                    c, src, mk, bf = gs_coef[si], fF[gs_src[si]].ravel(), gs_mask[si], buf.ravel()
                    if mk >= 0:
                        mask = masks[mk].ravel()
                        if first_src:
                            for i in range(bf.size):
                                bf[i] = c * src[i] * mask[i]
                        else:
                            for i in range(bf.size):
                                bf[i] += c * src[i] * mask[i]
                    elif first_src:
                        for i in range(bf.size):
                            bf[i] = c * src[i]
                    else:
                        for i in range(bf.size):
                            bf[i] += c * src[i]
                    first_src = False
                _separable(buf, g_taps[gi], g_S[gi], pads, tmps, H, row)
                o = inpF[g_tgt[gi]].ravel()
                for i in range(o.size):
                    o[i] += row[i]
            rb = raw[b, j]
            for f in range(F):
                z = rb[f * ny * nx:(f + 1) * ny * nx]
                de, am, uf, o = decF[f], ampF[f], u[f].ravel(), inpF[f].ravel()
                for i in range(uf.size):
                    uf[i] = (uf[i] * de + o[i]) + am * z[i]
            base = F * ny * nx
            for n in range(N):
                v[n] = (v[n] * decN[n] + inpN[n]) + ampN[n] * rb[base + n]
    return n_ev
