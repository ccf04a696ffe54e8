"""Exudyn forward simulator: agreement with Wilson-θ, eigenvalues, static start, bad options.

Reference figures come from the model-to-model study (``python studies/model_to_model.py
--out DIR``, exudyn 1.13.6, 15 cases): at 1 ms the two simulators differ by at most 0.194 % of
the peak on the half-car (span15/25/35 x ISO classes A, C, E at 22 m/s) and 0.139 % on the
laboratory vehicles (V1, V2 at 0.46/0.93/1.63 m/s), and the difference shrinks at an observed
order of 1.86-2.18 when the step is halved. The tests below use short crossings of those kinds.
"""

from __future__ import annotations

import csv
import dataclasses
import importlib.util
import pathlib
import subprocess
import sys

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose, assert_array_equal

from vbi import Axle, Profile, Scenario, Vehicle, load_bridge, load_vehicle, simulate
from vbi.coupling import CoupledSystem, contact_geometry
from vbi.errors import MissingDependencyError, ParameterError, SolverError
from vbi.solvers import exudyn_solver  # imports without Exudyn (it is imported lazily)

pytest.importorskip("exudyn")

pytestmark = pytest.mark.exudyn


def _user_vehicle() -> Vehicle:
    """A user's three-axle vehicle mixing tyred and rigid axles, with tyre damping (c_c > 0
    exercises the convective term v N'ᵀ w of Eq. 7)."""
    return Vehicle(body_mass=20_000.0, pitch_inertia=1.2e5, name="user", axles=(
        Axle(3.0, 5e5, 1.5e4, unsprung_mass=800.0, tyre_stiffness=2e6, tyre_damping=2e3),
        Axle(-1.0, 8e5, 2e4),
        Axle(-2.5, 8e5, 2e4, unsprung_mass=1000.0, tyre_stiffness=3e6, tyre_damping=1e3),
    ))


def _signals(response) -> dict[str, np.ndarray]:
    signals = {"tyre_force": response.tyre_force, "sensor": response.sensor_acceleration}
    if response.midspan_displacement is not None:
        signals["midspan"] = response.midspan_displacement[:, None]
    return signals


def _away_from_road_kinks(scenario: Scenario, samples: int = 3) -> np.ndarray:
    """Output samples farther than ``samples`` from a damped contact crossing a support.

    Under a loaded beam the road has a kink at each support (the beam's end rotation), so the
    road rate ẇ_v of Eq. (7) jumps there and so does a damped contact force (c_c > 0). At a
    jump both integrators have an O(1) local error that no step refinement removes (measured:
    a 0.048 % peak in the body acceleration above the user vehicle's damped rigid wheel at
    0.5, 0.25 ms alike); the response after it converges at second order again.
    """
    keep = np.ones(scenario.n_samples, dtype=bool)
    if scenario.bridge is None:
        return keep
    positions = scenario.axle_positions(scenario.time)
    reach = samples * scenario.speed / scenario.fs
    for support in (scenario.bridge_start, scenario.bridge_start + scenario.bridge.span):
        near = np.abs(positions - support) <= reach
        keep &= ~np.any(near[:, scenario.vehicle.contact_damping > 0.0], axis=1)
    return keep


def _relative_differences(scenario: Scenario) -> dict[str, np.ndarray]:
    """max|exudyn − wilson| / max|wilson| per signal column, away from road kinks."""
    wilson, exudyn = simulate(scenario, "wilson"), simulate(scenario, "exudyn")
    assert exudyn.solver == "exudyn"
    assert_allclose(exudyn.time, wilson.time, rtol=0, atol=0)  # the same output grid
    assert_allclose(exudyn.axle_positions, wilson.axle_positions, rtol=0, atol=0)
    keep = _away_from_road_kinks(scenario)
    reference, other = _signals(wilson), _signals(exudyn)
    return {name: np.abs(other[name] - signal)[keep].max(axis=0) / np.abs(signal).max(axis=0)
            for name, signal in reference.items()}


