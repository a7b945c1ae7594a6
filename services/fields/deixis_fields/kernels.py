"""Kernel, mask and pattern geometry on a sampled 1-D space, in sample units (IOWA: 1 unit = 0.1 deg).

Everything here is pure numpy and is built once per parameter set; the engine only multiplies. Kernels are
sampled, sum-normalized Gaussians truncated at ±round(4·σ_max) as in the IOWA model, so that their geometry
(symmetry, centre, normalization) can be tested directly, the one place where index slips hide.
"""

from __future__ import annotations

import numpy as np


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
        g = np.exp(-0.5 * (d / sigma) ** 2)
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
    return 1.0 - np.exp(-0.5 * (x / sigma) ** 2)


def pattern(n: int, offset: float, amplitude: float, sigma: float, centre: float) -> np.ndarray:
    """offset + amplitude·exp(−(x − centre)²/2σ²), un-normalized, with x and centre in sample indices."""
    x = np.arange(n, dtype=np.float64)
    if sigma <= 0 or amplitude == 0:
        return np.full(n, float(offset))
    return offset + amplitude * np.exp(-0.5 * ((x - centre) / sigma) ** 2)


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
    smooth = np.convolve(world, smoothing, mode="same")
    return smooth[support : support + n]
