"""The particle histograms' kernels, worked out by hand: fixed binomial passes, the wide
kernel of three box passes, and the variance that follows a cloud."""

from __future__ import annotations

import numpy as np

from hmapsearch.density.kde import blur, kde_variance, smooth
from hmapsearch.density.pfilter import ess

H = np.array([[1.0, 1.0], [1.0, 0.0]])


def test_the_smoothing_by_hand():
    # a point mass in the middle of an open 3 x 3 map: [1, 2, 1] / 4 along each axis
    p = np.zeros((3, 3))
    p[1, 1] = 1.0
    smooth(p, np.ones((3, 3)), 1)
    np.testing.assert_allclose(p, np.outer([1, 2, 1], [1, 2, 1]) / 16, rtol=1e-12)
    # on H = [[1, 1], [1, 0]] from (0, 0): columns [2, 1] / 4, then rows; (1, 1) has H = 0
    # and gets nothing; what left the map is dropped, the rest renormalised to the mass 1
    p = np.array([[1.0, 0.0], [0.0, 0.0]])
    smooth(p, H, 1)
    np.testing.assert_allclose(p, [[0.5, 0.25], [0.25, 0.0]], rtol=1e-12)
    q = p.copy()
    smooth(q, H, 0)  # no pass: unchanged
    np.testing.assert_array_equal(q, p)


def test_the_wide_kernel_by_hand():
    # variance 2 per axis: three boxes of radius 1, [1, 1, 1] / 3 convolved three times,
    # [1, 3, 6, 7, 6, 3, 1] / 27 along each axis (variance 3 x 2/3 = 2)
    p = np.zeros((9, 9))
    p[4, 4] = 1.0
    blur(p, np.ones((9, 9)), 2.0)
    k = np.array([0, 1, 3, 6, 7, 6, 3, 1, 0]) / 27
    np.testing.assert_allclose(p, np.outer(k, k), rtol=1e-12, atol=1e-15)
    # variance 3.5: radii 1 (2/3) and 2 (2) mixed, one box of 1 and two of 2 = 4.67 or two
    # of 1 and one of 2 = 3.33, the nearer; H = 0 keeps nothing, the rest renormalised
    h = np.ones((9, 9))
    h[:, 0] = 0.0
    p = np.zeros((9, 9))
    p[4, 4] = 1.0
    blur(p, h, 3.5)
    one = np.convolve(np.convolve([1, 1, 1], [1, 1, 1]), [1, 1, 1, 1, 1]) / 45
    expect = np.outer(one, one)
    expect[:, 0] = 0.0
    np.testing.assert_allclose(p, expect / expect.sum(), rtol=1e-12, atol=1e-15)
    # below 1.5 cells²: round(2 var) binomial passes
    q = np.zeros((3, 3))
    q[1, 1] = 1.0
    blur(q, np.ones((3, 3)), 0.5)
    np.testing.assert_allclose(q, np.outer([1, 2, 1], [1, 2, 1]) / 16, rtol=1e-12)


def test_the_kernel_follows_the_cloud():
    # bandwidth b, A cells with mass, N effective particles: variance b A / N, capped at 25
    p = np.zeros((5, 5))
    p[0, :4] = 0.25
    assert kde_variance(p, 8.0, 2.0) == 1.0
    assert kde_variance(p, 8.0, 0.0) == 0.0
    assert kde_variance(p, 0.01, 2.0) == 25.0
    # equal weights: N effective particles; all weight on one: 1
    np.testing.assert_allclose(ess(np.full(40, 0.025)), 40.0, rtol=1e-12)
    assert ess(np.array([0.0, 1.0, 0.0])) == 1.0 and ess(np.zeros(3)) == 0.0
