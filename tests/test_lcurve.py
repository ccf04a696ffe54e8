"""L-curve curvature and corner (paper Eq. 12–13, Hansen 1992) on curves with known answers."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from numpy.testing import assert_allclose

from vbi.identification import lcurve


def _curve(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Norms whose logarithms are the given coordinates."""
    return np.exp(x), np.exp(y)


def test_curvature_of_a_circle_converges_to_the_inverse_radius():
    radius = 2.5
    errors = []
    for n in (41, 81):
        t = np.linspace(-np.pi, -np.pi / 2, n)  # quarter circle, counter-clockwise as λ grows
        kappa = lcurve.curvature(*_curve(radius * np.cos(t), radius * np.sin(t)))
        errors.append(np.abs(kappa[3:-3] * radius - 1.0).max())  # interior: centred fits
    # the second derivative of a local cubic fit over 7 points is O(Δt²) accurate
    assert errors[0] < 3e-3
    assert 3.5 < errors[0] / errors[1] < 4.5


def test_curvature_does_not_depend_on_the_parametrisation():
    """A non-uniform grid (same curve, warped parameter) gives the same curvature."""
    s = np.linspace(0.0, 1.0, 61)
    for t in (s, s**1.5):
        x, y = np.log1p(np.exp(12 * t - 6)), np.log1p(np.exp(6 - 12 * t))
        kappa = lcurve.curvature(*_curve(x, y))
        reference_t = np.linspace(0.0, 1.0, 2001)
        xr = np.log1p(np.exp(12 * reference_t - 6))
        yr = np.log1p(np.exp(6 - 12 * reference_t))
        dx, dy = np.gradient(xr, reference_t), np.gradient(yr, reference_t)
        ddx, ddy = np.gradient(dx, reference_t), np.gradient(dy, reference_t)
        exact = np.interp(t, reference_t, (dx * ddy - ddx * dy) / np.hypot(dx, dy) ** 3)
        # smoothing over 7 points of a curvature peak ~5 points wide: measured 1.6 % (uniform)
        # and 2.2 % (warped) of the peak; the corner (the maximum) is where it should be
        assert_allclose(kappa[3:-3], exact[3:-3], atol=0.03 * exact.max())
        assert np.argmax(kappa) == np.argmax(exact)


def test_corner_of_a_symmetric_l_curve_is_its_centre():
    """x = ln(1 + e^t), y = ln(1 + e^−t): symmetric about t = 0, where the corner is."""
    t = np.linspace(-10.0, 10.0, 41)
    lam = np.exp(t)
    curve = lcurve.corner(lam, *_curve(np.log1p(np.exp(t)), np.log1p(np.exp(-t))))
    assert curve.fallback is None
    assert curve.corner == 20
    assert curve.lam_corner == pytest.approx(1.0)
    assert curve.curvature[20] > 0


def test_straight_line_falls_back_to_the_point_nearest_the_origin(caplog):
    lam = np.logspace(-5, 5, 41)
    x = np.linspace(0.0, 4.0, 41)
    y = 4.0 - x - 1e-3 * x**2  # almost straight, bending the wrong way (κ < 0)
    logger = logging.getLogger("vbi.identification.lcurve")
    logger.addHandler(caplog.handler)  # direct: independent of propagation set by other code
    try:
        with caplog.at_level(logging.WARNING, logger=logger.name):
            curve = lcurve.corner(lam, *_curve(x, y))
    finally:
        logger.removeHandler(caplog.handler)
    assert curve.fallback is not None and "positive curvature" in curve.fallback
    assert "L-curve" in caplog.text
    scaled = x / 4.0, (y - y.min()) / (y.max() - y.min())
    assert curve.corner == int(np.argmin(scaled[0] ** 2 + scaled[1] ** 2))


def test_unbracketed_corner_is_reported():
    """Only the over-fitting arm: the curvature grows to the large-λ end of the grid."""
    t = np.linspace(-10.0, -1.0, 41)
    curve = lcurve.corner(np.exp(t), *_curve(np.log1p(np.exp(t)), np.log1p(np.exp(-t))))
    assert curve.fallback is not None and "large-λ end" in curve.fallback


def test_plot_marks_the_corner():
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.linspace(-10.0, 10.0, 41)
    curve = lcurve.corner(np.exp(t), *_curve(np.log1p(np.exp(t)), np.log1p(np.exp(-t))))
    ax = curve.plot()
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    marker = ax.get_lines()[1]
    assert_allclose(marker.get_xdata(), [curve.residual_norm[curve.corner]])
    plt.close(ax.figure)


def test_plateau_at_small_lambda_is_not_a_corner():
    """Data that see the forces directly: both norms stand still at small λ, then an L.

    The fits that straddle the edge of the plateau give a large spurious curvature; the
    corner must still be the centre of the L (index 12 + 20).
    """
    t = np.linspace(-10.0, 10.0, 41)
    x, y = np.log1p(np.exp(t)), np.log1p(np.exp(-t))
    plateau = 12
    x = np.r_[np.full(plateau, x[0]), x]
    y = np.r_[np.full(plateau, y[0]), y]
    lam = np.exp(np.r_[t[0] - 0.5 * np.arange(plateau, 0, -1), t])
    curve = lcurve.corner(lam, *_curve(x, y))
    assert curve.fallback is None
    assert curve.corner == plateau + 20
    assert np.all(curve.curvature[: plateau - 3] == 0.0)  # standing still: κ set to 0


@pytest.mark.parametrize(("n_points", "window", "order"), [(41, 7, 3), (7, 7, 3), (9, 5, 3),
                                                          (20, 5, 2)])
def test_savgol_derivatives_match_scipy(n_points, window, order):
    # Reference: scipy.signal.savgol_filter(mode="interp"), an independent implementation of
    # the same least-squares fits; both solve small well-conditioned systems, so they agree to
    # rounding (1e-12 of the largest derivative).
    import scipy.signal

    values = np.cumsum(np.random.default_rng(5).normal(size=(2, n_points)), axis=1)
    first, second = lcurve._savgol_derivatives(values, window, order)
    for deriv, ours in ((1, first), (2, second)):
        reference = scipy.signal.savgol_filter(values, window, order, deriv=deriv,
                                               mode="interp", axis=1)
        assert_allclose(ours, reference, rtol=0.0, atol=1e-12 * np.abs(reference).max())
