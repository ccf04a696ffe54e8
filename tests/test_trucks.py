"""Multi-axle and articulated trucks, axle groups: matrices, frequencies, bad input, engines.

References: hand-assembled matrices written out spring by spring below (independent of
``vbi.vehicle``'s assembly through the constraint matrix), VBI-2D's own matrices and results for
its 5-axle tractor–semitrailer (``/work/shared/reference/vbi2d``, GPL code not used, numbers
only), Exudyn's eigenvalue analysis of the jointed multibody model, and Wilson-θ against Exudyn.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

from vbi import Profile, Scenario, identify, load_bridge, load_vehicle, simulate
from vbi.errors import ParameterError
from vbi.identification.identifiability import determinate_part, force_identifiability
from vbi.metrics import force_rmse_percent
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


# ---------------------------------------------------------------------- Exudyn against Wilson-θ
def _short_crossing(vehicle, road_class, seed):
    """span25 with a 2 m approach, until the rear axle is 12 m on (the tractor has left)."""
    return Scenario.from_names(vehicle, "span25", road_class=road_class, seed=seed,
                               approach_length=2.0, distance=14.0)


def _agreement(scenario, **options):
    """max|exudyn − wilson| / max|wilson| per signal column, away from damped road kinks."""
    from test_exudyn import _away_from_road_kinks, _signals

    wilson, exudyn = simulate(scenario, "wilson"), simulate(scenario, "exudyn", **options)
    keep = _away_from_road_kinks(scenario)
    reference, other = _signals(wilson), _signals(exudyn)
    return {name: np.abs(other[name] - signal)[keep].max(axis=0) / np.abs(signal).max(axis=0)
            for name, signal in reference.items()}


TRUCK_AGREEMENT = {
    # vehicle: bound at 1 ms [-], the worst measured figure (classes A and C, seeds 3 and 4,
    # span25) times 1.3 for another road realisation. Both integrators are second order and
    # their difference is integration error, which grows as (ω Δt)² with the highest mode that
    # the road excites: the half-car's 10.2 Hz gives 0.19 % (test_exudyn.py); truck3's 10.2 Hz
    # modes 0.15 %; truck5's 12.1 Hz modes with 10 kN s/m tyre dampers (F_t = k_t Δ + c_t Δ̇
    # amplifies the high frequencies) 0.36 %; the tridem's group pitch at 32.8 Hz (its outer
    # tyres) 0.89 %. At 0.5 ms the same differences are four times smaller (asserted order).
    "truck3": 0.2e-2,
    "truck5": 0.47e-2,
    "truck5-tridem": 1.16e-2,
}


@pytest.mark.exudyn
@pytest.mark.parametrize(("vehicle", "road_class"), [
    ("truck3", "A"), ("truck3", "C"), ("truck5", "A"), ("truck5-tridem", "A"),
    # class C of the articulated trucks: same physics, a few seconds each (CI keeps class C of
    # truck5 in test_motion.py's varying-speed case)
    pytest.param("truck5", "C", marks=pytest.mark.slow),
    pytest.param("truck5-tridem", "C", marks=pytest.mark.slow),
])
def test_exudyn_agrees_with_wilson_at_second_order_for_trucks(vehicle, road_class):
    pytest.importorskip("exudyn")
    scenario = _short_crossing(vehicle, road_class, seed=3 if road_class == "A" else 4)
    # The engines are compared on the same model: the hinge as Wilson-θ's linear constraint
    # (hinge="linear"; the revolute joint's exact geometry is a model difference, see below).
    coarse = _agreement(scenario, hinge="linear")
    fine = _agreement(dataclasses.replace(scenario, substeps=2), hinge="linear")
    for signal, difference in coarse.items():
        assert difference.max() <= TRUCK_AGREEMENT[vehicle], (signal, difference)
        # second order as for the half-car (orders 1.86-2.18 there; measured 1.93-2.02 here)
        order = np.log2(difference / fine[signal])
        assert np.all((order > 1.7) & (order < 2.4)), (signal, order)


@pytest.mark.exudyn
def test_revolute_joint_differs_from_the_linear_hinge_by_the_square_of_the_pitch():
    # The revolute joint (the default, exact rotated geometry) against the linearised hinge,
    # both in Exudyn at the same step, so integration error cancels: a model difference that
    # grows with the square of the pitch. Measured on this crossing: 4e-5 (A) and 6.4e-4 (C)
    # of the peak tyre force, ratio about 16 for a roughness amplitude ratio of 4
    # (√(256/16), ISO classes). Bounds: C below 0.1 %, and a ratio above 8 (linear growth, a
    # lagged or first-order effect, would give 4).
    pytest.importorskip("exudyn")
    differences = {}
    for road_class in "AC":
        scenario = _short_crossing("truck5", road_class, seed=5)
        revolute = simulate(scenario, "exudyn")
        linear = simulate(scenario, "exudyn", hinge="linear")
        assert revolute.info["hinge"] == "revolute"
        peak = np.abs(linear.tyre_force).max()
        differences[road_class] = np.abs(revolute.tyre_force - linear.tyre_force).max() / peak
    assert differences["C"] <= 1e-3, differences
    assert differences["C"] / differences["A"] > 8.0, differences


@pytest.mark.exudyn
@pytest.mark.parametrize(("vehicle", "hinge"), [("truck5", "revolute"), ("truck5", "linear"),
                                                ("truck5-tridem", "revolute"),
                                                ("truck3", "revolute")])
def test_exudyn_eigenvalues_of_the_jointed_trucks(vehicle, hinge):
    # Exudyn's own eigenvalue analysis of its multibody model (joint as a constraint: projected
    # on the null space of the constraint Jacobian by SVD) against the hand-assembled,
    # hinge-eliminated matrices: vehicle on rigid ground plus the bare beam (every wheel on a
    # flat approach). The horizontal coordinates of the bodies carry no stiffness: their zero
    # eigenvalues (one per free horizontal motion) are dropped. rtol 1e-7 as in test_exudyn.py
    # (numerical differentiation of the contact user function).
    pytest.importorskip("exudyn")
    from vbi.solvers import exudyn_solver

    scenario = Scenario(load_vehicle(vehicle), load_bridge("span25"), Profile([0.0, 60.0],
                                                                             [0.0, 0.0]),
                        approach_length=15.0)
    model = exudyn_solver.build_model(scenario, hinge=hinge)
    frequencies, _ = model.mbs.ComputeODE2Eigenvalues(convert2Frequencies=True)
    frequencies = np.sort(frequencies)
    n_free = int(np.sum(frequencies < 1e-3))
    assert 1 <= n_free <= len(model.passive_coordinates)
    if vehicle == "truck3":
        mass, stiffness = _truck3_by_hand()
    else:
        mass, stiffness, _, _ = _truck5_by_hand(vehicle == "truck5-tridem")
    expected = np.sort(np.concatenate([_frequencies(stiffness, mass),
                                       scenario.bridge.natural_frequencies()]))
    assert_allclose(frequencies[n_free:], expected, rtol=1e-7)


# ---------------------------------------------------------------------- VBI-2D's own results
def _vbi2d_case():
    """VBI-2D's run c1_truck5_smooth as a vbi scenario, on VBI-2D's time axis.

    VBI-2D starts its clock when the front axle is at the left support, with the other axles
    on the flat approach; vbi's starts with the rear axle at x = 0 (docs/architecture.md). An
    approach as long as the axle spacing (12.8 m) puts vbi's front axle on the support at t = 0,
    so both records share t_k = k Δt; the bridge is built from params.json (VBI-2D's I).
    """
    from vbi.bridge import Bridge

    beam = json.loads((VBI2D / "params.json").read_text())["beam"]
    bridge = Bridge(span=beam["L_m"], youngs_modulus=beam["E_Pa"], second_moment=beam["I_m4"],
                    mass_per_length=beam["rho_A_kg_per_m"],
                    damping_ratio=beam["damping_ratio_percent"] / 100.0,
                    n_elements=beam["n_elements"])
    vehicle = load_vehicle("truck5")
    scenario = Scenario(vehicle, bridge, Profile([0.0, 60.0], [0.0, 0.0]), speed=22.0,
                        approach_length=vehicle.axle_spacing)
    history = np.genfromtxt(VBI2D / "history.csv", delimiter=",", names=True)
    return scenario, history, beam


@needs_vbi2d
@pytest.mark.parametrize(("solver", "options", "bound"), [
    # Exudyn's Newmark average acceleration is VBI-2D's integrator ("Coupled" procedure,
    # β = 1/4, γ = 1/2, same 1 ms step, same 20 elements, the same hinge elimination in effect),
    # so the only differences left are Newton's tolerance and round-off: measured 2.5e-9 of the
    # peak mid-span displacement, 5e-9 of the peak contact force; bound 1e-6.
    ("exudyn", {"integrator": "trapezoidal"}, 1e-6),
    # Wilson-θ (θ = 1.421) is another second-order integrator at the same step: measured 2.9e-5
    # of the peak mid-span displacement and 2.1e-5 of the peak contact force (0.4 % of the peak
    # *dynamic* contact force, axle 1), integration error of the two methods. The issue asks for
    # 1 % of the peak; bound 1e-4, still far inside it.
    ("wilson", {}, 1e-4),
])
def test_truck5_reproduces_vbi2d_on_a_smooth_25m_beam(solver, options, bound):
    if solver == "exudyn":
        pytest.importorskip("exudyn")
    scenario, history, beam = _vbi2d_case()
    assert_allclose(scenario.bridge.rayleigh_coefficients,
                    (beam["rayleigh_alpha_1_per_s"], beam["rayleigh_beta_s"]), rtol=1e-9)
    response = simulate(scenario, solver, **options)
    n = response.time.size  # VBI-2D stores one more step (t = 1.719 s); compare the common part
    assert n == history.size - 1
    assert_allclose(response.time, history["t_s"][:n], rtol=0, atol=1e-9)
    positions = np.column_stack([history[f"x_axle{i}_m"] for i in range(1, 6)])[:n]
    assert_allclose(response.axle_positions - scenario.bridge_start, positions, atol=1e-9)
    midspan = history["w_mid_m"][:n]
    assert np.abs(response.midspan_displacement - midspan).max() <= bound * np.abs(midspan).max()
    contact = np.column_stack([history[f"P_axle{i}_N"] for i in range(1, 6)])[:n]
    assert np.all(np.abs(response.contact_force - contact).max(axis=0)
                  <= bound * np.abs(contact).max(axis=0))
    dynamic = contact - scenario.vehicle.static_axle_loads
    assert np.all(np.abs(response.contact_force - contact).max(axis=0)
                  <= 1e-2 * np.abs(dynamic).max(axis=0))  # 1 % of the dynamic part, too


# ---------------------------------------------------------------------- identification
_AXLES = {"truck3": ("axle1", "axle2", "axle3"),
          "truck5": ("axle1", "axle2", "axle3", "axle4", "axle5")}


@pytest.mark.parametrize(("vehicle", "sensors", "match"), [
    # one rigid body: its body points see only bounce and pitch, rank 2 for 3 forces
    ("truck3", None, r"see only 2 independent combinations of the 3 .* add the "
                     r"accelerometer\(s\) axle1 "),
    # tractor and trailer: three body motions for five forces
    ("truck5", None, r"see only 3 .* of the 5 .* add the accelerometer\(s\) axle1, axle3 "),
    # a walking-beam group: its three tyres act through two DOFs, whatever the sensors
    ("truck5-tridem", _AXLES["truck5"], r"axles 3, 4, 5 share group 1 \('tridem'\)"),
])
def test_layouts_that_cannot_see_every_force_are_refused(vehicle, sensors, match):
    scenario = Scenario.from_names(vehicle, None, road_class="A", seed=1, distance=20.0,
                                   sensors=sensors)
    measurement = simulate(scenario, "wilson").measure(snr_db=20, seed=2)
    with pytest.raises(ParameterError, match=match):
        identify(measurement, scenario.vehicle)


def test_rank_of_body_and_axle_layouts():
    # Closed form of the rank: body sensors span the body DOFs (2 for a rigid truck, 3 with a
    # trailer); each axle accelerometer adds its own force (direct feedthrough m_u ÿ_u = ... − F).
    truck3, truck5 = load_vehicle("truck3"), load_vehicle("truck5")
    assert force_identifiability(truck3, ("body1", "body2")).rank == 2
    assert force_identifiability(truck3, ("body1", "body2", "axle2")).rank == 3
    assert force_identifiability(truck5, ("body1", "body3", "body5")).rank == 3
    assert force_identifiability(truck5, ("body1", "body3", "body5", "axle1", "axle4")).rank == 5
    # statically indeterminate combinations: axles minus rigid-body modes (2 and 3 here)
    assert force_identifiability(truck3, _AXLES["truck3"]).indeterminate.shape == (3, 1)
    assert force_identifiability(truck5, _AXLES["truck5"]).indeterminate.shape == (5, 2)
    assert force_identifiability(load_vehicle("halfcar"),
                                 ("body1", "body2")).indeterminate.shape == (2, 0)


def test_indeterminate_load_sharing_is_what_accelerations_cannot_see():
    # Noise-free axle accelerometers on truck3 (class A): the identification error lies almost
    # entirely (measured 99.93 % of its energy) in the self-equilibrated combination of the
    # three forces, which deflects the suspensions without accelerating anything; the
    # determinate part is identified to within 5 % of its peak (measured 1.6-4.6 %, the
    # half-car's noise-free figure with axle sensors is 2.8 %).
    scenario = Scenario.from_names("truck3", "span25", road_class="A", seed=1,
                                   sensors=_AXLES["truck3"], approach_length=20.0)
    response = simulate(scenario, "wilson")
    identified = identify(response.measure(snr_db=200, seed=2), scenario.vehicle, lam=1e-14)
    basis = identified.info["indeterminate_forces"]
    error = identified.forces - response.tyre_force
    assert np.sum((error @ basis) ** 2) / np.sum(error**2) > 0.99
    assert np.all(force_rmse_percent(determinate_part(identified.forces, basis),
                                     determinate_part(response.tyre_force, basis)) < 5.0)


@pytest.mark.parametrize(("vehicle", "layout", "bound"), [
    # Bounds in % of the peak dynamic force, on the determinate part, class A, 20 dB, L-curve
    # (the smoother and the likelihood rule on truck5: the slow test below).
    # The half-car achieves 5.7 / 5.8 % with its two body accelerometers on this road (5.2 /
    # 5.3 % in `vbi run`; paper Table 4: 6.18 / 8.32 %). With a body accelerometer above each
    # axle *and* an axle accelerometer on each, every force is seen directly and through the
    # body: no axle should do worse than the half-car (measured 1.5-4.6 %): 6 %.
    ("truck3", "body+axle", 6.0),
    ("truck5", "body+axle", 6.0),
    # Axle accelerometers alone see each force only through its unsprung mass, whose signal is
    # dominated by the hop mode and carries noise scaled to that larger signal (20 dB per
    # channel): measured 3.3-6.2 % (truck3) and 4.3-11.4 % (truck5, two seeds): twice the
    # half-car's figure for truck3, 13 % for truck5 (its 12 Hz trailer hop modes are the least
    # damped, 1 kN s/m suspensions).
    ("truck3", "axle", 12.0),
    pytest.param("truck5", "axle", 13.0, marks=pytest.mark.slow),
])
def test_trucks_identified_from_axle_accelerometers(vehicle, layout, bound):
    axles = _AXLES[vehicle]
    bodies = tuple(name.replace("axle", "body") for name in axles)
    sensors = axles if layout == "axle" else bodies + axles
    # truck5: a shorter record (rear axle to 22 m, 1001 samples; measured 2.3-4.5 % with
    # body + axle sensors, 3.9-8.7 % with axle sensors) keeps the test at a few seconds
    shorter = {"approach_length": 5.0, "distance": 22.0} if vehicle == "truck5" else {
        "approach_length": 20.0}
    scenario = Scenario.from_names(vehicle, "span25", road_class="A", seed=1, sensors=sensors,
                                   **shorter)
    response = simulate(scenario, "wilson")
    identified = identify(response.measure(snr_db=20, seed=2), scenario.vehicle)
    basis = identified.info["indeterminate_forces"]
    rmse = force_rmse_percent(determinate_part(identified.forces, basis),
                              determinate_part(response.tyre_force, basis))
    assert rmse.shape == (scenario.vehicle.n_axles,)
    assert np.all(rmse < bound), rmse


@pytest.mark.slow
def test_smoother_and_likelihood_rule_work_for_an_articulated_truck():
    # The Kalman/RTS smoother and the marginal-likelihood λ on truck5 (8 DOF, 5 forces): same
    # bound as DP with the same layout above (measured 3.1-5.6 % here), and a posterior
    # standard deviation per axle that is zero at the known start ("rest") and positive after
    # it, below the peak dynamic force (it includes the indeterminate load sharing's spread).
    sensors = tuple(f"body{i}" for i in range(1, 6)) + _AXLES["truck5"]
    scenario = Scenario.from_names("truck5", "span25", road_class="A", seed=1, sensors=sensors,
                                   approach_length=20.0)
    response = simulate(scenario, "wilson")
    identified = identify(response.measure(snr_db=20, seed=2), scenario.vehicle,
                          method="smoother", lam="ml")
    basis = identified.info["indeterminate_forces"]
    rmse = force_rmse_percent(determinate_part(identified.forces, basis),
                              determinate_part(response.tyre_force, basis))
    assert np.all(rmse < 6.0), rmse
    std = identified.force_std
    assert std.shape == response.tyre_force.shape
    assert np.all(std[0] == 0.0) and np.all(std[1:] > 0.0)
    assert np.all(std < np.abs(response.tyre_force).max(axis=0))


def test_centre_of_gravity_height_in_the_vehicle_file(tmp_path):
    text = _truck5_text(('[body]  # the tractor\n', '[body]  # the tractor\n'
                         'centre_of_gravity_height = { value = 1.1, unit = "m" }\n'))
    vehicle = load_vehicle(_toml(tmp_path, text))
    assert vehicle.centre_of_gravity_height == pytest.approx(1.1)
    # the couple m a h acts on the tractor's pitch only (trailer height 0): r = (0, 4500 · 1.1, 0…)
    assert_allclose(vehicle.longitudinal_inertia_load, [0.0, 4950.0] + [0.0] * 6, atol=1e-9)
    bad = text.replace("value = 1.1", "value = -1.1")
    with pytest.raises(ParameterError, match="centre_of_gravity_height"):
        load_vehicle(_toml(tmp_path, bad))
