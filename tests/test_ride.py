"""Ride statistics: HRI, MRI, fixed intervals, one-pass continuous IRI, localized roughness."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import vbi
from vbi.errors import ParameterError
from vbi.metrics.iri import IRI_INITIAL_LENGTH, golden_car_matrices
from vbi.metrics.ride import (
    check_tracks,
    continuous_iri,
    hri,
    interval_iri,
    localized_roughness,
    mri,
    ride_statistics,
)

SPACING = 0.05  # [m]; divides the 250 mm slope base, so the reference below needs no interpolation


def road(road_class: str, length: float, seed: int, start: float = 0.0) -> vbi.Profile:
    return vbi.iso8608_profile(road_class, length, seed=seed, spacing=SPACING,
                               band=(0.01, 5.0), start=start)


def golden_car_loop(profile: vbi.Profile) -> tuple[np.ndarray, np.ndarray]:
    """Independent reference: Sayers' recurrence Z_{j+1} = ST Z_j + PR u_j iterated step by
    step (no modal decomposition, no filters), slope over 5 samples = 250 mm, initial state
    from the slope over the first 11 m (220 samples). Returns |z_s' - z_u'| per step and the
    middle of each step's slope base."""
    x, z = profile.x, profile.z
    base = int(round(0.25 / SPACING))
    st_, pr = golden_car_matrices(SPACING)
    initial = int(round(IRI_INITIAL_LENGTH / SPACING))
    s0 = (z[initial] - z[0]) / IRI_INITIAL_LENGTH
    state = np.array([s0, 0.0, s0, 0.0])
    steps = x.size - base
    rectified = np.empty(steps)
    for j in range(steps):
        state = st_ @ state + pr * (z[j + base] - z[j]) / 0.25
        rectified[j] = abs(state[0] - state[2])
    return rectified, x[:steps] + 0.125


# ----------------------------------------------------------------------------- HRI, MRI
def test_identical_tracks_give_hri_equal_mri_equal_iri():
    left = road("C", 120.0, seed=3)
    right = vbi.Profile(left.x, left.z.copy(), name="right")
    # Same profile twice: HRI's average profile is the profile itself, bit for bit.
    assert hri(left, right) == pytest.approx(vbi.iri(left), rel=1e-14)
    assert mri(left, right) == pytest.approx(vbi.iri(left), rel=1e-14)


def test_antisymmetric_tracks_give_hri_zero():
    # left = grade + r, right = grade - r: the average is a constant grade, whose IRI is 0
    # (SPEC §9); only rounding of the grade's slope remains (IRI of r is ~9 m/km).
    r = road("C", 120.0, seed=4)
    grade = 0.02 * r.x
    left, right = vbi.Profile(r.x, grade + r.z), vbi.Profile(r.x, grade - r.z)
    stats = ride_statistics([left, right])
    assert stats.hri < 1e-9 * stats.mri
    assert_allclose(stats.iri, [vbi.iri(r), vbi.iri(r)], rtol=1e-9)  # a grade adds no IRI


@settings(max_examples=25, deadline=None)
@given(seed_left=st.integers(0, 2**31), seed_right=st.integers(0, 2**31),
       scale=st.floats(0.1, 10.0), shift=st.floats(-1.0, 1.0))
def test_hri_never_exceeds_mri(seed_left, seed_right, scale, shift):
    # Linearity of the golden car and |a+b|/2 <= (|a|+|b|)/2 per step (module notes): the
    # inequality is exact, so only the rounding of the two runs (1e-12 relative) is allowed.
    left = road("B", 40.0, seed=seed_left)
    right = vbi.Profile(left.x, scale * road("D", 40.0, seed=seed_right).z + shift)
    assert hri(left, right) <= mri(left, right) * (1.0 + 1e-12)


def test_iri_accepts_several_tracks():
    left, right = road("B", 60.0, seed=1), road("C", 60.0, seed=2)
    assert_allclose(vbi.iri([left, right]), [vbi.iri(left), vbi.iri(right)], rtol=0.0)
    assert vbi.iri((left,)).shape == (1,)


# ------------------------------------------------------------------------- continuous IRI
def test_golden_car_matches_the_step_by_step_recurrence():
    # The modal lfilter run inside vbi.iri against the plain recurrence (independent code).
    profile = road("C", 40.0, seed=8)
    rectified, _ = golden_car_loop(profile)
    assert_allclose(vbi.iri(profile), 1000.0 * np.mean(rectified), rtol=1e-10)


@pytest.mark.parametrize("base_length", [10.0, 20.0, 50.0])
def test_continuous_iri_equals_iri_segments_on_the_same_windows(base_length):
    # Same single run, same booking rule (middle of the slope base): the windows that
    # coincide with iri_segments' segments must agree to rounding (1e-10 asked by issue 17;
    # the sums of deviations keep the error near 1e-14 m/km).
    profile = road("C", 600.0, seed=11)
    continuous = continuous_iri(profile, base_length)
    segments = vbi.iri_segments(profile, base_length)
    index = np.round((segments.starts - profile.start) / SPACING).astype(int)
    assert_allclose(continuous.starts[index], segments.starts, rtol=0.0, atol=1e-9)
    assert_allclose(continuous.values[index], segments.values, rtol=0.0, atol=1e-10)


