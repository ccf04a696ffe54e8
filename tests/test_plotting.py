"""Plots draw the data they are given, in the documented units, on the axes they return."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from numpy.testing import assert_allclose, assert_array_equal  # noqa: E402

from vbi import Profile, iri_segments, iso8608_profile  # noqa: E402
from vbi.errors import ParameterError  # noqa: E402
from vbi.plotting import (  # noqa: E402
    plot_acceleration,
    plot_force,
    plot_iri_segments,
    plot_lcurve,
    plot_profiles,
    plot_psd,
)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _line(ax, label):
    return next(line for line in ax.get_lines() if line.get_label() == label)


def test_plot_acceleration_draws_measured_and_clean():
    time = np.arange(5) / 10.0
    ax = plot_acceleration(time, [1, 2, 3, 4, 5], [0, 1, 2, 3, 4], sensor="body1")
    assert_array_equal(_line(ax, "body1 measured").get_ydata(), [1, 2, 3, 4, 5])
    assert_array_equal(_line(ax, "body1 noise-free").get_xdata(), time)
    assert ax.get_ylabel() == "acceleration [m/s²]"
    with pytest.raises(ParameterError, match="measured must have 5 samples"):
        plot_acceleration(time, [1, 2, 3])


def test_plot_force_in_kilonewton_with_a_two_sigma_band():
    time = np.arange(4) / 100.0
    identified = np.array([1000.0, -2000.0, 500.0, 0.0])
    std = np.array([100.0, 100.0, 200.0, 50.0])
    _, ax = plt.subplots()
    assert plot_force(time, identified, identified + 10.0, std, axle=2, ax=ax) is ax
    # Forces are drawn in kN (factor 1e-3, exact in binary to 1 ulp).
    assert_allclose(_line(ax, "axle 2 identified").get_ydata(), 1e-3 * identified, rtol=1e-15)
    band = ax.collections[0].get_paths()[0].vertices[:, 1]
    # The ±2σ band spans identified ± 2·std, in kN.
    assert_allclose(band.max(), 1e-3 * (identified + 2 * std).max(), rtol=1e-12)
    assert_allclose(band.min(), 1e-3 * (identified - 2 * std).min(), rtol=1e-12)
    assert ax.get_ylabel() == "dynamic tyre force [kN]"
    _, bare = plt.subplots()
    plot_force(time, identified, ax=bare)
    assert not bare.collections  # no band without a std


def test_plot_lcurve_marks_the_corner_and_the_lambda_used():
    residual = np.geomspace(1.0, 10.0, 6)
    solution = residual[::-1] ** 2
    ax = plot_lcurve(residual, solution, corner=2, chosen=4)
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    assert_array_equal(_line(ax, "corner").get_xdata(), [residual[2]])
    assert_array_equal(_line(ax, "λ used").get_ydata(), [solution[4]])
    with pytest.raises(ParameterError, match=r"corner index must be in \[0, 6\)"):
        plot_lcurve(residual, solution, corner=6)
    with pytest.raises(ParameterError, match="solution_norm must have 6 samples"):
        plot_lcurve(residual, solution[:3])


def test_plot_iri_segments_draws_one_step_per_segment():
    profile = iso8608_profile("B", 60.0, seed=1)
    segments = iri_segments(profile, 20.0)
    ax = plot_iri_segments(segments, label="B")
    steps = ax.patches[0]
    assert_allclose(steps.get_data().values, segments.values, rtol=0)
    assert_allclose(steps.get_data().edges, [0.0, 20.0, 40.0, 60.0], atol=1e-9)
    with pytest.raises(TypeError, match="IRISegments"):
        plot_iri_segments(np.ones(3))


def test_plot_profiles_and_psd_label_and_scale():
    profile = iso8608_profile("A", 100.0, seed=0)
    ax = plot_profiles([profile], ["road"])
    assert_allclose(_line(ax, "road").get_ydata(), 1e3 * profile.z, rtol=1e-15)  # mm
    ax = plot_psd(Profile(profile.x, profile.z), ["road"])
    assert ax.get_xscale() == "log" and ax.get_ylabel() == "displacement PSD [m³]"
    # The 9 distinct class bounds of ISO8608_CLASSES (2^(2k+3) e-6 m³, k = 0..8), one line each.
    grey = [line for line in ax.get_lines() if line.get_label().startswith("_")]
    assert len(grey) == 9
    with pytest.raises(ParameterError, match="one label per profile"):
        plot_psd([profile], ["a", "b"])


@pytest.mark.parametrize(("limits", "expected"), [
    # decades only (matplotlib labels only the decades over many of them)
    ((1e-3, 1e3), ["10⁻³", "10⁻²", "10⁻¹", "10⁰", "10¹", "10²", "10³"]),
    # less than a decade: matplotlib also labels chosen minor ticks, as c×10ᵉ
    ((0.02, 0.5), ["2×10⁻²", "3×10⁻²", "4×10⁻²", "6×10⁻²", "10⁻¹", "2×10⁻¹", "3×10⁻¹",
                   "4×10⁻¹"]),
])
def test_log_axes_label_like_matplotlib_without_mathtext(limits, expected):
    # The same ticks as matplotlib's LogFormatterSciNotation labels (its labels for these
    # limits, read off matplotlib 3.11 as mathtext, e.g. $\mathdefault{2\times10^{-2}}$), as
    # plain text: no label is left to the mathtext parser (figures/bench_run.py say why).
    figure, ax = plt.subplots()
    ax.loglog([limits[0], limits[1]], [1.0, 2.0])
    ax.set_xlim(*limits)
    plot_lcurve(np.array([limits[0], limits[1]]), np.array([1.0, 2.0]), ax=ax)
    ax.set_xlim(*limits)
    figure.canvas.draw()
    labels = [(tick.get_loc(), tick.label1.get_text())
              for tick in ax.xaxis.get_major_ticks() + ax.xaxis.get_minor_ticks()]
    shown = [text for loc, text in sorted(labels) if text and limits[0] <= loc <= limits[1]]
    assert shown == expected
    assert not any("$" in text for _, text in labels)
