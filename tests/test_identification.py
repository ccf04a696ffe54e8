"""vbi.identify: forces and profile from simulated vehicle accelerations (issue 4).

Reference values are the forward simulations' own tyre forces and contact displacements; the
force error is the paper's Table 4 measure (SPEC §9): RMSE / max |F_true| in %.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import vbi
import vbi.identification
from vbi.errors import ParameterError
from vbi.identification import contact, registry
from vbi.identification.orchestrator import default_lam_grid


def _lam_ref(vehicle) -> float:
    return 1.0 / vehicle.total_mass**2


# ---------------------------------------------------------------- accuracy (issue 4, item 4)
@pytest.mark.parametrize("road_class, profile_seed, noise_seed", [("A", 11, 1), ("E", 12, 2)])
def test_force_rmse_span25_wilson(road_class, profile_seed, noise_seed):
    scenario = vbi.Scenario.from_names("halfcar", "span25", road_class=road_class,
                                       seed=profile_seed)
    response = vbi.simulate(scenario, solver="wilson")
    ident = vbi.identify(response.measure(snr_db=20.0, seed=noise_seed), scenario.vehicle,
                         lam="lcurve")
    rmse = vbi.force_rmse_percent(ident.forces, response.tyre_force)
    # issue 4: <= 10 % per axle (paper Table 4 mean 7.77 %); measured 5–6.5 % over 8 seeds
    assert np.all(rmse <= 10.0), rmse
    assert ident.lam_rule == "lcurve" and ident.lcurve.fallback is None
    assert ident.lam == ident.lcurve.lam[ident.lcurve.corner]


@pytest.mark.exudyn
@pytest.mark.parametrize("road_class, profile_seed, noise_seed", [("A", 11, 1), ("E", 12, 2)])
def test_force_rmse_span25_exudyn(road_class, profile_seed, noise_seed):
    pytest.importorskip("exudyn")
    scenario = vbi.Scenario.from_names("halfcar", "span25", road_class=road_class,
                                       seed=profile_seed)
    response = vbi.simulate(scenario, solver="exudyn")
    ident = vbi.identify(response.measure(snr_db=20.0, seed=noise_seed), scenario.vehicle,
                         lam="lcurve")
    rmse = vbi.force_rmse_percent(ident.forces, response.tyre_force)
    assert np.all(rmse <= 10.0), rmse  # issue 4; measured as with Wilson-θ data, 5–6.5 %


def test_noise_free_forces_converge_to_the_truth():
    """Noise-free data: the error falls with λ to a floor that is second order in the step.

    The floor is the model error of Eq. (9) (forces held over a step, read at the sample times
    as the mean of the two adjacent steps): halving h must divide it by about 4.
    """
    errors_lam = []
    scenario = vbi.Scenario.from_names(approach_length=30.0, fs=1000.0, substeps=8)
    response = vbi.simulate(scenario)
    measurement = response.measure(snr_db=None)
    for exponent in (0, -1, -2, -3, -6):
        lam = _lam_ref(scenario.vehicle) * 10.0**exponent
        ident = vbi.identify(measurement, scenario.vehicle, lam=lam)
        errors_lam.append(vbi.force_rmse_percent(ident.forces, response.tyre_force).max())
    assert np.all(np.diff(errors_lam) < 0), errors_lam  # shrinking with λ
    assert errors_lam[-1] < 0.15  # measured 0.09 % at 1000 Hz
    floors = []
    for fs in (500.0, 1000.0, 2000.0):
        scenario = vbi.Scenario.from_names(approach_length=30.0, fs=fs, substeps=int(8000 / fs))
        response = vbi.simulate(scenario)
        ident = vbi.identify(response.measure(snr_db=None), scenario.vehicle,
                             lam=_lam_ref(scenario.vehicle) * 1e-8)
        floors.append(vbi.force_rmse_percent(ident.forces, response.tyre_force).max())
    order = np.log2(np.array(floors[:-1]) / np.array(floors[1:]))
    # observed order 1.8 (2 expected; the integration step of the reference is 0.125 ms in all)
    assert np.all((order > 1.5) & (order < 2.5)), (floors, order)


def test_lab_vehicle_unknown_start_recovers_the_bridge_displacement():
    """Rigid-wheel V1, record starting in motion 0.5 m before the beam, drift corrected.

    Noise-free: what is left is the start transient of the suspension law (τ = c/k = 6 ms) and
    the step model error; measured 1.0 % of the rms displacement, tolerance 3 %.
    """
    bridge_start, span = 2.0, 5.4
    scenario = vbi.Scenario.from_names("lab-v1", "lab-beam", road_class="A", seed=3, speed=1.0,
                                       approach_length=bridge_start, fs=200.0, substeps=10)
    response = vbi.simulate(scenario)
    full = response.measure(snr_db=None)
    first = int(np.searchsorted(full.axle_positions[:, 1], bridge_start - 0.5))
    record = vbi.Measurement(full.signals[first:], full.fs, full.speed, full.sensors,
                             full.axle_positions[first:])
    window = (bridge_start, bridge_start + span)
    ident = vbi.identify(record, "lab-v1", lam=_lam_ref(scenario.vehicle),
                         initial_state="unknown", drift_correction=window)
    true = contact.linear_drift_correction(response.contact_displacement[first:],
                                           record.axle_positions, *window)
    for axle in range(2):
        on = (record.axle_positions[:, axle] >= window[0]) & (
            record.axle_positions[:, axle] <= window[1])
        error = ident.contact_displacement[on, axle] - true[on, axle]
        assert np.sqrt(np.mean(error**2)) < 0.03 * np.sqrt(np.mean(true[on, axle] ** 2))
        assert_allclose(ident.contact_displacement[on, axle][[0, -1]], 0.0, atol=1e-4)
    rmse = vbi.force_rmse_percent(ident.forces, response.tyre_force[first:])
    assert np.all(rmse < 0.5), rmse  # noise-free; measured 0.07 % and 0.12 %


def test_tyre_profile_on_the_approach_after_detrending(default_crossing):
    """Half-car from rest: w_v = y_u − F/K_t follows the road up to the unobservable drift.

    The rigid-body velocity at t = 0 (the road's slope under the wheels) is unknown to the
    accelerations, a linear drift, removed here by a straight-line fit; what is left with
    SNR 20 dB is measured at 6 % (axle 1) and 14 % (axle 2) of the profile rms, tolerance 25 %.
    """
    scenario, response = default_crossing
    ident = vbi.identify(response.measure(snr_db=20.0, seed=1), scenario.vehicle, lam="lcurve")
    for axle in range(2):
        x = ident.axle_positions[:, axle]
        on = x <= scenario.approach_length
        error = ident.contact_displacement[on, axle] - response.contact_displacement[on, axle]
        error -= np.polyval(np.polyfit(x[on], error, 1), x[on])
        assert np.sqrt(np.mean(error**2)) < 0.25 * np.std(response.road_height[on, axle])


# ---------------------------------------------------------------- result object and options
def test_result_fields_and_profile(default_crossing):
    scenario, response = default_crossing
    measurement = response.measure(snr_db=20.0, seed=3)
    ident = vbi.identify(measurement, "halfcar", lam=_lam_ref(scenario.vehicle))
    n = measurement.n_samples
    assert ident.forces.shape == ident.contact_displacement.shape == (n, 2)
    assert ident.states.shape == (n, 2 * scenario.vehicle.n_dof)
    assert ident.lam_rule == "given" and ident.lcurve is None and ident.method == "dp"
    assert ident.force_std is None and ident.scores == {}
    assert_allclose(ident.time, measurement.time, rtol=0, atol=0)
    profile = ident.profile(1)
    assert_allclose(profile.x, measurement.axle_positions[:, 1], rtol=0, atol=0)
    assert_allclose(profile.z, ident.contact_displacement[:, 1], rtol=0, atol=0)
    # Eq. (3) for an undamped tyre: w_v = y_u − F / K_t
    hop = ident.states[:, 2:4]
    assert_allclose(ident.contact_displacement, hop - ident.forces / np.array([1.75e6, 3.5e6]),
                    rtol=1e-12, atol=1e-15)


def test_lam_grid_gives_the_l_curve_on_it(default_crossing):
    scenario, response = default_crossing
    measurement = response.measure(snr_db=20.0, seed=4)
    grid = default_lam_grid(scenario.vehicle)
    assert grid.size >= 40 and np.allclose(np.diff(np.log(grid)), np.log(grid[1] / grid[0]))
    by_rule = vbi.identify(measurement, scenario.vehicle, lam="lcurve")
    by_grid = vbi.identify(measurement, scenario.vehicle, lam=grid)
    assert by_grid.lam_rule == "lcurve"
    assert_allclose(by_grid.lcurve.residual_norm, by_rule.lcurve.residual_norm, rtol=1e-12)
    assert by_grid.lam == by_rule.lam


def test_unknown_initial_state_on_a_record_from_rest(default_crossing):
    """On a record that does start at rest, estimating the start only changes its beginning.

    The first state is poorly determined by the first samples (forces and axle hop trade
    off), so the unknown start gives a transient of a few kN, which dies out with the
    closed-loop modes of the DP (|μ| ≈ 0.96 a step): measured 3 N of 15 kN after 0.2 s.
    """
    scenario, response = default_crossing
    measurement = response.measure(snr_db=20.0, seed=5)
    lam = 3.0 * _lam_ref(scenario.vehicle)
    rest = vbi.identify(measurement, scenario.vehicle, lam=lam)
    unknown = vbi.identify(measurement, scenario.vehicle, lam=lam, initial_state="unknown")
    later = measurement.time >= 0.25
    peak = np.abs(rest.forces).max()
    assert np.abs(unknown.forces[later] - rest.forces[later]).max() < 1e-4 * peak
    assert np.abs(unknown.forces[0]).max() > 0.0  # g_1 estimated, not imposed
    assert_allclose(rest.forces[0], 0.0, atol=0)  # "rest": zero dynamic force at t = 0


def test_drift_correction_removes_a_linear_trend():
    rng = np.random.default_rng(0)
    positions = np.linspace(0.0, 10.0, 201)[:, None] + np.array([0.4, 0.0])
    displacement = rng.standard_normal((201, 2)) * 1e-3
    trend = 0.02 - 0.3e-2 * positions
    once = contact.linear_drift_correction(displacement, positions, 2.0, 8.0)
    again = contact.linear_drift_correction(displacement + trend, positions, 2.0, 8.0)
    assert_allclose(again, once, rtol=0, atol=1e-15)  # a line is removed exactly
    for axle in range(2):
        assert_allclose(np.interp([2.0, 8.0], positions[:, axle], once[:, axle]), 0.0,
                        atol=1e-15)


def test_suspension_law_is_exact_for_linear_forces():
    """k e + c ė = F with F linear in time: e(t) = (F(t) − τ Ḟ) / k + C e^{−t/τ}."""
    vehicle = vbi.load_vehicle("lab-v1")
    fs, n = 200.0, 400
    t = np.arange(n) / fs
    slope = np.array([3.0, -2.0])  # Ḟ [N/s]
    forces = 0.5 + t[:, None] * slope
    k, c = vehicle.contact_stiffness, vehicle.contact_damping
    tau = c / k
    e0 = forces[0] / k  # the quasi-static start used by contact_deflection
    exact = (forces - tau * slope) / k + (e0 - (forces[0] - tau * slope) / k) * np.exp(-t[:, None]
                                                                                       / tau)
    assert_allclose(contact.contact_deflection(vehicle, forces, fs), exact, rtol=1e-12,
                    atol=1e-15)


def test_suspension_law_on_a_stack_of_records_is_each_record_alone():
    """Forces with leading axes (posterior draws, session 16): each record's deflection is the
    one it has alone, bit for bit."""
    vehicle = vbi.load_vehicle("lab-v1")
    forces = np.random.default_rng(2).standard_normal((3, 4, 50, 2))
    stacked = contact.contact_deflection(vehicle, forces, 100.0)
    assert stacked.shape == forces.shape
    for a in range(3):
        for b in range(4):
            np.testing.assert_array_equal(stacked[a, b],
                                          contact.contact_deflection(vehicle, forces[a, b], 100.0))


# ---------------------------------------------------------------- methods and λ rules by name
@pytest.mark.parametrize(
    "options, message",
    [
        ({"method": "kalman"},
         "method must be one of 'dp', 'smoother', 'road', 'latent', 'matern', 'matern-tail', "
         "'matern-shared'; got 'kalman'"),
        ({"lam": "aic"},
         "lam must be one of 'lcurve', 'gcv', 'ml', 'road-ml', 'latent-ml', 'matern-ml', "
         "'matern-tail-ml', 'matern-shared-ml'; got 'aic'"),
    ],
)
def test_unknown_names_list_the_registry(default_crossing, options, message):
    """An unknown method or λ rule is refused with the registry's names, in its order."""
    scenario, response = default_crossing
    with pytest.raises(ParameterError, match=message):
        vbi.identify(_short(response), scenario.vehicle, **options)
    kind = "method" if "method" in options else "lam"
    getter = registry.get_method if kind == "method" else registry.get_lam_rule
    with pytest.raises(ParameterError, match=message):
        getter(next(iter(options.values())))


def test_registry_entries_load_their_implementations():
    """Every registered name imports; the λ rules are in report order (lcurve, gcv, ml, ...)."""
    assert tuple(vbi.identification.LAM_RULES) == ("lcurve", "gcv", "ml", "road-ml",
                                                   "latent-ml", "matern-ml", "matern-tail-ml",
                                                   "matern-shared-ml")
    assert tuple(vbi.identification.METHODS) == ("dp", "smoother", "road", "latent", "matern",
                                                 "matern-tail", "matern-shared")
    for name in registry.METHODS:
        assert callable(registry.get_method(name))
    for name in registry.LAM_RULES:
        assert callable(registry.get_lam_rule(name))
    assert "gcv: generalised cross-validation" in registry.describe(registry.LAM_RULES)
    with pytest.raises(ParameterError, match="target must be 'module:function'"):
        registry.Entry("vbi.identification.dp.estimate", "a dot where the colon goes")


def test_a_registered_rule_is_found_by_name(monkeypatch, default_crossing):
    """A λ rule registered under a new name is used by identify and accepted by the CLI."""
    from vbi.cli.options import lam_option

    entry = registry.Entry("vbi.identification.lam_rules:choose_gcv", "GCV, registered again")
    monkeypatch.setitem(registry.LAM_RULES, "gcv-again", entry)
    scenario, response = default_crossing
    measurement = _short(response)
    ours = vbi.identify(measurement, scenario.vehicle, lam="gcv-again")
    reference = vbi.identify(measurement, scenario.vehicle, lam="gcv")
    assert ours.lam_rule == "gcv-again"
    assert_allclose(ours.lam, reference.lam, rtol=0)  # the same grid point, chosen the same way
    assert_allclose(ours.scores["gcv-again"], reference.scores["gcv"], rtol=0)
    assert lam_option("gcv-again") == "gcv-again"


def test_smoother_and_rules_dispatch():
    """method="smoother" and lam="gcv"/"ml" reach the smoother and the λ-rule modules."""
    scenario = vbi.Scenario.from_names(approach_length=20.0)
    response = vbi.simulate(scenario)
    measurement = response.measure(snr_db=20.0, seed=6)
    lam = 3.0 * _lam_ref(scenario.vehicle)
    dp_result = vbi.identify(measurement, scenario.vehicle, lam=lam)
    smoothed = vbi.identify(measurement, scenario.vehicle, lam=lam, method="smoother")
    # the smoother's mean is the DP solution of the same problem (SPEC §8: agreement 4e-7)
    assert_allclose(smoothed.forces, dp_result.forces, rtol=0,
                    atol=1e-6 * np.abs(dp_result.forces).max())
    assert smoothed.method == "smoother"
    assert smoothed.force_std.shape == smoothed.contact_displacement_std.shape == (
        measurement.n_samples, 2)
    assert np.all(smoothed.force_std[1:] > 0.0)
    for rule in ("gcv", "ml"):
        chosen = vbi.identify(measurement, scenario.vehicle, lam=rule)
        assert chosen.lam_rule == rule and chosen.lcurve is None
        assert chosen.scores[rule].shape == chosen.info["lam_grid"].shape
        assert chosen.info["lam_grid"][0] <= chosen.lam <= chosen.info["lam_grid"][-1]


# ---------------------------------------------------------------- bad input
def _short(response, n=200):
    m = response.measure(snr_db=20.0, seed=1)
    return vbi.Measurement(m.signals[:n], m.fs, m.speed, m.sensors, m.axle_positions[:n])


@pytest.mark.parametrize(
    "change, error, message",
    [
        ({"lam": 0.0}, ParameterError, "lam must be > 0"),
        ({"lam": -1e-8}, ParameterError, "lam must be > 0"),
        ({"lam": "aic"}, ParameterError, "lam must be one of"),
        ({"lam": [1e-9, 1e-8, 1e-8, 1e-7, 1e-6]}, ParameterError, "strictly increasing"),
        ({"lam": [1e-9, 1e-8]}, ParameterError, "at least 5"),
        ({"lam": 1e-8, "lam_grid": np.logspace(-9, -7, 9)}, ParameterError, "lam_grid is only"),
        ({"lam_grid": np.logspace(-7, -9, 9)}, ParameterError, "strictly increasing"),
        ({"method": "kalman"}, ParameterError, "method must be one of"),
        ({"initial_state": "moving"}, ParameterError, "initial_state must be one of"),
        ({"drift_correction": (5.0, 1.0)}, ParameterError, "x_a < x_b"),
        ({"drift_correction": (1.0, 500.0)}, ParameterError, "within the path of every wheel"),
        ({"drift_correction": 3.0}, ParameterError, "two road coordinates"),
        ({"lam": "gcv", "noise_std": 0.1}, ParameterError,
         "only by method='smoother' and method='road' and method='latent' and method='matern' "
         "and method='matern-tail' and method='matern-shared' and lam='ml'"),
        ({"method": "smoother", "noise_std": [0.1, 0.2, 0.3]}, ParameterError, "one per channel"),
        ({"lam": "gcv", "draws": 5}, ParameterError, "draws is used only by"),
        ({"lam": "lcurve", "unknown_option": 1}, TypeError, "unknown_option"),
    ],
)
def test_bad_options(default_crossing, change, error, message):
    scenario, response = default_crossing
    with pytest.raises(error, match=message):
        vbi.identify(_short(response), scenario.vehicle, **change)


def test_bad_measurements(default_crossing):
    scenario, response = default_crossing
    m = _short(response)
    with pytest.raises(ParameterError, match="at least as many channels as forces"):
        vbi.identify(vbi.Measurement(m.signals[:, :1], m.fs, m.speed, ("body1",),
                                     m.axle_positions), scenario.vehicle)
    with pytest.raises(ParameterError, match="needs an unsprung mass"):  # lab: rigid wheels
        vbi.identify(vbi.Measurement(m.signals, m.fs, m.speed, ("axle1", "body2"),
                                     m.axle_positions), "lab-v1")
    with pytest.raises(ParameterError, match="names axle 3"):
        vbi.identify(vbi.Measurement(m.signals, m.fs, m.speed, ("body1", "body3"),
                                     m.axle_positions), scenario.vehicle)
    with pytest.raises(ParameterError, match="axle_positions has 1 axles"):
        vbi.identify(vbi.Measurement(m.signals, m.fs, m.speed, m.sensors,
                                     m.axle_positions[:, :1]), scenario.vehicle)
    with pytest.raises(ParameterError, match="at least 4"):
        vbi.identify(_short(response, 3), scenario.vehicle, lam=1e-8)
    with pytest.raises(TypeError, match="measurement must be a vbi Measurement"):
        vbi.identify(m.signals, scenario.vehicle)
    with pytest.raises(TypeError, match="vehicle must be"):
        vbi.identify(m, 42)
    with pytest.raises(ParameterError, match="finite"):  # NaN samples: Measurement refuses them
        signals = m.signals.copy()
        signals[5, 1] = np.nan
        vbi.Measurement(signals, m.fs, m.speed, m.sensors, m.axle_positions)
