"""Kernel, mask and pattern geometry on a sampled 1-D space, in sample units (IOWA: 1 unit = 0.1 deg).

Everything here is pure numpy and is built once per parameter set; the engine only multiplies. Kernels are
sampled, sum-normalized Gaussians truncated at ±round(4·σ_max) as in the IOWA model, so that their geometry
(symmetry, centre, normalization) can be tested directly, the one place where index slips hide.
"""

from __future__ import annotations

import math

import numpy as np


def exp(x: np.ndarray) -> np.ndarray:
    """e**x element by element through the C library's exp, not numpy's.

    Why: numpy picks its SIMD exp by the CPU's features at run time (AVX2 and AVX-512 machines give different
    last bits), and every kernel, pattern and stimulus is built from exp, so the same seed would give other
    trials on another CPU. These arrays are built once per parameter or stimulus set, so the scalar loop costs
    microseconds.
    """
    x = np.asarray(x, np.float64)
    return np.fromiter((math.exp(v) for v in x.ravel().tolist()), np.float64, x.size).reshape(x.shape)


def support_of(*sigmas: float, multiplier: float = 4.0) -> int:
    """Half-width of a kernel: round(4·σ_max), at least 0."""
    positive = [s for s in sigmas if s and s > 0]
    return round(multiplier * max(positive)) if positive else 0


def gauss_normalized(sigma: float, support: int) -> np.ndarray:
    """A sum-normalized sampled Gaussian over offsets -support..support (2·support+1 values)."""
    d = np.arange(-support, support + 1, dtype=np.float64)
    if sigma <= 0:
        g = (d == 0).astype(np.float64)
    else:
        g = exp(-0.5 * (d / sigma) ** 2)
    return g / g.sum()


def mexican_hat(
    c_exc: float, sigma_exc: float, c_inh: float = 0.0, sigma_inh: float = 0.0, support: int | None = None
) -> np.ndarray:
    """Eq. (3) without its global term: c_exc·N(σ_exc) − c_inh·N(σ_inh), sampled over ±support.

    The paper writes the continuous normalization c/(√(2π)σ); for σ ≥ 2 units the sum-normalized sampled
    form used here (and by COSIVINA) differs from it by less than 1e-6 relative.
    """
    if support is None:
        support = support_of(sigma_exc, sigma_inh)
    k = c_exc * gauss_normalized(sigma_exc, support)
    if c_inh:
        k = k - c_inh * gauss_normalized(sigma_inh, support)
    return k


def ordered_dot(weights: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Σ_k weights[k]·rows[k], k ascending, one rounded multiply and one rounded add at a time.

    Why not `weights @ rows`: a BLAS product's summation order and its use of fused multiply-adds are the
    CPU kernel's choice (OpenBLAS picks one per processor, and OPENBLAS_CORETYPE overrides it), so the same
    model compiled on two machines would differ in the last bits and every trial after. Elementwise IEEE
    operations in a fixed order give the same bits on every machine. Used only where the engine compiles.
    """
    out = np.zeros(rows.shape[1:], np.result_type(weights, rows, np.float64))
    for w, row in zip(np.asarray(weights, np.float64), rows, strict=True):
        out += w * row
    return out


def conv_matrix(kernel: np.ndarray, n_src: int, n_tgt: int | None = None) -> np.ndarray:
    """Linear (zero-padded, non-circular) convolution as a matrix M with target = source @ M.

    M[j, i] = kernel[(i − j) + support]; the kernel is centred (odd length).
    """
    n_tgt = n_src if n_tgt is None else n_tgt
    if kernel.ndim != 1 or kernel.size % 2 != 1:
        raise ValueError("kernel must be 1-D with an odd number of samples")
    support = kernel.size // 2
    j = np.arange(n_src)[:, None]
    i = np.arange(n_tgt)[None, :]
    d = i - j
    inside = np.abs(d) <= support
    m = np.zeros((n_src, n_tgt))
    m[inside] = kernel[(d + support)[inside]]
    return m


def offsets(n: int) -> np.ndarray:
    """Sample offsets from the centre sample (the fovea): -(n-1)/2 .. (n-1)/2; n must be odd."""
    if n % 2 != 1:
        raise ValueError("the space needs an odd number of samples so that one sample is the centre")
    return np.arange(n, dtype=np.float64) - (n - 1) / 2


def foveal_mask(n: int, sigma: float) -> np.ndarray:
    """S(x) = 1 − exp(−x²/2σ²): 0 at the centre sample, → 1 in the periphery."""
    x = offsets(n)
    return 1.0 - exp(-0.5 * (x / sigma) ** 2)


def pattern(n: int, offset: float, amplitude: float, sigma: float, centre: float) -> np.ndarray:
    """offset + amplitude·exp(−(x − centre)²/2σ²), un-normalized, with x and centre in sample indices."""
    x = np.arange(n, dtype=np.float64)
    if sigma <= 0 or amplitude == 0:
        return np.full(n, float(offset))
    return offset + amplitude * exp(-0.5 * ((x - centre) / sigma) ** 2)


def gauss_stimulus(n: int, amplitude: float, sigma: float, centre: float) -> np.ndarray:
    """An un-normalized Gaussian bump of height `amplitude` at fractional index `centre`."""
    return pattern(n, 0.0, amplitude, sigma, centre)


def box_stimulus(n: int, centre: int, width: int, amplitude: float, smoothing: np.ndarray) -> np.ndarray:
    """A boxcar of `width` samples at integer index `centre`, smoothed by `smoothing` on a padded world.

    The box covers indices centre − width//2 .. centre − width//2 + width − 1 (odd widths are symmetric).
    Smoothing happens on an array padded by the kernel's support, so a box near the edge of the window is
    smoothed as in IOWA's larger world array, and then the window is cut out.
    """
    support = smoothing.size // 2
    world = np.zeros(n + 2 * support)
    lo = centre - width // 2 + support
    hi = lo + width
    world[max(lo, 0) : max(min(hi, world.size), 0)] = amplitude
    # the window's samples of world ∗ smoothing, tap by tap (np.convolve's inner products are BLAS dots,
    # whose order is the CPU kernel's: ordered_dot says why that matters)
    out = np.zeros(n)
    for k, tap in enumerate(smoothing[::-1]):
        out += tap * world[k : k + n]
    return out