AGREEMENT_CASES = {
    # name: (scenario, bound at 1 ms): the study's worst figure at 1 ms (0.194 % half-car,
    # 0.139 % lab) with a margin of 1.3 for another road realisation and a shorter crossing.
    "halfcar-span15-E": (lambda: Scenario.from_names(
        "halfcar", "span15", road_class="E", seed=11, approach_length=5.0), 0.25e-2),
    "lab-v2-lab-beam": (lambda: Scenario.from_names(
        "lab-v2", "lab-beam", road_class="A", seed=12, speed=1.63, approach_length=0.5,
        fs=100.0, substeps=10), 0.18e-2),
    "halfcar-rigid-road": (lambda: Scenario.from_names(
        "halfcar", None, road_class="C", seed=13, distance=20.0), 0.25e-2),
    # not in the study: same physics and step as the half-car, so the half-car's bound
    "single-axle-span15": (lambda: Scenario.from_names(
        "single-axle", "span15", road_class="C", seed=15, approach_length=5.0), 0.25e-2),
    "user-vehicle-span15": (lambda: Scenario.from_names(
        _user_vehicle(), "span15", road_class="C", seed=14, approach_length=5.0,
        sensors=("body1", "axle1", "body2", "axle3")), 0.25e-2),
}


@pytest.mark.parametrize("name", list(AGREEMENT_CASES))
def test_exudyn_agrees_with_wilson_at_second_order(name):
    make, tolerance = AGREEMENT_CASES[name]
    scenario = make()
    coarse = _relative_differences(scenario)
    fine = _relative_differences(dataclasses.replace(scenario, substeps=2 * scenario.substeps))
    for signal, difference in coarse.items():
        assert difference.max() <= tolerance, (signal, difference)
        # Both integrators are second order, so their difference is too: the study observes
        # orders 1.86-2.18. A first-order error (a lagged coupling, loads at the wrong time)
        # or a step-independent model difference (exact rotation kinematics on rough roads)
        # would give an order near 1 or 0.
        order = np.log2(difference / fine[signal])
        assert np.all((order > 1.7) & (order < 2.4)), (signal, order)


def test_trapezoidal_integrator_and_substeps_option():
    # Newmark average acceleration is second order too: against Wilson-θ it differs as
    # generalised-α does (measured 0.19 % of the peak here, both), so the half-car bound of
    # 0.25 % applies. ``substeps`` refines the step while the outputs stay on the scenario's
    # grid, and equals refining the scenario itself (same computation: round-off only).
    scenario = Scenario.from_names("halfcar", "span15", road_class="C", seed=16,
                                   approach_length=5.0)
    wilson = simulate(scenario, "wilson")
    trapezoidal = simulate(scenario, "exudyn", integrator="trapezoidal")
    peak = np.abs(wilson.tyre_force).max(axis=0)
    assert np.all(np.abs(trapezoidal.tyre_force - wilson.tyre_force).max(axis=0) <= 0.25e-2 * peak)
    refined = simulate(scenario, "exudyn", substeps=2)
    direct = simulate(dataclasses.replace(scenario, substeps=2), "exudyn")
    assert_allclose(refined.time, scenario.time, rtol=0, atol=0)
    assert refined.info["step"] == pytest.approx(0.5 / scenario.fs)
    assert_allclose(refined.tyre_force, direct.tyre_force, rtol=0, atol=1e-12 * peak.max())


EIGEN_CASES = {
    "halfcar-span25": ("halfcar", "span25"),
    "lab-v1-lab-beam": ("lab-v1", "lab-beam"),
    "single-axle-span15": ("single-axle", "span15"),
    "user-span35": (_user_vehicle, "span35"),
    "halfcar-rigid-road": ("halfcar", None),
}


