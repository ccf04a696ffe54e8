"""Tests of vbi.metrics.psd (PSD, ISO 8608 class fit), vbi.metrics.rmse and plot_psd."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal
from numpy.testing import assert_allclose

from vbi.errors import ParameterError
from vbi.metrics import force_rmse_percent, iso_class, psd
from vbi.profiles import ISO8608_CLASSES, Profile, iso8608_profile

SEEDS = range(50)


def test_psd_of_white_noise_has_the_one_sided_level():
    """Closed form: white noise of variance σ² sampled at dx has one-sided PSD 2σ²dx [m³]."""
    rng = np.random.default_rng(0)
    dx, sigma = 0.05, 2e-3
    x = np.arange(0, 40000) * dx
    profile = Profile(x, sigma * rng.standard_normal(x.size))
    level = 2 * sigma**2 * dx
    welch = psd(profile, method="welch", segment_length=50.0)
    # 2000 m in 50 m Hann segments, 50 % overlap: ~79 averages -> 11 % per line; the mean of
    # 500 lines (about 1/3 independent) is good to ~1 %: 3 %
    assert welch.G_d.mean() == pytest.approx(level, rel=0.03)
    octave = psd(profile, method="octave")
    assert welch.method == "welch" and octave.method == "octave"
    # each of the 5 upper third-octave bands (3-10 cycle/m) averages 1400-4700 Hann lines
    # (about half independent): 2-4 % per band, ~1.3 % for their mean: 4 %
    assert octave.G_d[-5:].mean() == pytest.approx(level, rel=0.04)


@pytest.mark.parametrize("method", ["welch", "octave"])
def test_psd_of_iso_profile_follows_the_generating_spectrum(method):
    """ISO 8608 (SPEC §4): G_d(n) = G_d(n0) (n/n0)^-2 inside the generation band."""
    profile = iso8608_profile("B", 1000.0, seed=1, tyre_patch=None)
    spectrum = psd(profile, method=method)
    inside = (spectrum.n > 0.05) & (spectrum.n < 5.0)
    ratio = spectrum.G_d[inside] / (64e-6 * (spectrum.n[inside] / 0.1) ** -2)
    # mean over hundreds (Welch) or 20 band averages (octave) of ratios of unit mean: 5 %
    assert ratio.mean() == pytest.approx(1.0, rel=0.05)


def test_psd_integrates_to_the_variance():
    """Parseval: ∫ G_d dn = variance of the detrended profile (Hann window is
    power-normalised by scipy's 'density' scaling)."""
    profile = iso8608_profile("C", 400.0, seed=5, band=(0.05, 10.0), tyre_patch=None)
    spectrum = psd(profile, method="welch", segment_length=400.0)
    resolution = spectrum.n[1] - spectrum.n[0]
    detrended = scipy.signal.detrend(profile.z)
    # one 400 m Hann segment: the taper weighs the middle, so the windowed variance of a
    # stationary profile equals the plain one to a few % (no lines below 0.05 cycle/m): 5 %
    assert np.sum(spectrum.G_d) * resolution == pytest.approx(np.var(detrended), rel=0.05)


@pytest.mark.parametrize("tyre_patch", [None, 0.24])
def test_iso_class_recovers_gd_n0_without_log_bias(tyre_patch):
    """G_d(n0) of 50 class-C profiles of 100 m (the paper's approach length), fitted with the
    default band 0.05–1 cycle/m, must average back to the generating 256e-6 m³."""
    gd_n0 = ISO8608_CLASSES["C"][1]
    fits = [
        iso_class(iso8608_profile("C", 100.0, seed=s, tyre_patch=tyre_patch)) for s in SEEDS
    ]
    log_ratio = np.log([fit.gd_n0 / gd_n0 for fit in fits])
    # measured spread of one fit: 0.21 in log (standard error of the mean 0.03); the
    # estimator is unbiased in linear space, so the log mean sits at -σ²/2 ≈ -0.02; the tyre
    # patch removes up to 18 % at 1 cycle/m (~3 % of the fit): |mean| < 0.1 is 3 SE + bias
    assert abs(log_ratio.mean()) < 0.1
    assert log_ratio.std() < 0.35
    assert all(fit.letter == "C" for fit in fits)  # class C is a factor 2 (0.69 in log) wide


def test_naive_log_fit_would_be_biased():
    """SPEC §4: a log-space fit to the raw periodogram is biased low by e^-γ (log bias
    -γ = -0.577); the chosen estimator is not. This guards the reason for the estimator."""
    gd_n0 = ISO8608_CLASSES["B"][1]
    naive, fitted = [], []
    for s in range(20):
        profile = iso8608_profile("B", 100.0, seed=s, tyre_patch=None)
        n, g = scipy.signal.periodogram(profile.z, fs=100.0, window="hann", detrend="linear")
        band = (n >= 0.05) & (n <= 1.0)
        naive.append(np.mean(np.log(g[band] * (n[band] / 0.1) ** 2 / gd_n0)))
        fitted.append(np.log(iso_class(profile).gd_n0 / gd_n0))
    # exponential-distributed periodogram lines: E[log] = -γ; 20 x 95 lines, SE < 0.05
    assert np.mean(naive) == pytest.approx(-0.5772, abs=0.15)
    assert abs(np.mean(fitted)) < 0.15


@pytest.mark.parametrize("road_class", ["A", "B", "C", "D", "E"])
def test_iso_class_letters(road_class):
    # the letter follows the class table; a 250 m profile narrows the spread (log sd ~0.13)
    for seed in range(5):
        profile = iso8608_profile(road_class, 250.0, seed=seed)
        fit = iso_class(profile)
        assert fit.letter == road_class
        assert fit.band == (0.05, 1.0) and fit.waviness == pytest.approx(2.0, abs=0.0)


def test_iso_class_letter_at_and_beyond_the_table_ends():
    # exact multiples of class means and limits, generated with gd_n0 overrides
    for gd_n0, letter in [(2e-6, "A"), (33e-6, "B"), (300000e-6, "H"), (4e-3, "E")]:
        profile = iso8608_profile("A", 400.0, seed=1, gd_n0=gd_n0, tyre_patch=None)
        assert iso_class(profile).letter == letter


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (lambda p: psd(p, method="fft"), ParameterError, "method must be one of 'welch', 'oct"),
        (lambda p: psd(p, segment_length=0.0), ParameterError, "segment_length must be > 0"),
        (lambda p: psd(p, segment_length=500.0), ParameterError, "segment_length must hold"),
        (lambda p: psd(p, method="octave", segment_length=5.0), ParameterError, "applies to method=.welch. only"),
        (lambda p: psd(p, fraction=3), ParameterError, "octave' only"),
        (lambda p: psd(p, windo="hann"), TypeError, "unexpected keyword argument"),
        (lambda p: psd(p.z), TypeError, r"wrap arrays as Profile\(x, z\)"),
        (lambda p: iso_class(p, band=(1.0, 0.1)), ParameterError, "band must be increasing"),
        (lambda p: iso_class(p, band=(0.01, 1.0)), ParameterError, "too short for band"),
        (lambda p: iso_class(p, band=(0.1, 60.0)), ParameterError, "Nyquist"),
    ],
)
def test_psd_rejects_bad_input(call, error, match):
    profile = iso8608_profile("A", 100.0, seed=0)
    with pytest.raises(error, match=match):
        call(profile)


