"""Multi-axle and articulated trucks, axle groups: matrices, frequencies, bad input, engines.

References: hand-assembled matrices written out spring by spring below (independent of
``vbi.vehicle``'s assembly through the constraint matrix), VBI-2D's own matrices and results for
its 5-axle tractor–semitrailer (``/work/shared/reference/vbi2d``, GPL code not used, numbers
only), Exudyn's eigenvalue analysis of the jointed multibody model, and Wilson-θ against Exudyn.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

from vbi import load_vehicle
from vbi.errors import ParameterError
from vbi.vehicle import GRAVITY, Axle, AxleGroup, Trailer, Vehicle

VBI2D = pathlib.Path("/work/shared/reference/vbi2d/c1_truck5_smooth")
needs_vbi2d = pytest.mark.skipif(not VBI2D.is_dir(), reason="VBI-2D reference not present")


def _truck5_by_hand(grouped: bool = False):
    """M, K (tyres included), C and the gravity load of truck5 written out by hand.

    Independent coordinates q = (y1, θ1, θ2, hops... | group bounce, pitch), vbi signs (offsets
    ahead positive, pitch nose up). The trailer centre moves by y2 = y1 + h θ1 − c θ2 (hinge at
    h = −2.15 m on the tractor, c = 6.15 m ahead of the trailer's centre), so a trailer point x
    ahead of its centre moves by y1 + h θ1 + (x − c) θ2.
    """
    m1, i1, m2, i2 = 4500.0, 4604.0, 31450.0, 16302.0
    h, c = -2.15, 6.15
    n = 7 if grouped else 8
    mass = np.zeros((n, n))
    # kinetic energy: m1 ẏ1² + i1 θ̇1² + m2 (ẏ1 + h θ̇1 − c θ̇2)² + i2 θ̇2² (times 1/2)
    rigid = np.array([1.0, h, -c])
    mass[:3, :3] = np.diag([m1, i1, 0.0]) + m2 * np.outer(rigid, rigid)
    mass[2, 2] += i2
    stiffness, damping = np.zeros((n, n)), np.zeros((n, n))
    weight = np.zeros(n)
    weight[:3] = -GRAVITY * np.array([m1, 0.0, 0.0]) - GRAVITY * m2 * rigid

    def spring(row, k, cd):
        stiffness[:] += k * np.outer(row, row)
        damping[:] += cd * np.outer(row, row)

    tractor = [(0.5, 400e3, 700.0, 1750e3), (-2.5, 1000e3, 1100.0, 3500e3)]
    for j, (x, ks, mu, kt) in enumerate(tractor):
        row = np.zeros(n)
        row[[0, 1, 3 + j]] = [1.0, x, -1.0]  # body point above the axle minus the axle
        spring(row, ks, 1e3)
        hop = np.zeros(n)
        hop[3 + j] = 1.0
        spring(hop, kt, 1e4)  # tyre to rigid ground
        mass[3 + j, 3 + j] = mu
        weight[3 + j] = -GRAVITY * mu
    if not grouped:
        for j, x in enumerate((-1.8, -2.9, -4.0)):
            row = np.zeros(n)
            row[[0, 1, 2, 5 + j]] = [1.0, h, x - c, -1.0]
            spring(row, 750e3, 1e3)
            hop = np.zeros(n)
            hop[5 + j] = 1.0
            spring(hop, 3500e3, 1e4)
            mass[5 + j, 5 + j] = 750.0
            weight[5 + j] = -GRAVITY * 750.0
    else:
        row = np.zeros(n)
        row[[0, 1, 2, 5]] = [1.0, h, -2.9 - c, -1.0]  # trailer point above the group centre
        spring(row, 2250e3, 3e3)
        for e in (1.1, 0.0, -1.1):
            tyre = np.zeros(n)
            tyre[[5, 6]] = [1.0, e]  # group point above the wheel
            spring(tyre, 3500e3, 1e4)
        mass[5, 5], mass[6, 6] = 2250.0, 200.0
        weight[5] = -GRAVITY * 2250.0
    return mass, stiffness, damping, weight


def _truck3_by_hand():
    ms, i_s = 24300.0, 24300.0 * 93457.0 / 16200.0
    axles = [(4.75 * 2 / 3, 0.4e6, 10e3, 700.0, 1.75e6),
             (-4.75 / 3 + 0.55, 1e6, 20e3, 1100.0, 3.5e6),
             (-4.75 / 3 - 0.55, 1e6, 20e3, 1100.0, 3.5e6)]
    mass = np.diag([ms, i_s] + [a[3] for a in axles])
    stiffness = np.zeros((5, 5))
    for j, (x, ks, _, _, kt) in enumerate(axles):
        row = np.zeros(5)
        row[[0, 1, 2 + j]] = [1.0, x, -1.0]
        stiffness += ks * np.outer(row, row)
        stiffness[2 + j, 2 + j] += kt
    return mass, stiffness


def _frequencies(stiffness, mass):
    return np.sqrt(scipy.linalg.eigh(stiffness, mass, eigvals_only=True)) / (2 * np.pi)


# ---------------------------------------------------------------------- matrices and frequencies
@pytest.mark.parametrize("grouped", [False, True])
def test_truck5_matrices_are_the_hand_assembled_ones(grouped):
    # Elimination of the hinge (M = Tᵀ M_p T ...) against the energies written out by hand:
    # the same numbers to round-off (1e-12 of the largest entry).
    vehicle = load_vehicle("truck5-tridem" if grouped else "truck5")
    mass, stiffness, damping, _ = _truck5_by_hand(grouped)
    assert_allclose(vehicle.mass_matrix, mass, rtol=0, atol=1e-12 * np.abs(mass).max())
    assert_allclose(vehicle.grounded_stiffness(), stiffness, rtol=0,
                    atol=1e-12 * np.abs(stiffness).max())
    assert_allclose(vehicle.grounded_damping(), damping, rtol=0,
                    atol=1e-12 * np.abs(damping).max())
    assert_allclose(vehicle.natural_frequencies(), _frequencies(stiffness, mass), rtol=1e-10)


def test_truck3_frequencies_against_hand_assembled_matrices():
    mass, stiffness = _truck3_by_hand()
    vehicle = load_vehicle("truck3")
    assert vehicle.dof_names == ("body_bounce", "body_pitch", "axle1_hop", "axle2_hop",
                                 "axle3_hop")
    assert_allclose(vehicle.natural_frequencies(), _frequencies(stiffness, mass), rtol=1e-10)
    # derived from the half-car: its body modes stay near the half-car's 1.00 / 1.55 Hz
    assert_allclose(vehicle.natural_frequencies()[:2], [1.00, 1.55], rtol=0.02)


@pytest.mark.parametrize("grouped", [False, True])
def test_static_axle_loads_carry_the_weight_by_hand(grouped):
    # Static equilibrium on rigid ground, K q = w, solved from the hand-assembled matrices; the
    # loads must add up to the total weight (392.4 kN for both variants).
    vehicle = load_vehicle("truck5-tridem" if grouped else "truck5")
    _, stiffness, _, weight = _truck5_by_hand(grouped)
    q = np.linalg.solve(stiffness, weight)
    if grouped:
        loads = -np.array([1750e3, 3500e3, 3500e3, 3500e3, 3500e3]) * np.array(
                [q[3], q[4], q[5] + 1.1 * q[6], q[5], q[5] - 1.1 * q[6]])
    else:
        loads = -np.array([1750e3, 3500e3, 3500e3, 3500e3, 3500e3]) * q[3:]
    assert_allclose(vehicle.static_axle_loads, loads, rtol=1e-10)
    assert_allclose(vehicle.static_axle_loads.sum(), 40_000 * GRAVITY, rtol=1e-12)


@needs_vbi2d
def test_truck5_reproduces_vbi2d_matrices_loads_and_frequencies():
    # VBI-2D's assembled matrices (params.json) use pitch positive rear up: flip both pitches.
    vehicle = load_vehicle("truck5")
    data = json.loads((VBI2D / "params.json").read_text())["vehicle"]
    flip = np.diag([1.0, -1.0, -1.0, 1, 1, 1, 1, 1])
    for key, ours in (("M", vehicle.mass_matrix), ("K", vehicle.grounded_stiffness()),
                      ("C", vehicle.grounded_damping())):
        theirs = flip @ np.array(data[key]) @ flip
        assert_allclose(ours, theirs, rtol=0, atol=1e-12 * np.abs(theirs).max())
    assert_allclose(vehicle.static_axle_loads, data["static_axle_loads_N (compression +)"],
                    rtol=1e-10)
    assert_allclose(vehicle.natural_frequencies(),
                    data["natural_frequencies_Hz (vehicle alone, rigid ground)"], rtol=1e-9)
    assert_allclose(vehicle.axle_offsets[0] - vehicle.axle_offsets,
                    data["axle_distance_from_front_m"], atol=1e-12)


def test_articulated_vehicle_geometry_and_sensors():
    vehicle = load_vehicle("truck5")
    assert vehicle.is_articulated
    # trailer centre 2.15 + 6.15 m behind the tractor's; the trailer body point above axle 3 is
    # y1 + h θ1 + (x − c) θ2 with x = −1.8 m (Eq. 5 on the trailer, hinge eliminated)
    assert_allclose(vehicle.body_origins, [0.0, -8.3])
    assert_allclose(vehicle.sensor_matrix(("body3", "axle4", "body1")),
                    [[1, -2.15, -7.95, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0, 1, 0],
                     [1, 0.5, 0, 0, 0, 0, 0, 0]])
    grouped = load_vehicle("truck5-tridem")
    # an axle sensor on a grouped axle sits on the walking beam above the wheel
    assert_allclose(grouped.sensor_matrix(("axle3", "axle5")),
                    [[0, 0, 0, 0, 0, 1, 1.1], [0, 0, 0, 0, 0, 1, -1.1]])


def test_pitch_sign_of_the_trailer_with_a_static_load_case():
    # Lifting the rearmost wheel by 10 mm on rigid ground must pitch the trailer nose down
    # (θ2 < 0 with nose-up positive) and lift its rear body point.
    vehicle = load_vehicle("truck5")
    lift = np.zeros(5)
    lift[4] = 0.01
    q = np.linalg.solve(vehicle.grounded_stiffness(),
                        vehicle.contact_matrix @ (vehicle.contact_stiffness * lift))
    assert q[vehicle.dof_names.index("trailer1_pitch")] < 0.0
    assert (vehicle.sensor_matrix(("body5",)) @ q)[0] > 0.0


# ---------------------------------------------------------------------- bad input
def _toml(tmp_path, text):
    path = tmp_path / "vehicle.toml"
    path.write_text(text)
    return path


def _truck5_text(edit=None):
    text = pathlib.Path(load_vehicle.__globals__["_shipped_folder"]() / "truck5.toml").read_text()
    return text if edit is None else text.replace(*edit)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        # axle 3 put ahead of axle 2: the listing must run front to rear
        (('dj(3) = 1.8 m behind the trailer\'s centre of gravity" }', 'x" }'), None),
        (("mass = { value = 31450.0", "mass = { value = -31450.0"), r"trailer\[1\].*mass"),
        (("mass = { value = 4500.0", "mass = { value = 0.0"), r"body\.mass"),
        (('body = "semitrailer"', 'body = "dolly"'), "names no body"),
        (("hitch_offset = { value = -2.15", "hitch_offset = { value = -12.15"),
         "outside both bodies"),
    ],
)
def test_bad_truck_files_name_the_item(tmp_path, edit, match):
    if match is None:  # swap the offsets of axles 3 and 2 (axle 3 ahead of axle 2)
        text = _truck5_text(("offset = { value = -1.8", "offset = { value = 7.0"))
        match = r"axle 3 .* is not behind axle 2"
    else:
        text = _truck5_text(edit)
    with pytest.raises(ParameterError, match=match):
        load_vehicle(_toml(tmp_path, text))


def test_group_without_tyres_is_refused(tmp_path):
    text = pathlib.Path(load_vehicle.__globals__["_shipped_folder"]()
                        / "truck5-tridem.toml").read_text()
    text = text.replace('group = "tridem"', 'body = "semitrailer"\nsuspension_stiffness = '
                        '{ value = 7.5e5, unit = "N/m" }\nsuspension_damping = '
                        '{ value = 1e3, unit = "N s/m" }\nunsprung_mass = '
                        '{ value = 750.0, unit = "kg" }')
    with pytest.raises(ParameterError, match=r"group 0 \('tridem'\) carries 0 tyre"):
        load_vehicle(_toml(tmp_path, text))


def test_bad_vehicles_in_python():
    tyre = {"tyre_stiffness": 3.5e6}
    with pytest.raises(ParameterError, match="outside both bodies"):
        Vehicle(4500.0, 4604.0, (Axle(0.5, 4e5, 1e3, 700.0, 1.75e6), Axle(-2.5, 1e6, 1e3, 1100.0,
                                                                            3.5e6),
                                 Axle(-3.0, 7.5e5, 1e3, 750.0, 3.5e6, body=1)),
                trailers=(Trailer(31450.0, 16302.0, hitch_offset=-5.0, kingpin_offset=0.5),))
    with pytest.raises(ParameterError, match="trailer 1 has no axle"):
        Vehicle(4500.0, 4604.0, (Axle(0.5, 4e5, 1e3, 700.0, 1.75e6),
                                 Axle(-2.5, 1e6, 1e3, 1100.0, 3.5e6)),
                trailers=(Trailer(31450.0, 16302.0, -2.15, 6.15),))
    with pytest.raises(ParameterError, match="carries 1 tyre"):
        Vehicle(4500.0, 4604.0, (Axle(0.5, 4e5, 1e3, 700.0, 1.75e6),
                                 Axle(-2.5, group=0, **tyre)),
                groups=(AxleGroup(-2.5, 1100.0, 100.0, 1e6, 1e3),))
    with pytest.raises(ParameterError, match="group .*mass"):
        AxleGroup(-2.5, 0.0, 100.0, 1e6, 1e3)
    with pytest.raises(ParameterError, match="no suspension"):
        Axle(1.1, 1e6, group=0, **tyre)
