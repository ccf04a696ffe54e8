"""Tests of vbi.profiles: the Profile container, the tyre-patch average, ISO 8608 profiles."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

import vbi
from vbi.errors import ParameterError
from vbi.profiles import ISO8608_CLASSES, Profile, iso8608_profile, moving_average


def band_variance(gd_n0: float, low: float, high: float) -> float:
    """Closed form ∫_low^high G_d(n0) (n/n0)^-2 dn [m²] (ISO 8608 with w = 2)."""
    return gd_n0 * 0.1**2 * (1.0 / low - 1.0 / high)


# --- Profile ---------------------------------------------------------------------------------


def test_profile_attributes_and_uniform_spacing():
    x = np.linspace(5.0, 105.0, 10001)
    profile = Profile(x, np.zeros_like(x), name="flat")
    assert profile.start == pytest.approx(5.0, abs=1e-12)
    assert profile.end == pytest.approx(105.0, abs=1e-12)
    assert profile.length == pytest.approx(100.0, abs=1e-12)
    # linspace steps differ from 0.01 only by rounding (~1e-15 m), far below 1e-9 relative
    assert profile.spacing == pytest.approx(0.01, rel=1e-12)
    assert not profile.x.flags.writeable and not profile.z.flags.writeable
    jittered = x.copy()
    jittered[3] += 1e-4  # 1 % of a spacing: clearly non-uniform
    assert Profile(jittered, np.zeros_like(x)).spacing is None


def test_profile_copies_its_input():
    x, z = np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.0, 0.0])
    profile = Profile(x, z)
    z[1] = 5.0
    assert profile.z[1] == pytest.approx(1.0, abs=0.0)


def test_height_is_linear_interpolation():
    profile = Profile([0.0, 1.0, 2.5], [0.0, 1.0, 0.0])
    # hand-computed: halfway up the first ramp, half of the way down the second
    assert_allclose(profile.height([0.5, 1.0, 1.75]), [0.5, 1.0, 0.5], rtol=0, atol=1e-15)


def test_slope_is_interpolated_gradient():
    x = np.linspace(0.0, 10.0, 101)
    profile = Profile(x, 0.01 * x**2)
    # central differences are exact for a quadratic: slope 0.02 x at interior samples, and in
    # between (slope linear in x); closed form of d(0.01 x²)/dx
    query = np.array([1.0, 3.05, 7.333])
    assert_allclose(profile.slope(query), 0.02 * query, rtol=0, atol=1e-13)
    # one-sided first-order difference at the ends: (z1 - z0)/h = 0.01 h
    assert profile.slope(0.0) == pytest.approx(0.01 * 0.1, abs=1e-14)


def test_slope_at_samples_is_numpy_gradient_on_uneven_samples(monkeypatch):
    # ordinary steps: numpy's own np.gradient, bit for bit; the form used for tiny steps (the
    # steps' weighted mean of the neighbouring secants, forced here by raising the threshold)
    # equals it to rounding on the same samples
    import vbi.profiles

    rng = np.random.default_rng(7)
    x = np.cumsum(rng.uniform(0.001, 0.1, 400))
    z = rng.normal(size=400)
    assert_array_equal(Profile(x, z).slope(x), np.gradient(z, x))
    monkeypatch.setattr(vbi.profiles, "_GRADIENT_MIN_STEP", 1.0)
    assert_allclose(Profile(x, z).slope(x), np.gradient(z, x), rtol=1e-12, atol=1e-12)


def test_height_outside_range_names_the_range():
    profile = Profile([0.0, 10.0], [0.0, 1.0])
    with pytest.raises(ParameterError, match=r"range \[0\.0, 10\.0\]"):
        profile.height([5.0, 10.5])
    # within 1e-9 of the length counts as inside (rounding of road coordinates)
    assert profile.height(10.0 + 1e-9) == pytest.approx(1.0, abs=1e-15)


def test_covers_segment_resampled():
    x = np.arange(0, 10001) * 0.01
    profile = Profile(x, np.sin(x))
    assert profile.covers(0.0, 100.0) and not profile.covers(-1.0, 50.0)
    part = profile.segment(10.0, 20.0)
    assert len(part) == 1001
    assert part.spacing == pytest.approx(0.01, rel=1e-9)
    assert_allclose(part.z, np.sin(part.x), rtol=0, atol=1e-15)
    coarse = profile.resampled(0.25)
    assert len(coarse) == 401 and coarse.spacing == pytest.approx(0.25, rel=1e-12)
    # linear interpolation error of sin on a 0.01 m grid: h²/8 max|z''| = 1.25e-5
    assert_allclose(coarse.z, np.sin(coarse.x), rtol=0, atol=1.3e-5)


@pytest.mark.parametrize(
    ("x", "z", "error", "match"),
    [
        ([0.0, 1.0, np.nan], [0.0, 0.0, 0.0], ParameterError, "x must be finite.*entry 2"),
        ([0.0, 1.0, 2.0], [0.0, np.nan, 0.0], ParameterError, "z must be finite.*entry 1"),
        ([0.0], [0.0], ParameterError, "x must hold at least 2 samples"),
        ([0.0, 2.0, 1.0], [0.0, 0.0, 0.0], ParameterError, "x must be strictly increasing"),
        ([0.0, 1.0, 1.0], [0.0, 0.0, 0.0], ParameterError, "x must be strictly increasing"),
        ([0.0, 1.0], [0.0, 0.0, 0.0], ParameterError, "z must have the shape of x"),
        ([[0.0, 1.0]], [[0.0, 0.0]], ParameterError, "x must be 1-dimensional"),
        (["a", "b"], [0.0, 0.0], TypeError, "x must be an array of numbers"),
    ],
)
def test_profile_rejects_bad_input(x, z, error, match):
    with pytest.raises(error, match=match):
        Profile(x, z)


def test_segment_errors():
    profile = Profile(np.arange(11.0), np.zeros(11))
    with pytest.raises(ParameterError, match="low must be < high"):
        profile.segment(5.0, 5.0)
    with pytest.raises(ParameterError, match="not inside the profile's range"):
        profile.segment(-1.0, 5.0)
    with pytest.raises(ParameterError, match="holds 0 sample"):
        profile.segment(2.2, 2.8)
    with pytest.raises(ParameterError, match="spacing must be > 0"):
        profile.resampled(0.0)


@given(
    st.lists(
        st.floats(min_value=-1e3, max_value=1e3, allow_nan=False), min_size=2, max_size=30
    )
)
# found by hypothesis: steps of 1e-261 and 5e-278 m (np.gradient's step products underflowed)
@example([-5.716314010757984e-261, -4.722732533506761e-278, 0.0])
def test_profile_accepts_exactly_strictly_increasing_x(values):
    """Property: Profile accepts x iff every step is > 0 (else a ParameterError naming x)."""
    x = np.array(values)
    z = np.zeros_like(x)
    if np.all(np.diff(x) > 0):
        assert len(Profile(x, z)) == x.size
    else:
        with pytest.raises(ParameterError, match="x must be strictly increasing"):
            Profile(x, z)


# --- moving average --------------------------------------------------------------------------


def test_moving_average_of_sinusoid_converges_at_second_order():
    """Box average of sin(kx) over W is sin(kx)·sin(kW/2)/(kW/2) (closed form); the
    piecewise-linear interpolant adds an O(h²) error, so halving h quarters the error."""
    wavelength, window = 1.0, 0.24
    k = 2 * np.pi / wavelength
    errors = []
    for h in (0.02, 0.01, 0.005):
        x = np.arange(0, round(20 / h) + 1) * h
        averaged = moving_average(Profile(x, np.sin(k * x)), window)
        inner = (x > window) & (x < x[-1] - window)
        exact = np.sin(k * x[inner]) * np.sin(k * window / 2) / (k * window / 2)
        errors.append(np.abs(averaged.z[inner] - exact).max())
    # h = 0.02: (kh)²/12 ≈ 1.3e-3 of the amplitude or less
    assert errors[0] < 2e-3
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert_allclose(ratios, 4.0, rtol=0.05)  # second order: ratio 4 within 5 %


def test_moving_average_edges_and_non_uniform_grid():
    x = np.array([0.0, 0.05, 0.2, 0.3, 0.7, 1.0])
    z = 2.0 + 0.5 * x  # linear: every centred average returns the value itself
    averaged = moving_average(Profile(x, z), 0.24)
    assert_allclose(averaged.x, x, rtol=0, atol=0)  # the range does not shrink
    assert_allclose(averaged.z, z, rtol=0, atol=1e-14)
    bump = moving_average(Profile(x, x**2), 0.24)
    # the end samples keep their heights (the window shrinks to zero there)
    assert bump.z[0] == pytest.approx(0.0, abs=0.0) and bump.z[-1] == pytest.approx(1.0, abs=0.0)


def test_moving_average_rejects_bad_input():
    with pytest.raises(ParameterError, match="window must be > 0"):
        moving_average(Profile([0.0, 1.0], [0.0, 0.0]), 0.0)
    with pytest.raises(TypeError, match="profile must be a Profile"):
        moving_average(np.zeros(3), 0.24)


# --- ISO 8608 --------------------------------------------------------------------------------


def test_iso8608_class_table():
    # ISO 8608 Table: geometric means 16·4^k e-6 m³, limits 2^(2k+3) and 2^(2k+5) e-6 m³
    assert list(ISO8608_CLASSES) == list("ABCDEFGH")
    assert_allclose(ISO8608_CLASSES["A"], (8e-6, 16e-6, 32e-6), rtol=1e-15)
    assert_allclose(ISO8608_CLASSES["E"], (2048e-6, 4096e-6, 8192e-6), rtol=1e-15)
    assert_allclose(ISO8608_CLASSES["H"][1], 262144e-6, rtol=1e-15)


def test_iso8608_is_seeded():
    first = iso8608_profile("B", 50.0, seed=7)
    again = iso8608_profile("B", 50.0, seed=np.random.default_rng(7))
    other = iso8608_profile("B", 50.0, seed=8)
    assert_allclose(first.z, again.z, rtol=0, atol=0)
    assert np.abs(first.z - other.z).max() > 1e-4
    assert first.spacing == pytest.approx(0.01, rel=1e-9)
    assert first.start == pytest.approx(0.0, abs=0.0) and first.end >= 50.0


def test_iso8608_gd_n0_scales_heights():
    # the amplitude is sqrt(G_d): four times G_d(n0) doubles every height (same phases)
    base = iso8608_profile("A", 30.0, seed=3)
    scaled = iso8608_profile("A", 30.0, seed=3, gd_n0=4 * 16e-6)
    assert_allclose(scaled.z, 2.0 * base.z, rtol=1e-12, atol=1e-15)


def test_iso8608_class_a_rms_matches_the_band_integral():
    """Variance of the unsmoothed profile = ∫ G_d dn over 0.01–10 cycle/m (closed form):
    G_d(n0) n0² (1/0.01 - 1/10) = 1.598e-5 m², rms 3.998 mm."""
    analytic = math.sqrt(band_variance(16e-6, 0.01, 10.0))
    profile = iso8608_profile("A", 2000.0, seed=11, tyre_patch=None)
    rms = float(np.std(profile.z))
    # 2000 m is ~99.6 % of the generator's FFT period and holds 20 waves of the lowest line,
    # so the window variance departs from the period's by < 1 %
    assert rms == pytest.approx(analytic, rel=0.01)
    # SPEC §4 quotes "about 4.1 mm"; the closed form gives 4.00 mm (2.5 % lower)
    assert rms == pytest.approx(4.1e-3, rel=0.03)


def test_iso8608_tyre_patch_attenuation_matches_theory():
    """A W-long box average multiplies the PSD by sinc²(nW): the smoothed variance is
    ∫ G_d(n) sinc²(0.24 n) dn (evaluated by quadrature here)."""
    n = np.geomspace(0.01, 10.0, 200001)
    gd = 16e-6 * (n / 0.1) ** -2 * np.sinc(0.24 * n) ** 2
    expected = math.sqrt(np.trapezoid(gd, n))
    rms = float(np.std(iso8608_profile("A", 2000.0, seed=11).z))
    assert rms == pytest.approx(expected, rel=0.01)  # same 1 % window argument as above


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"road_class": "Z"}, "road_class must be one of A, B, C, D, E, F, G, H; got 'Z'"),
        ({"length": 0.0}, "length must be > 0"),
        ({"spacing": -0.01}, "spacing must be > 0"),
        ({"spacing": 0.1}, r"spacing 0\.1 m is too coarse for band"),
        ({"band": (1.0, 0.5)}, "band must be increasing"),
        ({"band": (0.0, 10.0)}, r"band\[0\] must be > 0"),
        ({"gd_n0": -1e-6}, "gd_n0 must be > 0"),
        ({"waviness": 0.0}, "waviness must be > 0"),
        ({"tyre_patch": 0.0}, "tyre_patch must be > 0"),
    ],
)
def test_iso8608_rejects_bad_input(kwargs, match):
    arguments = {"road_class": "A", "length": 10.0, "seed": 0} | kwargs
    with pytest.raises(ParameterError, match=match):
        iso8608_profile(**arguments)


# --- plot ------------------------------------------------------------------------------------


def test_plot_profiles_draws_heights_in_mm():
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vbi.plotting import plot_profiles

    profile = Profile([0.0, 1.0, 2.0], [0.0, 0.002, 0.0])
    ax = plot_profiles([profile, profile], ["true", "identified"])
    assert len(ax.lines) == 2
    assert_allclose(ax.lines[0].get_ydata(), [0.0, 2.0, 0.0], rtol=0, atol=1e-12)
    with pytest.raises(ParameterError, match="labels must hold one label per profile"):
        plot_profiles([profile], ["a", "b"], ax=ax)
    plt.close("all")


def test_remove_chord_takes_out_exactly_a_line():
    from vbi.profiles import remove_chord

    rng = np.random.default_rng(11)
    x = np.linspace(2.0, 9.0, 71)
    rough = rng.standard_normal(x.size)
    tilted = rough + 0.3 - 0.05 * x
    # Removing the chord is linear, so a line added to the signal disappears to rounding
    # (values are O(1), 1e-12 is 1e4 ulp); the result is zero at the chord's ends.
    assert_allclose(remove_chord(x, tilted, x[0], x[-1]), remove_chord(x, rough, x[0], x[-1]),
                    atol=1e-12)
    assert_allclose(remove_chord(x, tilted, x[0], x[-1])[[0, -1]], 0.0, atol=1e-12)
    # Between interior positions (interpolated): zero there; columns are corrected alike.
    both = np.column_stack([tilted, 2.0 * tilted])
    corrected = remove_chord(x, both, 3.05, 8.5)
    assert_allclose(corrected[:, 1], 2.0 * corrected[:, 0], atol=1e-12)
    assert_allclose(np.interp([3.05, 8.5], x, corrected[:, 0]), 0.0, atol=1e-12)
    profile = vbi.Profile(x, tilted).drift_corrected()
    assert_allclose(profile.z, remove_chord(x, tilted, x[0], x[-1]))
    with pytest.raises(ParameterError, match="x_a < x_b"):
        remove_chord(x, tilted, 5.0, 5.0)


@pytest.mark.parametrize("seed", [-1, [3, -2]])
def test_negative_seeds_are_refused_by_name(seed):
    # Issue 15: numpy's own "expected non-negative integer" named neither the argument nor vbi.
    with pytest.raises(ParameterError, match="seed must be an integer >= 0"):
        iso8608_profile("A", 10.0, seed=seed)
    with pytest.raises(ParameterError, match="seed must be an integer >= 0"):
        vbi.Scenario.from_names(seed=seed)
    with pytest.raises(TypeError, match="seed must be an integer"):
        iso8608_profile("A", 10.0, seed="7")


def test_fast_fft_length_is_scipys():
    # Reference: scipy.fft.next_fast_len(n, real=True), the smallest 5-smooth length >= n;
    # the generated profiles depend on it through their period, so it must be the same integer.
    import scipy.fft

    from vbi.profiles import _next_fast_length

    lengths = list(range(1, 3000)) + [65537, 999_983, 4_194_305]
    assert [_next_fast_length(n) for n in lengths] == [
        scipy.fft.next_fast_len(n, real=True) for n in lengths]