def test_continuous_iri_equals_direct_window_means_of_the_recurrence():
    # Every window (not only the segment-aligned ones) against np.mean of the step-by-step
    # reference over the steps whose base middle lies in the window. 7.62 m (25 ft) is not a
    # whole number of spacings, so the windows are not aligned with any segment grid.
    profile = road("D", 60.0, seed=5, start=3.0)
    continuous = continuous_iri(profile, 7.62)
    rectified, where = golden_car_loop(profile)
    for i in range(0, len(continuous), 7):
        inside = (where >= continuous.starts[i]) & (where < continuous.ends[i])
        # Tolerance: the reference recurrence accumulates rounding over 1100 steps (~1e-12).
        assert_allclose(continuous.values[i], 1000.0 * np.mean(rectified[inside]), rtol=1e-9)
    assert continuous.ends[-1] <= profile.end + 1e-9
    assert continuous.starts[0] == profile.start


def test_one_pass_differs_from_rerunning_each_window_only_by_its_initial_transient():
    # What is not exact (module notes): vbi.iri of a window cut out on its own re-initialises
    # the golden car. For 160.9 m windows the transient is a small part of the window.
    profile = road("C", 400.0, seed=2)
    continuous = continuous_iri(profile, 160.9)
    for i in (0, 1000, 4000):
        window = profile.segment(continuous.starts[i], continuous.ends[i])
        rerun = vbi.iri(window)
        assert rerun == pytest.approx(continuous.values[i], rel=0.05)


def test_interval_iri_with_offset_and_chainage():
    profile = road("C", 205.0, seed=6)
    plain = interval_iri(profile, 20.0)
    assert_allclose(plain.values, vbi.iri_segments(profile, 20.0).values, rtol=0.0, atol=1e-10)
    shifted = interval_iri(profile, 20.0, offset=5.0, chainage=1000.0)
    assert len(shifted) == 10  # (205 - 5) / 20 whole intervals
    assert_allclose(shifted.starts, 1005.0 + 20.0 * np.arange(10))
    continuous = continuous_iri(profile, 20.0)
    index = np.round((5.0 + 20.0 * np.arange(10)) / SPACING).astype(int)
    assert_allclose(shifted.values, continuous.values[index], rtol=0.0, atol=1e-10)


# ---------------------------------------------------------------------- localized roughness
def test_two_bumps_give_exactly_two_stretches_at_their_positions():
    # Flat road (IRI 0) with two 1 m long, 10 mm high raised-cosine bumps at 60 m and 140 m.
    # Any threshold between 0 and the bumps' peak separates them; 1 m/km is the IRI of a very
    # smooth new pavement. Base 7.62 m (ProVAL's short base).
    x = SPACING * np.arange(4001)
    z = np.zeros_like(x)
    bumps = (60.0, 140.0)
    for p in bumps:
        on = (x >= p) & (x <= p + 1.0)
        z[on] += 0.005 * (1.0 - np.cos(2.0 * np.pi * (x[on] - p)))
    base = 7.62
    found = localized_roughness(vbi.Profile(x, z), base, 1.0)
    assert len(found) == 2
    for stretch, p in zip(found.stretches, bumps, strict=True):
        # A window sees the bump only once its end passes the middle of the first slope base
        # that reaches the bump (p - 0.125 m): its centre is then past p - 0.125 - base/2.
        assert stretch.start >= p - 0.125 - 0.5 * base - SPACING
        assert stretch.start < p and stretch.end > p + 1.0  # the stretch holds the bump
        assert p - 0.5 * base <= stretch.peak_position <= p + 1.0 + 0.5 * base + 5.0
        assert stretch.peak > 1.0
    first, second = found.stretches
    # The road is the same around both bumps: the stretches are translates of each other.
    assert second.start - first.start == pytest.approx(80.0, abs=2 * SPACING)
    assert second.length == pytest.approx(first.length, abs=2 * SPACING)
    assert second.peak == pytest.approx(first.peak, rel=1e-3)


# ------------------------------------------------------------------------------ bad input
def test_tracks_of_unequal_length_or_spacing_are_rejected():
    left = road("B", 60.0, seed=1)
    shorter = vbi.Profile(left.x[:-10], left.z[:-10], name="right")
    with pytest.raises(ParameterError, match="equal lengths"):
        hri(left, shorter)
    coarse = vbi.Profile(2.0 * left.x, left.z)  # same samples and start, twice the spacing
    with pytest.raises(ParameterError, match="equal spacings: .* 0.05 m, .* 0.1 m"):
        mri(left, coarse)
    x = left.x.copy()
    x[1:-1] += 0.01 * SPACING * np.sin(np.arange(1, x.size - 1))  # same ends, other samples
    with pytest.raises(ParameterError, match="equal spacings"):
        check_tracks([left, vbi.Profile(x, left.z)])
    with pytest.raises(ParameterError, match="the same start"):
        hri(left, vbi.Profile(left.x + 1.0, left.z))
    with pytest.raises(TypeError, match="tracks\\[1\\]"):
        check_tracks([left, left.z])


@pytest.mark.parametrize("base_length", [0.1, 0.2, -1.0])
def test_base_length_below_the_iri_minimum_is_rejected(base_length):
    profile = road("B", 30.0, seed=1)
    with pytest.raises(ParameterError, match="base_length"):
        continuous_iri(profile, base_length)


def test_base_length_longer_than_profile_and_bad_offsets_are_rejected():
    profile = road("B", 30.0, seed=1)
    with pytest.raises(ParameterError, match="longer than the profile"):
        continuous_iri(profile, 40.0)
    with pytest.raises(ParameterError, match="offset"):
        interval_iri(profile, 10.0, offset=-1.0)
    with pytest.raises(ParameterError, match="no whole interval"):
        interval_iri(profile, 10.0, offset=25.0)


@pytest.mark.parametrize("threshold", [0.0, -2.0])
def test_threshold_must_be_positive(threshold):
    with pytest.raises(ParameterError, match="threshold must be > 0"):
        localized_roughness(road("B", 30.0, seed=1), 7.62, threshold)
