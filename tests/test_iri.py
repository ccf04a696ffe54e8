"""Tests of vbi.metrics.iri: the golden car, IRI invariances, IRI of ISO 8608 profiles."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from vbi.errors import ParameterError
from vbi.metrics import iri, iri_segments
from vbi.metrics.iri import GOLDEN_CAR, IRI_SPEED, _golden_car_response, golden_car_matrices
from vbi.profiles import ISO8608_CLASSES, Profile, iso8608_profile

# Golden-car state matrix per unit sprung mass, written out here from the equations of motion
# (Sayers 1995) for the closed-form checks; the parameters are read from their one home.
K1, K2, C, MU = (GOLDEN_CAR[key] for key in ("k1", "k2", "c", "mu"))
A = np.array(
    [
        [0.0, 1.0, 0.0, 0.0],
        [-K2, -C, K2, C],
        [0.0, 0.0, 0.0, 1.0],
        [K2 / MU, C / MU, -(K1 + K2) / MU, -C / MU],
    ]
)
B = np.array([0.0, 0.0, 0.0, K1 / MU])
OUTPUT = np.array([1.0, 0.0, -1.0, 0.0])  # z_s - z_u


def test_transition_matrices_reproduce_sayers():
    """Sayers (1995, TRR 1501) prints, for dx = 0.25 m, the first row of ST and PR."""
    st_matrix, pr = golden_car_matrices(0.25)
    # ST: published to 7 significant digits; one unit of the last printed digit (Sayers
    # truncates some entries: -0.0020832747 is printed -0.002083274)
    published_st = [0.9966071, 0.01091514, -0.002083274, 0.0003190145]
    last_digit = np.array([1e-7, 1e-8, 1e-9, 1e-10])
    assert np.all(np.abs(st_matrix[0] - published_st) <= last_digit)
    # PR[1:] to one unit of the last printed digit
    published_pr = [1.388776, 0.2275968, 35.79262]
    assert np.all(np.abs(pr[1:] - published_pr) <= np.array([1e-6, 1e-7, 1e-5]))
    # PR[0]: printed 0.005476107, computed 0.005476206 (1.8e-5 relative), which the
    # quadrature of the next test confirms to 1e-14. Sayers forms PR = A⁻¹(ST - I)B, where
    # ST - I loses 2-3 digits to cancellation (ST[0,0] = 0.9966): in single precision, as in
    # his Fortran, that moves PR[0] by 4e-5 relative. So the printed value matches to 4
    # digits only.
    assert pr[0] == pytest.approx(0.005476107, rel=5e-5)


def test_input_matrix_matches_quadrature():
    """PR = ∫_0^dt exp(A s) ds B (zero-order hold), each entry by adaptive quadrature,
    independent of the block exponential that computes it. Tolerance: quad's error estimate
    (1.1e-14 relative) plus expm rounding. The closed form A⁻¹(ST - I)B, used before, was
    off by 7.5e-14 in PR[0] (the cancellation in ST - I) and would fail here."""
    dt = 0.25 / IRI_SPEED
    _, pr = golden_car_matrices(0.25)
    reference = [
        scipy.integrate.quad(lambda s, i=i: (scipy.linalg.expm(A * s) @ B)[i], 0.0, dt,
                             epsabs=0.0, epsrel=1e-13)[0]
        for i in range(4)
    ]
    assert_allclose(pr, reference, rtol=2e-14, atol=0)


def test_modal_run_equals_transition_matrix_recursion():
    """The lfilter (modal) run must equal iterating Z <- ST Z + PR u (Sayers' loop)."""
    rng = np.random.default_rng(5)
    slope = 1e-3 * rng.standard_normal(2000)
    st_matrix, pr = golden_car_matrices(0.05)
    state = np.array([2e-3, 0.0, 2e-3, 0.0])
    direct = []
    for u in slope:
        state = st_matrix @ state + pr * u
        direct.append(state[0] - state[2])
    # rounding only: 4 modes of size ~1e-3, relative rounding 1e-13
    assert_allclose(_golden_car_response(0.05, slope, 2e-3), direct, rtol=0, atol=1e-14)


def test_constant_grade_gives_zero():
    # Sayers 1995: the initial state from the 11 m slope makes a constant grade give IRI 0
    x = np.arange(0, 4001) * 0.025
    assert iri(Profile(x, 0.03 * x - 2.0)) == pytest.approx(0.0, abs=1e-10)


@settings(max_examples=25, deadline=None)
@given(
    offset=st.floats(min_value=-100.0, max_value=100.0),
    grade=st.floats(min_value=-0.1, max_value=0.1),
)
def test_iri_unchanged_by_offset_and_grade(offset, grade):
    """Property: the golden car is linear and a grade is its equilibrium (see above), so an
    offset and a grade leave the IRI unchanged (to rounding of the added ramp)."""
    profile = iso8608_profile("C", 40.0, seed=2, spacing=0.05, tyre_patch=None, band=(0.05, 5))
    shifted = Profile(profile.x, profile.z + offset + grade * profile.x)
    # rounding: |offset + grade x| <= 104 m at eps 2e-16 -> 2e-14 m heights, slopes / 0.25 m
    assert iri(shifted) == pytest.approx(iri(profile), rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("wavelength", [1.0, 2.2, 5.0, 20.0])
def test_iri_of_sinusoid_matches_frequency_response(wavelength):
    """Closed form: for z = a sin(2πx/λ) the suspension slope is harmonic with amplitude
    |H(iω)| a (2π/λ) sinc(0.25/λ) (H: slope -> z_s - z_u of the continuous golden car at
    ω = 2πv/λ; sinc: the 250 mm slope average), and mean|·| = 2/π × amplitude."""
    dx, amplitude = 0.01, 1e-3
    x = np.arange(0, round(2000.0 / dx) + 1) * dx
    profile = Profile(x, amplitude * np.sin(2 * np.pi * x / wavelength))
    omega = 2 * np.pi * IRI_SPEED / wavelength
    gain = abs(OUTPUT @ np.linalg.solve(1j * omega * np.eye(4) - A, B))
    expected = 1000 * 2 / np.pi * gain * amplitude * 2 * np.pi / wavelength
    expected *= np.sinc(0.25 / wavelength)
    # the held input over 0.01 m costs 1 - sinc(dx/λ) <= 2e-4; the start transient (decay
    # ~1 s = 22 m) weighs ~0.3 % at 20 m over 2000 m (measured 0.26 %): 0.5 %
    assert iri(profile) == pytest.approx(expected, rel=5e-3)


def test_iri_nearly_independent_of_spacing():
    """The exact discretisation holds the smoothed slope over each step, which attenuates a
    wavelength λ by sinc(dx/λ). At the wheel-hop wavelength (10 Hz at 80 km/h, λ ≈ 2.2 m)
    that is 0.09 % at 0.05 m, 0.34 % at 0.1 m and 2.1 % at 0.25 m. Tolerances add margin for
    the shorter waves; the error must also grow with dx (convergence, not just smallness)."""
    fine = iso8608_profile("C", 200.0, seed=4, spacing=0.01, band=(0.01, 2.0), tyre_patch=None)
    reference = iri(fine)
    errors = {dx: iri(fine.resampled(dx)) / reference - 1.0 for dx in (0.05, 0.1, 0.25)}
    assert abs(errors[0.05]) < 3e-3
    assert abs(errors[0.1]) < 1.2e-2
    assert abs(errors[0.25]) < 3e-2
    # at least first-order convergence (held input: second order): ratio >= (0.25/0.05) = 5
    assert abs(errors[0.25]) > 5 * abs(errors[0.05])


@pytest.mark.parametrize("road_class", ["A", "C"])
def test_iri_of_iso_profiles_matches_expectation(road_class):
    """SPEC §4 (derived): for a Gaussian w = 2 profile the slope is white and
    E[IRI] = 1000 sqrt(2/π) 2π n0 sqrt(G_d(n0) ∫|H|² sinc²(0.25 n) dn) ≈ 543 sqrt(G_d(n0))
    m/km (A ≈ 2.17, C ≈ 8.69; the integral gives 543.1 over 0.01–10 cycle/m)."""
    gd_n0 = ISO8608_CLASSES[road_class][1]
    values = np.array(
        [iri(iso8608_profile(road_class, 100.0, seed=s, tyre_patch=None)) for s in range(50)]
    )
    expected = 543.0 * np.sqrt(gd_n0)
    # 50 profiles of 100 m: the sample mean's standard error is 0.9 % (measured spread 6 %);
    # 3 standard errors plus 1 % for the start transient and the non-Gaussian finite sum
    assert values.mean() == pytest.approx(expected, rel=0.04)
    assert values.std() / values.mean() < 0.15  # 100 m IRIs scatter by ~6 %


def test_iri_segments_report_whole_segments():
    rough = iso8608_profile("D", 50.0, seed=1, spacing=0.05, band=(0.01, 5.0))
    smooth = iso8608_profile("A", 50.0, seed=1, spacing=0.05, band=(0.01, 5.0))
    x = np.concatenate((rough.x, 50.05 + smooth.x))
    profile = Profile(x, np.concatenate((rough.z, smooth.z + rough.z[-1] - smooth.z[0])))
    segments = iri_segments(profile, 10.0)
    # 100.05 m -> 10 whole segments of 10 m; the 0.05 m remainder is dropped
    assert len(segments) == 10
    assert_allclose(segments.starts, np.arange(0, 100, 10.0), rtol=0, atol=1e-12)
    assert_allclose(segments.ends - segments.starts, 10.0, rtol=0, atol=1e-12)
    # class D has 8x the amplitude of class A (sqrt of 64x G_d): the first half is rougher
    assert segments.values[1:5].min() > 3 * segments.values[6:].max()
    assert iri(profile, segment_length=10.0) == pytest.approx(segments.values.mean(), rel=1e-12)


def test_non_uniform_profile_is_resampled_at_median_spacing():
    profile = iso8608_profile("B", 60.0, seed=9, spacing=0.05, tyre_patch=None, band=(0.05, 2))
    x = profile.x.copy()
    x[1::7] += 0.001  # jitter a few coordinates by 2 % of a spacing: non-uniform
    jittered = Profile(x, profile.z)
    assert jittered.spacing is None
    # heights read back on the 0.05 m grid move by < 0.001 × max slope: IRI within 2 %
    assert iri(jittered) == pytest.approx(iri(profile), rel=0.02)


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (lambda p: iri(p.segment(0.0, 11.0)), ParameterError, "too short for the IRI"),
        (lambda p: iri_segments(p, 0.0), ParameterError, "segment_length must be > 0"),
        (lambda p: iri_segments(p, -5.0), ParameterError, "segment_length must be > 0"),
        (lambda p: iri_segments(p, 30.0), ParameterError, "segment list would be empty"),
        (lambda p: iri(p.z), TypeError, r"vbi.Profile\(x, z\)"),
        (lambda p: golden_car_matrices(0.0), ParameterError, "spacing must be > 0"),
    ],
)
def test_iri_rejects_bad_input(call, error, match):
    profile = iso8608_profile("A", 20.0, seed=0, spacing=0.05, band=(0.01, 5.0))
    with pytest.raises(error, match=match):
        call(profile)


def test_iri_accepts_the_arrays_a_user_tries_first():
    # Issue 15: vbi.iri(x, z) raised a TypeError. The arrays are the same profile, so the
    # values are identical (same code path after the wrapping).
    profile = iso8608_profile("B", 40.0, seed=2, spacing=0.05, band=(0.01, 5.0))
    assert iri(profile.x, profile.z) == iri(profile)
    assert iri((profile.x, profile.z)) == iri(profile)
    assert_array_equal(iri_segments((profile.x, profile.z), 10.0).values,
                       iri_segments(profile, 10.0).values)
