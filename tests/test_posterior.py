"""Tests of vbi.identification.posterior (profile bands to the chord, IRI from draws) and of
the ``--iri-threshold`` parsing of the command line."""

from __future__ import annotations

import argparse

import numpy as np
import pytest
from numpy.testing import assert_allclose

import vbi
from vbi.cli.iri_uncertainty import threshold_list
from vbi.errors import ParameterError
from vbi.identification.posterior import draws_of, iri_uncertainty, profile_bands


def _profile(n=3001, length=60.0, seed=0):
    rng = np.random.default_rng(seed)
    x = np.linspace(0.0, length, n)
    z = vbi.iso8608_profile("B", length, seed=rng, spacing=x[1] - x[0]).z[:n]
    return x, z


def test_bands_ignore_offset_and_grade_of_each_draw():
    """Draws that differ from one profile only by a line a + b x (the unobservable rigid-body
    part) have a zero-width band relative to the chord, centred on the chord-referenced
    profile (the chord written out here: x = 10 and 50 m are samples of the grid)."""
    x, z = _profile()
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(2, 50, 1))
    draws = z[None] + a + b * x[None]
    bands = profile_bands(x, draws, 10.0, 50.0)
    inside = (x >= 10.0) & (x <= 50.0)
    i_a, i_b = np.searchsorted(x, [10.0, 50.0])
    assert_allclose(x[[i_a, i_b]], [10.0, 50.0], atol=1e-12)
    expected = (z - (z[i_a] + (x - 10.0) / 40.0 * (z[i_b] - z[i_a])))[inside]
    scale = np.abs(expected).max()
    assert_allclose(bands.mean, expected, atol=1e-9 * scale)
    assert_allclose(bands.upper - bands.lower, 0.0, atol=1e-9 * scale)
    assert bands.reference == (10.0, 50.0)


def test_band_quantiles_of_gaussian_draws():
    """Independent N(0, s²) draws off the chord's ends: the 95 % band is ±1.96 s to the
    sampling error of a quantile from 20000 draws (≈ 1 %, asserted at 5 %)."""
    x = np.linspace(0.0, 10.0, 11)
    rng = np.random.default_rng(2)
    draws = 0.3 * rng.standard_normal((20000, 11))
    draws[:, [0, -1]] = 0.0  # the chord's ends carry no variance: the chord is zero
    bands = profile_bands(x, draws, 0.0, 10.0)
    assert_allclose(bands.upper[1:-1], 1.96 * 0.3, rtol=0.05)
    assert_allclose(bands.lower[1:-1], -1.96 * 0.3, rtol=0.05)
    assert_allclose(bands.std[1:-1], 0.3, rtol=0.03)


def test_iri_exceedance_of_scaled_draws():
    """IRI is positively homogeneous (the golden car is linear and the slope is rectified):
    IRI(c z) = c IRI(z). Draws c_k z give per segment P(IRI > T) = share of c_k > T / IRI(z),
    and the interval's ends are the quantiles of c times IRI(z)."""
    x, z = _profile()
    reference = vbi.iri_segments(vbi.Profile(x, z), 20.0).values
    scales = np.linspace(0.5, 1.5, 201)
    draws = scales[:, None] * z[None]
    threshold = float(np.median(reference))
    result = iri_uncertainty(x, draws, 20.0, [threshold], level=0.9)
    assert_allclose(result.values, scales[:, None] * reference[None], rtol=1e-9)
    expected = (scales[:, None] > threshold / reference[None]).mean(axis=0)
    assert_allclose(result.exceedance[:, 0], expected, atol=1e-12)
    assert_allclose(result.lower, np.quantile(scales, 0.05) * reference, rtol=1e-9)
    assert_allclose(result.upper, np.quantile(scales, 0.95) * reference, rtol=1e-9)
    assert_allclose(result.mean, reference, rtol=1e-9)  # mean of the scales is 1


def test_bad_input():
    x, z = _profile(n=301, length=6.0)
    with pytest.raises(ParameterError, match="columns"):
        profile_bands(x, np.zeros((3, 10)), 0.0, 5.0)
    with pytest.raises(ParameterError, match="thresholds"):
        iri_uncertainty(x, z[None], 2.0, [-1.0])
    with pytest.raises(ParameterError, match="fewer than 2"):
        profile_bands(x, z[None], 100.0, 200.0)

    class NoDraws:
        method = "dp"
        info: dict = {}

    with pytest.raises(ParameterError, match="method='road'"):
        draws_of(NoDraws())


def test_threshold_option():
    assert threshold_list("2.7,3.5") == (2.7, 3.5)
    for bad in ("", "a,b", "2.7,-1", "nan"):
        with pytest.raises(argparse.ArgumentTypeError, match="threshold"):
            threshold_list(bad)


def test_threshold_draws_for_a_method_without_draws_on_damped_contact_elements():
    """``--iri-threshold`` after ``--method dp`` on a laboratory vehicle (damped contact
    elements, which the road prior refuses): the draws come from a second identification with
    the Matérn-3/2 prior, one per sample and axle."""
    from vbi.cli.iri_uncertainty import _draws
    from vbi.identification.registry import DEFAULT_DRAWS
    from vbi.study.cases import LabCase, crossing_of

    crossing = crossing_of(LabCase(vehicle="lab-v1", speed=1.63))
    measurement, vehicle = crossing.run().measurement, crossing.measured_vehicle
    plain = vbi.identify(measurement, vehicle, lam="gcv")
    args = argparse.Namespace(initial_state="rest")
    draws, source = _draws(plain, measurement, vehicle, args)
    assert draws.shape == (DEFAULT_DRAWS, measurement.n_samples, 2)
    assert source == ("a second identification (method dp has none): lam matern-ml, "
                      "method matern")
    with pytest.raises(ParameterError, match="undamped"):
        vbi.identify(measurement, vehicle, lam="road-ml", method="road")
