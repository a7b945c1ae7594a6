"""Kernel geometry: symmetry, centre, normalization, the foveal mask and the IOWA patterns."""

import numpy as np
import pytest

from deixis_fields import kernels


@pytest.mark.parametrize("sigma", [2.0, 2.5, 8.0, 10.0, 20.0])
def test_gauss_is_symmetric_centred_and_normalized(sigma):
    support = kernels.support_of(sigma)
    g = kernels.gauss_normalized(sigma, support)
    assert g.size == 2 * support + 1
    assert np.allclose(g, g[::-1])
    assert np.argmax(g) == support
    assert g.sum() == pytest.approx(1.0)


def test_support_is_four_sigma_max():
    assert kernels.support_of(8, 20) == 80
    assert kernels.support_of(8) == 32
    assert kernels.support_of(10) == 40
    assert kernels.support_of(2.5, 5) == 20
    assert kernels.support_of(2) == 8


def test_mexican_hat_integral_and_shape():
    k = kernels.mexican_hat(27, 8, 24, 20)
    assert k.size == 161
    assert np.allclose(k, k[::-1])
    assert k.sum() == pytest.approx(27 - 24)
    assert k[80] > 0 > k[0 + 30]  # excitatory centre, inhibitory surround


def test_conv_matrix_is_linear_zero_padded_convolution():
    k = kernels.mexican_hat(5, 2)
    m = kernels.conv_matrix(k, 31)
    delta = np.zeros(31)
    delta[15] = 1
    out = delta @ m
    assert np.allclose(out[15 - 8 : 15 + 9], k)
    assert out[:7].sum() == 0 and out[24:].sum() == 0
    edge = np.zeros(31)
    edge[0] = 1
    assert np.allclose((edge @ m)[:9], k[8:])  # no wrap-around at the edge
    assert np.allclose(np.convolve(np.arange(31.0), k, mode="same"), np.arange(31.0) @ m)


def test_foveal_mask_is_zero_at_the_centre_sample_and_symmetric():
    s = kernels.foveal_mask(301, 10)
    assert s[150] == 0.0
    assert np.argmin(s) == 150
    assert np.allclose(s, s[::-1])
    assert s[0] == pytest.approx(1.0)
    assert s[160] == pytest.approx(1 - np.exp(-0.5))


def test_iowa_patterns():
    w_ag = kernels.pattern(301, 2.0, -10.0, 8.0, 150)
    assert w_ag[150] == pytest.approx(-8.0)
    assert w_ag[0] == pytest.approx(2.0)
    w_ax = kernels.pattern(301, 0.0, 5.0, 8.0, 150)
    assert w_ax[150] == pytest.approx(5.0) and np.argmax(w_ax) == 150


def test_box_stimulus_plateau_width_and_symmetry():
    smooth = 8 * kernels.gauss_normalized(2.5, 20)
    box = kernels.box_stimulus(301, 150, 27, 1.0, smooth)
    assert np.allclose(box, box[::-1])
    assert box[150] == pytest.approx(8.0)
    raw = kernels.box_stimulus(301, 260, 46, 1.0, np.array([1.0]))
    assert raw.sum() == 46 and raw[260 - 23] == 1 and raw[260 + 22] == 1 and raw[260 + 23] == 0
    near_edge = kernels.box_stimulus(301, 290, 46, 1.0, smooth)  # box runs past the window: cut, no error
    assert near_edge[-1] == pytest.approx(8.0, rel=1e-3)
