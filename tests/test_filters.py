"""Zero-phase Butterworth filters in wavelength and the band-limited profile comparison."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import vbi
from vbi.errors import ParameterError
from vbi.filters import butterworth_filter, butterworth_gain, compare_profiles

SPACING = 0.05  # [m]
LENGTH = 1200.0  # [m]: many periods of the longest test wavelength (80 m)


def sine_response(kind, cutoff, wavelength, order=2):
    """Gain and phase [rad] of the filtered sine, by least squares on the middle third (the
    ends carry the start-up transient, see vbi.filters)."""
    x = SPACING * np.arange(int(LENGTH / SPACING) + 1)
    amplitude = 0.01
    signal = amplitude * np.sin(2.0 * np.pi * x / wavelength)
    out = butterworth_filter(vbi.Profile(x, signal), kind, cutoff, order=order).z
    middle = slice(x.size // 3, 2 * x.size // 3)
    phase_argument = 2.0 * np.pi * x[middle] / wavelength
    basis = np.column_stack([np.sin(phase_argument), np.cos(phase_argument)])
    (a, b), *_ = np.linalg.lstsq(basis, out[middle], rcond=None)
    return np.hypot(a, b) / amplitude, np.arctan2(b, a)


@pytest.mark.parametrize(
    ("kind", "cutoff", "wavelengths"),
    [
        ("highpass", 20.0, [5.0, 10.0, 20.0, 30.0, 40.0]),
        ("lowpass", 2.0, [1.0, 1.5, 2.0, 3.0, 8.0]),
        ("bandpass", (0.5, 50.0), [0.4, 0.5, 1.0, 10.0, 50.0, 80.0]),
    ],
)
@pytest.mark.parametrize("order", [2, 4])
def test_sine_gain_matches_the_designed_response_with_zero_phase(kind, cutoff, wavelengths,
                                                                 order):
    designed = butterworth_gain(wavelengths, kind, cutoff, SPACING, order=order)
    for wavelength, expected in zip(wavelengths, designed, strict=True):
        gain, phase = sine_response(kind, cutoff, wavelength, order)
        # 0.5 % of the designed gain (issue 17); a sine far from the ends sees the
        # steady-state response |H|² of the forward-backward filter.
        assert gain == pytest.approx(expected, rel=5e-3), (wavelength, gain, expected)
        # Zero phase: no shift. 1e-3 rad is 0.016 % of a wavelength (rounding and the tail of
        # the edge transient); a single forward pass would shift by tenths of a radian here.
        assert abs(phase) < 1e-3, (wavelength, phase)


def test_designed_gain_is_one_half_at_the_cutoff():
    # Butterworth: |H| = 1/sqrt(2) at the cut-off of one pass (scipy.signal.butter's
    # definition of Wn); forward and backward square it: 0.5 (-6 dB), as vbi.filters states.
    assert_allclose(butterworth_gain([20.0], "highpass", 20.0, SPACING), [0.5], rtol=1e-9)
    assert_allclose(butterworth_gain([2.0], "lowpass", 2.0, SPACING), [0.5], rtol=1e-9)
    # Far in the pass band the gain is 1.
    assert_allclose(butterworth_gain([1.0], "highpass", 20.0, SPACING), [1.0], rtol=1e-5)


def test_compare_profiles_separates_the_band():
    # Difference = a 5 m sine (inside 0.5-50 m) plus a 400 m sine (outside): the band RMSE
    # keeps the first (gain |H|² of the band-pass at 5 m, ~1), the raw RMSE has both.
    x = SPACING * np.arange(int(LENGTH / SPACING) + 1)
    reference = vbi.iso8608_profile("B", LENGTH, seed=1, spacing=SPACING, band=(0.01, 5.0))
    inside, outside = 0.002, 0.05
    error = inside * np.sin(2 * np.pi * x / 5.0) + outside * np.sin(2 * np.pi * x / 400.0)
    estimate = vbi.Profile(x, reference.z + error)
    result = compare_profiles(estimate, reference)
    gain = butterworth_gain([5.0], "bandpass", (0.5, 50.0), SPACING)[0]
    # The raw RMSE is that of the error samples (same grid: no interpolation error).
    assert result.rmse == pytest.approx(np.sqrt(np.mean(error**2)), rel=1e-12)
    # 2 %: the 400 m sine's residue through the band-pass (gain ~4e-5) and the filter's edge
    # transients over 50 m at both ends of the 1200 m record.
    assert result.band_rmse == pytest.approx(gain * inside / np.sqrt(2.0), rel=0.02)
    assert (result.start, result.end) == (0.0, pytest.approx(LENGTH))


def test_moving_average_of_the_iri_is_available():
    # The 250 mm moving average is vbi.moving_average: a 0.25 m sine averages to zero.
    x = 0.01 * np.arange(2001)
    profile = vbi.Profile(x, np.sin(2 * np.pi * x / 0.25))
    averaged = vbi.moving_average(profile, 0.25)
    assert np.max(np.abs(averaged.z[20:-20])) < 1e-12


@pytest.mark.parametrize(
    ("kind", "cutoff", "message"),
    [
        ("notch", 10.0, "kind must be one of"),
        ("highpass", -1.0, "cutoff must be > 0"),
        ("highpass", 0.08, "two spacings"),
        ("bandpass", (50.0, 0.5), "short < long"),
        ("bandpass", 5.0, "pair"),
    ],
)
def test_bad_filter_arguments(kind, cutoff, message):
    profile = vbi.Profile(SPACING * np.arange(100), np.zeros(100))
    with pytest.raises((ParameterError, TypeError), match=message):
        butterworth_filter(profile, kind, cutoff)
