"""Plausibility checks and repairs of measured records (vbi/records.py)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import vbi
from vbi import records
from vbi.errors import ParameterError


def _noise(n: int = 20_000, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal((n, 2))


# ----------------------------------------------------------------------------- spikes
def test_spikes_are_found_where_they_were_put_and_nowhere_else():
    signals = _noise()
    # Gaussian noise: 40 000 departures, none beyond 20σ (probability ~1e-84 in all).
    assert records.find_spikes(signals, ("body1", "body2"), 1000.0) == []
    signals[1234, 1] += 40.0  # 40σ of the noise, ~33σ of the departure (σ·√1.5)
    signals[7000, 0] -= 1e30
    spikes = records.find_spikes(signals, ("body1", "body2"), 1000.0)
    assert [(s.sensor, s.index) for s in spikes] == [("body2", 1234), ("body1", 7000)]
    assert_allclose(spikes[0].time, 1.234, rtol=1e-12)
    cleaned = records.remove_spikes(signals, ("body1", "body2"), spikes)
    for spike, k in zip(spikes, (1, 0), strict=True):
        i = spike.index
        assert cleaned[i, k] == 0.5 * (signals[i - 1, k] + signals[i + 1, k])
    untouched = np.ones(signals.shape, bool)
    untouched[1234, 1] = untouched[7000, 0] = False
    assert_array_equal(cleaned[untouched], signals[untouched])


def test_a_step_or_a_burst_is_not_a_spike():
    signals = _noise(2000)
    signals[1000:, 0] += 50.0  # a step: the departure is large at two samples, not one alone
    signals[500:503, 1] += 80.0  # a three-sample burst
    found = records.find_spikes(signals, ("body1", "body2"), 100.0)
    assert [s.index for s in found if s.sensor == "body1"] == []
    assert [s.index for s in found if s.sensor == "body2"] == []


# ----------------------------------------------------------------------------- range, gravity
def test_accelerations_beyond_50_g_are_refused_with_sensor_sample_and_time():
    signals = _noise(100)
    records.check_acceleration_range(signals, ("body1", "body2"), 200.0)
    signals[40, 1] = 491.0  # just beyond 50 g = 490.33 m/s²
    with pytest.raises(ParameterError, match=r"body2 sample 41 \(t = 0.2 s\) is 491 m/s².*g\)\?"):
        records.check_acceleration_range(signals, ("body1", "body2"), 200.0)


def test_gravity_is_removed_only_from_channels_whose_mean_is_near_g():
    signals = _noise(1000) * 0.5
    signals[:, 0] += 9.79  # an accelerometer that still reads gravity (and a small offset)
    signals[:, 1] += 5.0   # an offset, but not gravity: left for the user to see
    cleaned, removed = records.remove_gravity(signals, ("body1", "body2"))
    assert list(removed) == ["body1"]
    assert_allclose(removed["body1"], signals[:, 0].mean(), rtol=1e-15)
    assert_allclose(cleaned[:, 0].mean(), 0.0, atol=1e-12)
    assert_array_equal(cleaned[:, 1], signals[:, 1])
    upside_down = -signals
    assert list(records.remove_gravity(upside_down, ("body1", "body2"))[1]) == ["body1"]


def test_sampling_rate_below_four_times_the_highest_vehicle_frequency_is_refused():
    halfcar = vbi.load_vehicle("halfcar")
    highest = float(halfcar.natural_frequencies().max())  # 10.21 Hz (paper Table 1)
    assert_allclose(highest, 10.21, rtol=5e-3)
    records.check_sampling_rate(4.0 * highest, highest, "halfcar")
    with pytest.raises(ParameterError, match=r"below 4 × the highest natural frequency"):
        records.check_sampling_rate(4.0 * highest - 0.01, highest, "halfcar")


# ----------------------------------------------------------------------------- time base
@pytest.mark.parametrize(
    ("time", "name", "fs", "converted"),
    [
        (np.arange(10) * 1.0, "time", 1000.0, True),      # ms: steps of 1 are 1000 Hz
        (np.arange(10) * 1000.0, "time", 1000.0, True),   # µs
        (np.arange(10) * 10.0, "t [ms]", 100.0, True),    # named: no guessing
        (np.arange(10) * 0.5, "t [s]", 2.0, False),       # named seconds stay seconds
        (np.arange(10) * 0.001, "time", 1000.0, False),   # plausible seconds untouched
    ],
)
def test_time_units_are_read_from_the_name_or_the_spacing(time, name, fs, converted):
    seconds, note = records.time_in_seconds(time, None, name, "f")
    assert_allclose(1.0 / np.diff(seconds).mean(), fs, rtol=1e-12)
    assert (note is not None) == converted


def test_a_time_unit_that_cannot_be_decided_is_refused():
    # Steps of 50: 20 Hz in ms and 20 kHz in µs are both plausible.
    with pytest.raises(ParameterError, match="--time-unit"):
        records.time_in_seconds(np.arange(10) * 50.0, None, "time", "f")
    # Given explicitly, the unit is used as it is, even for a 1 Hz record.
    seconds, note = records.time_in_seconds(np.arange(10) * 1.0, "s", "time", "f")
    assert note is None
    assert_array_equal(seconds, np.arange(10) * 1.0)


def test_gaps_are_refused_unless_filled_and_filled_exactly_for_a_linear_signal():
    time = np.delete(np.arange(20) * 0.01, [5, 6])  # samples 5 and 6 missing: 0.02 s
    signals = np.column_stack([3.0 * time, -time + 1.0])
    with pytest.raises(ParameterError, match=r"2 missing sample\(s\) from t = 0.05 s.*--fill-gaps"):
        records.regular_samples(time, signals, "f")
    with pytest.raises(ParameterError, match="longer than --fill-gaps 0.01 s: split"):
        records.regular_samples(time, signals, "f", fill_gaps=0.01)
    filled, fs, notes = records.regular_samples(time, signals, "f", fill_gaps=0.02)
    full = np.arange(20) * 0.01
    # Linear interpolation reproduces a linear signal to rounding.
    assert_allclose(filled, np.column_stack([3.0 * full, -full + 1.0]), atol=1e-14)
    assert_allclose(fs, 100.0, rtol=1e-12)
    assert len(notes) == 1
    signals = np.column_stack([full, full])
    signals[0, 0] = np.nan
    with pytest.raises(ParameterError, match="at the record's start"):
        records.regular_samples(full, signals, "f", fill_gaps=1.0)


def test_irregular_time_is_refused():
    time = np.array([0.0, 0.01, 0.025, 0.03])
    with pytest.raises(ParameterError, match="not uniformly sampled"):
        records.regular_samples(time, np.zeros((4, 1)), "f")


# ----------------------------------------------------------------------------- profiles
def test_profiles_in_millimetres_are_refused():
    profile = vbi.iso8608_profile("C", 200.0, seed=1, spacing=0.25, band=(0.01, 1.9))
    records.check_profile_units(profile.x, profile.z, "p")  # a class C road in m passes
    with pytest.raises(ParameterError, match="distances are 250 apart.*millimetres"):
        records.check_profile_units(1000.0 * profile.x, profile.z, "p")
    with pytest.raises(ParameterError, match="heights vary by .*millimetres"):
        records.check_profile_units(profile.x, 1000.0 * profile.z, "p")
    # A constant grade is not roughness: 5 % over 200 m (10 m of rise) is accepted.
    records.check_profile_units(profile.x, profile.z + 0.05 * profile.x, "p")