@pytest.mark.parametrize("name", list(EIGEN_CASES))
def test_exudyn_eigenvalues_are_the_vehicle_and_bridge_frequencies(name):
    # At t = 0 every wheel is on the approach, so the undamped coupled model splits into the
    # vehicle on rigid ground (Vehicle.natural_frequencies) and the bare beam
    # (Bridge.natural_frequencies). Exudyn differentiates the contact user function
    # numerically (relative epsilon 1e-7) on forces linear in the state, which leaves ~1e-9
    # relative error (measured 8e-10): rtol 1e-7.
    vehicle, bridge = EIGEN_CASES[name]
    vehicle = vehicle() if callable(vehicle) else load_vehicle(vehicle)
    bridge = load_bridge(bridge) if bridge is not None else None
    scenario = Scenario.from_names(vehicle, bridge, approach_length=10.0,
                                   distance=None if bridge is not None else 10.0)
    model = exudyn_solver.build_model(scenario)
    frequencies, _ = model.mbs.ComputeODE2Eigenvalues(
        constrainedCoordinates=model.passive_coordinates, convert2Frequencies=True)
    expected = [vehicle.natural_frequencies()]
    if bridge is not None:
        expected.append(bridge.natural_frequencies())
    assert_allclose(np.sort(frequencies), np.sort(np.concatenate(expected)), rtol=1e-7)


def test_exudyn_eigenvalues_of_the_vehicle_standing_on_the_bridge():
    # Front axle of the half-car 4.75 m onto span15 (rear on the support): the tyre couples
    # vehicle and beam. The reference is the generalised eigenproblem of the assembled
    # matrices of vbi.coupling, K_s = K0 + G k_c Gᵀ (Eq. 8 at t = 0), independent of the
    # Exudyn items. rtol 3e-7: Exudyn's numerical Jacobian of the contact user function
    # leaves more here than on rigid ground, where the tyre couples nothing: the third mode
    # (5.65 Hz, the body's bounce on the beam) agreed to 1.13e-7 on an AMD EPYC (session 10),
    # within 1e-7 on the machine the test was written on; every other mode within 2e-9.
    scenario = Scenario.from_names("halfcar", "span15", approach_length=0.0)
    system = CoupledSystem.of(scenario)
    first = contact_geometry(scenario, scenario.time[:1])
    basis = system.basis(first)[0]
    stiffness = system.stiffness + basis @ (system.contact_stiffness[:, None] * basis.T)
    expected = np.sqrt(scipy.linalg.eigh(stiffness, system.mass, eigvals_only=True)) / (2 * np.pi)
    uncoupled = np.sort(np.concatenate([scenario.vehicle.natural_frequencies(),
                                        scenario.bridge.natural_frequencies()]))
    assert np.abs(expected / uncoupled - 1).max() > 1e-3  # the coupling does shift them
    model = exudyn_solver.build_model(scenario)
    frequencies, _ = model.mbs.ComputeODE2Eigenvalues(
        constrainedCoordinates=model.passive_coordinates, convert2Frequencies=True)
    assert_allclose(np.sort(frequencies), expected, rtol=3e-7)


ROADS = {
    "flat": Profile([0.0, 80.0], [0.0, 0.0]),
    "raised": Profile([0.0, 80.0], [5e-3, 5e-3]),  # static start at +5 mm
    "grade": Profile([0.0, 80.0], [0.0, 0.08]),  # 1e-3 grade: start with a climb rate
}


@pytest.mark.parametrize("vehicle", ["halfcar", "lab-v2", "single-axle"])
@pytest.mark.parametrize("road", list(ROADS))
def test_static_start_gives_no_transient_on_a_smooth_rigid_road(vehicle, road):
    # The quasi-static start (docs/architecture.md) is an exact solution on a road of constant
    # grade: no tyre force, no acceleration, the body following the road. Exudyn's state is
    # exact to round-off (measured <= 5e-15 of the static load, 3e-14 m/s²), hence 1e-10 and
    # 1e-9 m/s²: a start from the wrong state would give forces of order 1e-3 of the load
    # or more (a 5 mm raise on 1.75e6 N/m tyres is 10 % of it).
    vehicle = load_vehicle(vehicle)
    scenario = Scenario(vehicle, None, ROADS[road], speed=22.0, approach_length=20.0)
    response = simulate(scenario, "exudyn")
    load = vehicle.static_axle_loads.min()
    assert np.abs(response.tyre_force).max() < 1e-10 * load
    assert np.abs(response.sensor_acceleration).max() < 1e-9
    # bounce = the road height under the centre of gravity (axle offsets are from it)
    centre = response.axle_positions[:, -1] - vehicle.axle_offsets[-1]
    assert_allclose(response.vehicle_displacement[:, 0], ROADS[road].height(centre), rtol=0,
                    atol=1e-9)


