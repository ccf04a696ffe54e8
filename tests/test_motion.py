"""Speed that varies: the motion law, axle positions, both engines, braking load transfer."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from vbi import Profile, Scenario, load_vehicle, simulate
from vbi.errors import ParameterError
from vbi.motion import SpeedProfile
from vbi.vehicle import GRAVITY


def test_constant_acceleration_positions_are_the_closed_form():
    # x(t) = x0 + v0 t + a t² / 2 for every axle (x0: its start, rear axle at 0), v = v0 + a t
    scenario = Scenario.from_names("halfcar", "span25", seed=1, speed=20.0, acceleration=-1.0)
    t = scenario.time
    start = scenario.vehicle.axle_offsets - scenario.vehicle.axle_offsets[-1]
    expected = (20.0 * t - 0.5 * t**2)[:, None] + start
    assert_allclose(scenario.axle_positions(t), expected, rtol=0, atol=1e-12)
    assert_allclose(scenario.speeds(t), 20.0 - t, rtol=0, atol=1e-12)
    # the record ends when the rear axle has travelled 125 m: 20 T − T² / 2 = 125
    assert scenario.duration == pytest.approx(20.0 - np.sqrt(150.0), rel=1e-12)
    assert scenario.n_samples == int(np.floor((20.0 - np.sqrt(150.0)) * 1000.0)) + 1


def test_piecewise_profile_breakpoints_in_closed_form():
    # 20 -> 10 m/s over the first 60 m, then 10 -> 15 m/s over 40 m, constant after:
    # a1 = (10² − 20²) / 120 = −2.5 m/s², reached at t1 = 120 / 30 = 4 s; a2 = (15² − 10²) / 80
    # = 1.5625 m/s² until t2 = 4 + 80 / 25 = 7.2 s.
    motion = SpeedProfile((0.0, 60.0, 100.0), (20.0, 10.0, 15.0))
    assert_allclose(motion.position([4.0, 7.2, 8.2]), [60.0, 100.0, 115.0], rtol=1e-12)
    assert_allclose(motion.speed([2.0, 4.0, 7.2, 9.0]), [15.0, 10.0, 15.0, 15.0], rtol=1e-12)
    assert_allclose(motion.acceleration([1.0, 5.0, 8.0]), [-2.5, 1.5625, 0.0], rtol=1e-12)
    assert motion.time_at(100.0) == pytest.approx(7.2, rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.floats(1.0, 40.0), st.floats(-3.0, 3.0), st.floats(0.0, 1.0))
def test_time_at_inverts_position(speed, acceleration, fraction):
    motion = SpeedProfile((0.0, 30.0), (speed, speed + 2.0), final_acceleration=acceleration)
    reach = 30.0 + 20.0 * fraction
    if acceleration < 0 and (speed + 2.0) ** 2 + 2 * acceleration * 20.0 * fraction <= 0:
        return  # stops before: covered by the error test
    assert motion.position(motion.time_at(reach)) == pytest.approx(reach, rel=1e-10)


def test_zero_acceleration_is_todays_constant_speed_exactly():
    # x = v t exactly (the closed form adds 0 · τ²), so every downstream number is unchanged;
    # a one-point speed profile is the same motion.
    plain = Scenario.from_names("halfcar", "span15", seed=3, speed=18.0)
    start = plain.vehicle.axle_offsets - plain.vehicle.axle_offsets[-1]
    assert_array_equal(plain.axle_positions(plain.time), 18.0 * plain.time[:, None] + start)
    assert plain.duration == (100.0 + 15.0) / 18.0
    same = dataclasses.replace(plain, speed_profile=((0.0, 18.0),))
    assert_array_equal(simulate(same).tyre_force, simulate(plain).tyre_force)


@pytest.mark.parametrize(("options", "match"), [
    ({"acceleration": -3.0}, "reverse sign mid-crossing"),  # 22²/6 = 80.7 m < 125 m
    ({"speed_profile": ((0.0, 22.0), (50.0, -5.0))}, r"speed -5.0 m/s .* must be > 0"),
    ({"speed_profile": ((0.0, 15.0), (50.0, 20.0))}, "conflicts with speed_profile"),
    ({"speed_profile": ((0.0, 22.0), (50.0, 20.0)), "acceleration": 1.0}, "conflicts"),
    ({"speed_profile": ((5.0, 22.0),)}, "first travel must be 0"),
])
def test_bad_motions_are_refused(options, match):
    with pytest.raises(ParameterError, match=match):
        Scenario.from_names("halfcar", "span25", seed=1, **options)


VARYING = {
    # bound: the constant-speed bound of the same vehicle (test_exudyn.py, test_trucks.py)
    "halfcar-braking": (lambda: Scenario.from_names(
        "halfcar", "span25", road_class="A", seed=4, approach_length=5.0, acceleration=-2.5),
        {}, 0.25e-2),
    "truck5-profile": (lambda: Scenario.from_names(
        "truck5", "span25", road_class="C", seed=5, approach_length=2.0, distance=14.0,
        speed_profile=((0.0, 22.0), (8.0, 17.0))), {"hinge": "linear"}, 0.47e-2),
}


@pytest.mark.exudyn
@pytest.mark.parametrize("name", list(VARYING))
def test_exudyn_agrees_with_wilson_at_varying_speed(name):
    pytest.importorskip("exudyn")
    from test_trucks import _agreement

    make, options, bound = VARYING[name]
    scenario = make()
    assert np.ptp(scenario.speeds(scenario.time)) > 2.0  # the speed does vary
    coarse = _agreement(scenario, **options)
    fine = _agreement(dataclasses.replace(scenario, substeps=2), **options)
    for signal, difference in coarse.items():
        assert difference.max() <= bound, (signal, difference)
        order = np.log2(difference / fine[signal])
        assert np.all((order > 1.7) & (order < 2.4)), (signal, order)


@pytest.mark.parametrize("solver", ["wilson", pytest.param("exudyn", marks=pytest.mark.exudyn)])
def test_braking_load_transfer_is_m_a_h_over_the_wheelbase(solver):
    # Constant braking on a flat rigid road from the quasi-static start: the couple m_s a h
    # moves ΔP = −m_s a h / (D1 + D2) onto the front axle (lever rule), with no transient.
    # Half-car, h = 1.2 m, a = −3 m/s²: ΔP = 16200 · 3 · 1.2 / 4.75 = 12 278 N.
    if solver == "exudyn":
        pytest.importorskip("exudyn")
    vehicle = dataclasses.replace(load_vehicle("halfcar"), centre_of_gravity_height=1.2)
    scenario = Scenario(vehicle, None, Profile([0.0, 80.0], [0.0, 0.0]), speed=22.0,
                        acceleration=-3.0, distance=40.0)
    response = simulate(scenario, solver)
    transfer = 16200.0 * 3.0 * 1.2 / 4.75
    expected = vehicle.static_axle_loads + np.array([transfer, -transfer])
    # exact in the steady state: round-off only (1e-9 of the axle load)
    assert_allclose(response.contact_force, np.broadcast_to(expected, response.contact_force.shape),
                    rtol=0, atol=1e-9 * vehicle.total_mass * GRAVITY)
    # zero height keeps today's behaviour: no transfer at the same deceleration
    level = dataclasses.replace(scenario, vehicle=load_vehicle("halfcar"))
    assert_allclose(simulate(level, solver).tyre_force, 0.0, atol=1e-9 * vehicle.total_mass)


def test_identification_at_varying_speed():
    # The identification needs no speed: Eq. (9) is in time and the wheels' road coordinates
    # come with the measurement. Braking at 1.5 m/s² (22 -> 10.7 m/s over the record) the
    # half-car's forces come out as well as at constant speed (measured 4.5 / 4.1 % against
    # 5.7 / 5.8 % at 22 m/s, seed 1): the constant-speed bound of 8 % (paper Table 4 range).
    from vbi import identify
    from vbi.metrics import force_rmse_percent

    scenario = Scenario.from_names("halfcar", "span25", road_class="A", seed=1,
                                   acceleration=-1.5)
    response = simulate(scenario)
    identified = identify(response.measure(snr_db=20, seed=2), scenario.vehicle)
    assert_array_equal(identified.axle_positions, response.axle_positions)
    assert np.all(force_rmse_percent(identified.forces, response.tyre_force) < 8.0)