# --- force RMSE ------------------------------------------------------------------------------


def test_force_rmse_percent_definition():
    # paper Table 4: RMSE(F_id - F_true) / max|F_true| x 100, per axle (column)
    t = np.linspace(0.0, 1.0, 1001)
    true = np.column_stack((1000.0 * np.sin(2 * np.pi * t), -500.0 * np.cos(2 * np.pi * t)))
    identified = true + np.array([50.0, -10.0])  # constant errors: RMSE = |offset|
    assert_allclose(force_rmse_percent(identified, true), [5.0, 2.0], rtol=1e-12)
    assert force_rmse_percent(true[:, 0] + 20.0, true[:, 0]).shape == (1,)


@pytest.mark.parametrize(
    ("identified", "true", "match"),
    [
        (np.zeros((5, 2)), np.ones((5, 3)), "same shape"),
        (np.zeros((5, 2)), np.zeros((5, 2)), "column 0 is zero everywhere"),
        (np.full(3, np.nan), np.ones(3), "identified must be finite"),
        (np.zeros((2, 2, 2)), np.ones((2, 2, 2)), "shape"),
    ],
)
def test_force_rmse_percent_rejects_bad_input(identified, true, match):
    with pytest.raises(ParameterError, match=match):
        force_rmse_percent(identified, true)


# --- plot ------------------------------------------------------------------------------------


def test_plot_psd_draws_spectra_and_iso_limits():
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vbi.plotting import plot_psd

    profile = iso8608_profile("C", 100.0, seed=0)
    ax = plot_psd([profile], ["true"])
    # 1 spectrum + 9 distinct class limits 2^(3,5,...,19) e-6; 8 letters
    assert len(ax.lines) == 10 and len(ax.texts) == 8
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    bare = plot_psd([profile], ["true"], iso_limits=False)
    assert len(bare.lines) == 1 and not bare.texts
    plt.close("all")


@pytest.mark.parametrize("segment", [101, 2500, 10001])
def test_averaged_periodogram_matches_scipy(segment):
    # Reference: scipy.signal.welch / periodogram (Hann, linear detrend, density), an
    # independent implementation. Inside the profile's band (< 10 cycle/m) the PSD is far
    # above rounding and both agree to 1e-9 relative (measured: <= 1e-11); beyond the band
    # the generated profile has no content and both are rounding noise, so those lines are
    # compared to the peak only.
    from vbi.metrics.psd import _averaged_periodogram

    profile = iso8608_profile("C", length=200.0, spacing=0.02, seed=3)
    n, g = _averaged_periodogram(profile.z, profile.spacing, segment)
    if segment == len(profile):
        reference_n, reference = scipy.signal.periodogram(
            profile.z, fs=1 / profile.spacing, window="hann", detrend="linear")
    else:
        reference_n, reference = scipy.signal.welch(
            profile.z, fs=1 / profile.spacing, window="hann", nperseg=segment, detrend="linear")
    assert_allclose(n, reference_n, rtol=1e-14)
    band = (n > 0) & (n < 9.5)
    assert_allclose(g[band], reference[band], rtol=1e-9)
    assert_allclose(g, reference, rtol=0.0, atol=1e-12 * reference.max())