def test_static_start_gives_no_transient_before_the_bridge():
    # A flat road: the vehicle rolls undisturbed (exactly 0 measured) until its front axle
    # reaches the beam, which stays at rest and unloaded until then.
    scenario = Scenario(load_vehicle("halfcar"), load_bridge("span15"),
                        Profile([0.0, 130.0], [0.0, 0.0]), speed=22.0, approach_length=20.0)
    response = simulate(scenario, "exudyn")
    before = response.axle_positions[:, 0] < scenario.bridge_start - 1e-9
    assert before.sum() > 100
    loads = scenario.vehicle.static_axle_loads
    assert np.abs(response.tyre_force[before]).max() < 1e-9 * loads.min()
    assert np.abs(response.bridge_dofs[before]).max() < 1e-15
    assert np.abs(response.tyre_force[~before]).max() > 1e-3 * loads.min()  # then it does move


def _short() -> Scenario:
    return Scenario.from_names("halfcar", "span15", approach_length=5.0, distance=2.0)


@pytest.mark.parametrize(
    "options, error, match",
    [
        ({"integrator": "euler"}, ParameterError, "integrator must be one of"),
        ({"spectral_radius": 1.5}, ParameterError, r"spectral_radius must be in \[0.0, 1.0\]"),
        ({"spectral_radius": -0.1}, ParameterError, "spectral_radius must be in"),
        ({"spectral_radius": float("nan")}, ParameterError, "spectral_radius must be finite"),
        ({"spectral_radius": "0.9"}, TypeError, "spectral_radius must be a real number"),
        ({"integrator": "trapezoidal", "spectral_radius": 0.8}, ParameterError,
         "spectral_radius=0.8 is a parameter of integrator='generalized-alpha'"),
        ({"substeps": 0}, ParameterError, "substeps must be >= 1"),
        ({"substeps": 1.5}, TypeError, "substeps must be an integer"),
        ({"newton_relative_tolerance": 0.0}, ParameterError, "newton_relative_tolerance must be > 0"),
        ({"newton_absolute_tolerance": -1.0}, ParameterError, "newton_absolute_tolerance must be > 0"),
        ({"newton_max_iterations": 0}, ParameterError, "newton_max_iterations must be >= 1"),
        ({"newton_max_iterations": 2.0}, TypeError, "newton_max_iterations must be an integer"),
        ({"theta": 1.4}, TypeError, "unexpected keyword argument.*theta"),
    ],
)
def test_bad_options_raise_naming_the_option(options, error, match):
    with pytest.raises(error, match=match):
        simulate(_short(), "exudyn", **options)


def test_newton_failure_is_a_solver_error():
    # One Newton iteration cannot reach a 1e-14 residual: the step must fail loudly.
    with pytest.raises(SolverError, match=r"Newton iteration failed after t = .* s \(in step \d+"):
        simulate(_short(), "exudyn", newton_max_iterations=1, newton_relative_tolerance=1e-14,
                 newton_absolute_tolerance=1e-14)


def test_non_finite_state_is_a_solver_error(monkeypatch):
    # A non-finite value in Exudyn's recorded states must not reach the Response.
    record = exudyn_solver._StateRecorder.__call__

    def corrupted(self, mbs, t):
        done = record(self, mbs, t)
        if self.rows == 8:  # sample 7 (t = 7 ms) was just written
            self.velocity[7, 0] = np.nan
        return done

    monkeypatch.setattr(exudyn_solver._StateRecorder, "__call__", corrupted)
    with pytest.raises(SolverError, match="non-finite at t = 0.007 s"):
        simulate(_short(), "exudyn")


