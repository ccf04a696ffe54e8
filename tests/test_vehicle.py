"""Vehicle model: frequencies against the paper, static loads, sign convention, sensors."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from vbi import load_vehicle
from vbi.errors import ParameterError
from vbi.parameters import reference_values
from vbi.vehicle import GRAVITY, Axle, Vehicle


def _published(name: str) -> list[float]:
    """Published frequencies [Hz] from the model file's [reference] table (one place)."""
    return reference_values(name, "vehicle")["natural_frequencies"]


def test_halfcar_frequencies_match_table1():
    # Reference: paper Table 1 (1.00, 1.55, 8.83, 10.21 Hz), printed to 3 significant digits;
    # the issue asks for 0.5 %, and SPEC §2 reports the 4-DOF model reproducing them to 0.1 %.
    frequencies = load_vehicle("halfcar").natural_frequencies()
    assert_allclose(frequencies, _published("halfcar"), rtol=5e-3)


@pytest.mark.parametrize(
    ("name", "bounce_rtol"),
    [
        # V1: published bounce 2.93 Hz and pitch 4.24 Hz (paper §2.2) within 0.5 %.
        ("lab-v1", 5e-3),
        # V2: published 3.62 / 5.35 Hz. The Table 3 parameters give 3.71 Hz in bounce (SPEC §2:
        # the published value is probably measured); we keep the published parameters and
        # assert the 2.5 % difference SPEC documents, so a change of model shows up here.
        ("lab-v2", 2.6e-2),
    ],
)
def test_lab_vehicle_frequencies(name, bounce_rtol):
    bounce, pitch = _published(name)
    frequencies = load_vehicle(name).natural_frequencies()
    assert_allclose(frequencies[0], bounce, rtol=bounce_rtol)
    assert_allclose(frequencies[1], pitch, rtol=5e-3)


def test_lab_v2_bounce_differs_from_published_as_documented():
    # SPEC §2: Table 3 parameters give 3.71 Hz against the published 3.62 Hz.
    assert_allclose(load_vehicle("lab-v2").natural_frequencies()[0], 3.71, atol=0.01)


def test_static_axle_loads_follow_lever_rule():
    # Closed form for two axles: P1 = m_s g D2 / (D1 + D2) + m_u1 g (SPEC §2: 86.3 / 90.3 kN).
    vehicle = load_vehicle("halfcar")
    expected = [16200 * GRAVITY * 0.5 + 700 * GRAVITY, 16200 * GRAVITY * 0.5 + 1100 * GRAVITY]
    assert_allclose(vehicle.static_axle_loads, expected, rtol=1e-12)
    assert_allclose(vehicle.static_axle_loads.sum(), vehicle.total_mass * GRAVITY, rtol=1e-12)


def test_lab_static_loads_are_the_table3_masses():
    # The centre of gravity was placed from the Table 3 axle masses (models/lab-v1.toml).
    loads = load_vehicle("lab-v1").static_axle_loads / GRAVITY
    assert_allclose(loads, [7.9, 13.45], rtol=1e-9)


def test_pitch_sign_convention_with_a_static_load_case():
    # SPEC §1: with D1 = D2 eigenvalues cannot tell the sign convention apart, so check a static
    # case: lifting the front contact point raises the front body point and pitches nose up.
    vehicle = load_vehicle("lab-v1")
    k = vehicle.grounded_stiffness()
    lift = np.array([0.01, 0.0])  # front contact 10 mm up, rear unchanged
    y = np.linalg.solve(k, vehicle.contact_matrix @ (vehicle.contact_stiffness * lift))
    assert y[1] > 0.0  # θ counter-clockwise (nose up) for a vehicle travelling in +x
    body_points = vehicle.sensor_matrix(("body1", "body2")) @ y
    assert_allclose(body_points, lift, atol=1e-12)  # rigid wheels: body follows exactly


def test_single_axle_is_a_quarter_car():
    vehicle = load_vehicle("single-axle")
    assert vehicle.dof_names == ("body_bounce", "axle1_hop")
    # Closed form of the 2-DOF quarter car: roots of m_s m_u ω⁴ − (...) ω² + k_s k_t = 0.
    ms, mu, ks, kt = 8100.0, 700.0, 0.4e6, 1.75e6
    b = ms * (ks + kt) + mu * ks
    disc = np.sqrt(b**2 - 4 * ms * mu * ks * kt)
    omega = np.sqrt([(b - disc) / (2 * ms * mu), (b + disc) / (2 * ms * mu)])
    assert_allclose(vehicle.natural_frequencies(), omega / (2 * np.pi), rtol=1e-12)


def test_sensor_matrix_is_eq5():
    vehicle = load_vehicle("halfcar")
    s = vehicle.sensor_matrix(("body1", "body2", "axle2"))
    # Eq. (5): ÿ_s,i = ÿ_s − (−1)^i D_i θ̈; axle sensor reads ÿ_u,2 (DOF 3).
    assert_allclose(s, [[1, 2.375, 0, 0], [1, -2.375, 0, 0], [0, 0, 0, 1]])


@pytest.mark.parametrize(
    ("sensors", "match"),
    [
        (("body3",), "has 2 axles"),
        (("axle1",), "rigid wheel"),
        (("wheel1",), "not 'body<i>'"),
        (("body1", "body1"), "repeat"),
        ((), "at least one"),
    ],
)
def test_bad_sensor_layouts(sensors, match):
    with pytest.raises(ParameterError, match=match):
        load_vehicle("lab-v1").sensor_matrix(sensors)


def test_bad_vehicle_definitions():
    with pytest.raises(ParameterError, match="body_mass"):
        Vehicle(-1.0, 1.0, (Axle(0.5, 1e3, 1.0), Axle(-0.5, 1e3, 1.0)))
    with pytest.raises(ParameterError, match="decrease"):
        Vehicle(1.0, 1.0, (Axle(-0.5, 1e3, 1.0), Axle(0.5, 1e3, 1.0)))
    with pytest.raises(ParameterError, match="tyre_stiffness"):
        Axle(0.0, 1e3, 1.0, unsprung_mass=10.0)
    with pytest.raises(ParameterError, match="suspension_damping"):
        Axle(0.0, 1e3, -1.0)
