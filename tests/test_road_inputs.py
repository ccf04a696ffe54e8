"""Deterministic road inputs (step, ramp, bump, sine): closed forms, tyre patch, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import vbi
from vbi import Profile, Scenario, load_vehicle, simulate
from vbi.errors import ParameterError
from vbi.profiles import bump_profile, moving_average, ramp_profile, sine_profile, step_profile


def test_step_and_its_tyre_patch_ramp():
    profile = step_profile(20.0, 8.0, 0.03)
    assert_allclose(profile.height([0.0, 7.98, 8.0, 19.0]), [0.0, 0.0, 0.03, 0.03], atol=1e-15)
    # the 0.24 m patch averages the step into a ramp centred on it (exact mean of the
    # piecewise-linear profile): h (1/2 + s / 0.24) within ±0.12 m, up to the one-interval rise
    smooth = moving_average(profile, 0.24)
    s = np.array([-0.1, -0.05, 0.05, 0.1])
    expected = 0.03 * (0.5 + s / 0.24)
    assert_allclose(smooth.height(8.0 - 0.005 + s), expected, atol=0.03 * 0.01 / 0.24 + 1e-12)


def test_ramp_closed_form():
    profile = ramp_profile(30.0, 5.0, 7.0, 0.01)
    assert_allclose(profile.height([0.0, 5.0, 6.0, 7.0, 25.0]), [0.0, 0.0, 0.005, 0.01, 0.01],
                    atol=1e-15)
    assert_allclose(profile.slope([5.5, 6.5]), 0.01 / 2.0, rtol=1e-9)  # inside the ramp


@pytest.mark.parametrize(("shape", "area_factor"), [("half-sine", 2.0 / np.pi),
                                                     ("cosine", 0.5)])
def test_bump_height_and_area(shape, area_factor):
    # ∫ h sin(π s/ℓ) ds = 2hℓ/π; ∫ h (1 − cos(2π s/ℓ))/2 ds = hℓ/2. Trapezoid rule at 1 cm on a
    # 3 m bump: error below 1e-5 relative (second order, (π/300)² / 12 ≈ 1e-5).
    profile = bump_profile(20.0, 4.0, 3.0, 0.05, shape=shape)
    assert profile.z.max() == pytest.approx(0.05, rel=1e-12)  # at the middle sample
    assert profile.height(5.5) == pytest.approx(0.05, rel=1e-12)
    assert_allclose(profile.height([3.9, 7.1]), 0.0, atol=1e-15)
    area = np.trapezoid(profile.z, profile.x)
    assert area == pytest.approx(area_factor * 0.05 * 3.0, rel=1e-5)


def test_sine_closed_form_and_slope():
    profile = sine_profile(40.0, 8.0, 0.004, phase=0.3)
    x = np.linspace(0.5, 39.5, 50)
    assert_allclose(profile.height(x), 0.004 * np.sin(2 * np.pi * x / 8 + 0.3),
                    atol=0.004 * (2 * np.pi * 0.01 / 8) ** 2 / 8 + 1e-15)  # interpolation
    # slope: central differences at the samples, second order: (k h)² / 6 relative
    k = 2 * np.pi / 8
    assert_allclose(profile.slope(profile.x[10:-10:37]),
                    0.004 * k * np.cos(k * profile.x[10:-10:37] + 0.3), atol=0.004 * k * 2e-4)


@pytest.mark.parametrize(("make", "match"), [
    (lambda: step_profile(-1.0, 0.5, 0.01), "length"),
    (lambda: step_profile(10.0, 12.0, 0.01), "position = 12.0 m lies outside"),
    (lambda: ramp_profile(10.0, 6.0, 5.0, 0.01), "before end"),
    (lambda: bump_profile(10.0, 9.0, 3.0, 0.01), r"position \+ bump_length"),
    (lambda: bump_profile(10.0, 1.0, 3.0, 0.01, shape="square"), "shape must be one of"),
    (lambda: sine_profile(10.0, 0.02, 0.01), "4 samples per wavelength"),
    (lambda: sine_profile(10.0, 2.0, 0.01, spacing=0.0), "spacing"),
])
def test_bad_road_inputs(make, match):
    with pytest.raises(ParameterError, match=match):
        make()


def test_long_bump_is_followed_quasi_statically():
    # A 60 m cosine bump at 6 m/s excites 0.1 Hz, a tenth of the single-axle vehicle's 1 Hz
    # bounce: the body follows the road with a dynamic amplification of about (f/f1)² = 1 %
    # of the 20 mm height; bound 3 % (the bump's higher harmonics).
    profile = bump_profile(80.0, 10.0, 60.0, 0.02)
    scenario = Scenario(load_vehicle("single-axle"), None, profile, speed=6.0, distance=75.0)
    response = simulate(scenario, "wilson")
    road = profile.height(response.axle_positions[:, 0])
    assert np.abs(response.vehicle_displacement[:, 0] - road).max() <= 0.03 * 0.02
    assert isinstance(vbi.bump_profile(10.0, 1.0, 2.0, 0.01), Profile)