@pytest.mark.parametrize("name", ["span15", "braking-span2x20-substeps"])
def test_contact_geometry_in_small_blocks_equals_one_block(name, monkeypatch):
    # The contact geometry is evaluated a block of steps at a time (issue 18, item 3). Blocks
    # of 7 steps (the crossing spans many, and Exudyn revisits step 0 for the initial
    # accelerations) must give the same crossing as one block: each value is computed by the
    # same elementwise expressions whatever the block, so they agree to round-off (1e-12 of the
    # peak; measured: bit-equal). The braking case covers the braking couple's user function.
    scenario = {
        "span15": _short,
        "braking-span2x20-substeps": lambda: dataclasses.replace(Scenario.from_names(
            "halfcar", "span2x20", road_class="A", seed=1, approach_length=2.0, distance=6.0,
            acceleration=-2.0, fs=500.0), substeps=2),
    }[name]()
    whole = simulate(scenario, "exudyn")
    n_steps = (scenario.n_samples - 1) * scenario.substeps
    assert exudyn_solver._ContactBlocks(scenario, scenario.step, n_steps).size > n_steps
    n_b = scenario.bridge.n_free
    n_axles = scenario.vehicle.n_axles
    monkeypatch.setattr(exudyn_solver, "BLOCK_BYTES", 7 * 8 * n_axles * (4 * n_b + 64))
    assert exudyn_solver._ContactBlocks(scenario, scenario.step, n_steps).size == 7
    blocked = simulate(scenario, "exudyn")
    for field in ("tyre_force", "vehicle_acceleration", "sensor_acceleration", "bridge_dofs"):
        reference = getattr(whole, field)
        assert_allclose(getattr(blocked, field), reference, rtol=0,
                        atol=1e-12 * np.abs(reference).max())


def test_states_recorded_at_the_steps_equal_exudyns_own_sensors():
    # The post-step recorder replaced Exudyn's node sensors (stored at every step): the same
    # numbers must come out. Reference: Exudyn's SensorNode (Coordinates, _t, _tt; the rigid
    # bodies' Acceleration and AngularAcceleration) on the same model, read back with
    # GetSensorStoredData; both copy the same doubles, so they agree exactly. Substeps = 2
    # also checks that only every other step is an output sample.
    import exudyn
    from exudyn.itemInterface import SensorNode

    scenario = dataclasses.replace(_short(), substeps=2)
    model = exudyn_solver.build_model(scenario)
    nodes = range(model.mbs.systemData.NumberOfNodes())
    rigid = [node for node in nodes if model.mbs.GetNode(node)["nodeType"] == "RigidBody2D"]
    assert rigid  # the half-car's body
    kinds = {node: ("Coordinates", "Coordinates_t", "Coordinates_tt")
             + (("Acceleration", "AngularAcceleration") if node in rigid else ())
             for node in nodes}
    sensors = {(node, kind): model.mbs.AddSensor(SensorNode(
        nodeNumber=node, storeInternal=True, writeToFile=False,
        outputVariableType=getattr(exudyn.OutputVariableType, kind))) for node in nodes
        for kind in kinds[node]}
    model.mbs.Assemble()
    recorder = exudyn_solver._StateRecorder(model, scenario.n_samples, scenario.substeps)
    model.mbs.SetPostStepUserFunction(recorder)
    settings = exudyn_solver._settings(exudyn, model, "generalized-alpha", 0.9, 1e-8, 1e-6, 25)
    settings.solution.sensors.writePeriod = 0.5 * model.step
    assert model.mbs.SolveDynamic(settings, showHints=False, showCausingItems=False)
    assert recorder.rows == scenario.n_samples
    stored = {key: np.asarray(model.mbs.GetSensorStoredData(s))[::2, 1:]
              for key, s in sensors.items()}
    index = {}
    for node in nodes:  # ODE2 index -> (node, local coordinate)
        first = model.mbs.GetNodeODE2Index(node)
        for local in range(stored[(node, "Coordinates")].shape[1]):
            index[first + local] = (node, local)
    for array, kind in ((recorder.displacement, "Coordinates"),
                        (recorder.velocity, "Coordinates_t"),
                        (recorder.acceleration, "Coordinates_tt")):
        expected = np.column_stack([stored[(index[c][0], kind)][:, index[c][1]]
                                    for c in model.coordinates])
        assert_array_equal(array, expected)
    # sensor accelerations as the solver read them before: a rigid body's bounce from its
    # Acceleration (y component), its pitch from its AngularAcceleration (z component)
    expected = []
    for c in model.physical_coordinates:
        node, local = index[c]
        if node in rigid:
            kind = "Acceleration" if local == 1 else "AngularAcceleration"
            expected.append(stored[(node, kind)][:, 1 if local == 1 else 2])
        else:
            expected.append(stored[(node, "Coordinates_tt")][:, local])
    assert_array_equal(recorder.physical_acceleration, np.column_stack(expected))


def test_contact_loads_off_the_step_grid_are_refused(monkeypatch):
    # The contact geometry is tabulated at t_k = k Δt; were Exudyn to take other steps (here:
    # twice as many as the model was built for), the road must not silently shift.
    settings = exudyn_solver._settings

    def finer(exu, model, *args):
        changed = settings(exu, model, *args)
        changed.timeIntegration.numberOfSteps = 2 * model.n_steps
        return changed

    monkeypatch.setattr(exudyn_solver, "_settings", finer)
    with pytest.raises(SolverError, match="off the integration grid"):
        simulate(_short(), "exudyn")


def test_missing_exudyn_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "exudyn", None)  # `import exudyn` now raises ImportError
    with pytest.raises(MissingDependencyError, match="pip install.*exudyn.*solver='wilson'"):
        simulate(_short(), "exudyn")


def test_too_old_exudyn_is_a_clear_error(monkeypatch):
    # Exudyn 1.9 and 1.11 fail on the 1.13 item and settings names: refuse them up front.
    import exudyn

    monkeypatch.setattr(exudyn, "__version__", "1.11.0")
    with pytest.raises(MissingDependencyError, match=r"Exudyn >= 1.13 .* found 1.11.0"):
        simulate(_short(), "exudyn")


def test_vbi_works_without_exudyn():
    # In a fresh interpreter where exudyn cannot be imported, the Wilson-θ path still runs.
    code = (
        "import sys; sys.modules['exudyn'] = None\n"
        "import vbi\n"
        "s = vbi.Scenario.from_names('halfcar', 'span15', approach_length=5.0, distance=2.0)\n"
        "vbi.simulate(s, 'wilson')\n"
        "try:\n"
        "    vbi.simulate(s, 'exudyn')\n"
        "except vbi.errors.MissingDependencyError:\n"
        "    print('missing')\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True, timeout=120)
    assert result.stdout.strip() == "missing"


def test_model_to_model_study_quick(tmp_path, capsys):
    # The study's CI size (two short crossings) writes both tables atomically (no temporary
    # file left) and reproduces the study's agreement and convergence.
    path = pathlib.Path(__file__).parents[1] / "studies" / "model_to_model.py"
    spec = importlib.util.spec_from_file_location("model_to_model", path)
    study = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = study  # dataclasses look their module up while decorating
    try:
        spec.loader.exec_module(study)
        assert study.main(["--quick", "--out", str(tmp_path)]) == 0
    finally:
        del sys.modules[spec.name]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model_to_model.csv",
                                                         "model_to_model.md"]
    with open(tmp_path / "model_to_model.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 2 * (5 + 5)  # 2 cases x 2 steps x 5 signals
    fine = [r for r in rows if r["order"] != "nan"]
    assert all(1.7 < float(r["order"]) < 2.4 for r in fine)
    assert max(float(r["relative_difference"]) for r in rows) < 0.25e-2
    assert "meets the target" in capsys.readouterr().out
