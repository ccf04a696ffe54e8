"""Tests of the shared-road prior (vbi.identification.shared_road) against dense Gaussian algebra.

Reference: the joint Gaussian of the stacked states and observations (accelerations and the
relations' zeros) of the model itself, built directly from ``x_j = T^{j−1} x_1 + Σ_{i<j}
T^{j−1−i} η_i`` and conditioned by a dense solve (no filter). At 100 Hz and 22 m/s the
half-car's rear axle is 21.6 samples behind the front, so the state has 36 entries and a
record of 60 samples is 2160 stacked states.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math

import numpy as np
import pytest
import scipy.linalg

import vbi
from vbi.errors import ParameterError, SolverError
from vbi.identification import latent, road, shared_road

FS = 100.0
SPEED = 22.0
CORNER = 8.0  # Hz
LAM = 4e-8  # (m/s²)²/N²
SIGMA2 = 3e-3  # (m/s²)²


needs_numba = pytest.mark.skipif(importlib.util.find_spec("numba") is None,
                                 reason="numba (the fast extra) is not installed")


@pytest.fixture(params=["numpy", pytest.param("compiled", marks=needs_numba)])
def path(request, monkeypatch):
    """Each test that takes it runs on the numpy path and on the compiled kernels
    (:mod:`vbi.identification._shared_road_kernels`)."""
    monkeypatch.setenv("VBI_NUMBA", "0" if request.param == "numpy" else "1")
    return request.param


@pytest.fixture(scope="module")
def vehicle():
    return vbi.load_vehicle("halfcar")


@pytest.fixture(scope="module")
def model(vehicle):
    base = latent.latent_force_model(vehicle, vehicle.default_sensors, FS, CORNER, CORNER)
    return shared_road.shared_road_model(base, vehicle.axle_offsets, SPEED, LAM, SIGMA2)


def _simulate(model, n_samples, rng):
    """A record of the unconditioned model: accelerations only (the relations' draws left)."""
    n = model.transition.shape[0]
    x = road.covariance_square_root(model.start) @ rng.standard_normal(n)
    root = road.covariance_square_root(model.process)
    n_sensors = model.base.observation.shape[0]
    data = np.empty((n_samples, n_sensors))
    for j in range(n_samples):
        data[j] = (model.observation[:n_sensors] @ x
                   + math.sqrt(SIGMA2) * rng.standard_normal(n_sensors))
        x = model.transition_at(j) @ x + root @ rng.standard_normal(n)
    return data


def _dense(model, n_samples):
    """Covariance of the stacked states and the stacked observation matrix and noise."""
    Q = model.process
    n = Q.shape[0]
    cov = np.zeros((n_samples * n, n_samples * n))
    cov[:n, :n] = model.start
    for j in range(1, n_samples):  # Cov(x_j, x_i) = T_{j−1} Cov(x_{j−1}, x_i) (i < j)
        T = model.transition_at(j - 1)
        rows = slice(j * n, (j + 1) * n)
        previous = slice((j - 1) * n, j * n)
        cov[rows, : j * n] = T @ cov[previous, : j * n]
        cov[rows, rows] = T @ cov[previous, previous] @ T.T + Q
        cov[: j * n, rows] = cov[rows, : j * n].T
    # a relation is observed from its start on (model.starts): the rows actually made
    made = (np.arange(n_samples)[:, None] >= model.starts[None, :]).ravel()
    H = scipy.linalg.block_diag(*[model.observation_at(j) for j in range(n_samples)])[made]
    noise = np.tile(model.noise, n_samples)[made]
    return cov, H, noise, made


def _observations(model, data, made):
    observed = np.zeros((data.shape[0], model.observation.shape[0]))
    observed[:, : data.shape[1]] = data
    return observed.ravel()[made]


def _gaussian_log_density(values, covariance):
    sign, log_det = np.linalg.slogdet(covariance)
    assert sign > 0
    return -0.5 * (values.size * math.log(2 * math.pi) + log_det
                   + values @ np.linalg.solve(covariance, values))


def _dense_posterior(model, data):
    """The dense conditioning's smoothed Matérn states (n_samples, n_x), force variances
    (n_samples, n_axles) and ``log p(d, 0) − log p(0)``."""
    n_samples = data.shape[0]
    cov, H, noise, made = _dense(model, n_samples)
    o = _observations(model, data, made)
    S = H @ cov @ H.T + np.diag(noise)
    gain = np.linalg.solve(S, H @ cov).T
    mean = (gain @ o).reshape(n_samples, -1)
    posterior = cov - gain @ H @ cov
    n = model.transition.shape[0]
    f = np.zeros((model.base.force_rows.shape[0], n))
    f[:, : model.n_x] = model.base.force_rows
    force_var = np.array([np.diag(f @ posterior[j * n : (j + 1) * n, j * n : (j + 1) * n] @ f.T)
                          for j in range(n_samples)])
    m = model.observation.shape[0]
    relations = np.flatnonzero(np.tile(np.arange(m) >= data.shape[1], n_samples)[made])
    log_p = (_gaussian_log_density(o, S)
             - _gaussian_log_density(o[relations], S[np.ix_(relations, relations)]))
    return mean[:, : model.n_x], force_var, log_p


def _assert_dense(model, data):
    """The smoother's means and force variances against the dense conditioning's to 1e-7,
    and its ``log p`` to 1e-5 (the tolerances of
    :func:`test_smoother_equals_dense_conditioning`)."""
    expected, force_var, dense_ll = _dense_posterior(model, data)
    result = shared_road.smooth(model, data)
    assert np.all(np.abs(result.states - expected) <= 1e-7 * np.abs(expected).max(axis=0))
    np.testing.assert_allclose(result.force_variances, force_var, rtol=1e-7)
    assert result.log_likelihood == pytest.approx(dense_ll, abs=1e-5)


def test_smoother_equals_dense_conditioning(model, path):
    """Means and force variances of the filter/smoother, and ``log p(d | model) =
    log p(d, 0) − log p(0)``, against the dense conditional Gaussian: means to 1e-7 of each
    state's scale and force variances to 1e-7 (measured up to 4e-8 and 3e-8: the dense
    observation covariance has a condition number of 7e10, from the broad start against the
    relations' micrometres), ``log p`` to 1e-5 (absolute: what the rule compares are
    differences of ``log p``, of order 1–100 between its λ)."""
    n_samples = 60
    data = _simulate(model, n_samples, np.random.default_rng(1))
    expected, force_var, dense_ll = _dense_posterior(model, data)
    result = shared_road.smooth(model, data)
    assert result.steady == n_samples - 1  # the record is shorter than the filter's settling
    assert np.all(np.abs(result.states - expected) <= 1e-7 * np.abs(expected).max(axis=0))
    np.testing.assert_allclose(result.force_variances, force_var, rtol=1e-7)
    assert result.log_likelihood == pytest.approx(dense_ll, abs=1e-5)
    assert shared_road.log_likelihood(model, data) == pytest.approx(dense_ll, abs=1e-5)


@pytest.fixture(scope="module", params=[2, 3])
def strided(vehicle, request):
    """The model with a node every 2 or 3 samples (0.44 and 0.66 m at 100 Hz and 22 m/s)."""
    base = latent.latent_force_model(vehicle, vehicle.default_sensors, FS, CORNER, CORNER)
    spacing = (request.param + 0.5) * SPEED / FS
    model = shared_road.shared_road_model(base, vehicle.axle_offsets, SPEED, LAM, SIGMA2,
                                          node_spacing=spacing)
    assert model.stride == request.param
    return model


def test_strided_smoother_equals_dense_conditioning(strided, path):
    """With the delay line's nodes ``stride`` samples apart (the line holds between them and
    the relations interpolate between nodes): the same checks as
    :func:`test_smoother_equals_dense_conditioning`, against the dense Gaussian of the model's
    own time-varying transitions and observation rows."""
    n_samples = 60
    data = _simulate(strided, n_samples, np.random.default_rng(1))
    _assert_dense(strided, data)


def test_strided_held_gain_and_paths_agree(strided, monkeypatch):
    """With nodes a stride apart the converged filter holds a gain of that period: on a record
    long enough for it to settle the held and the full recursion agree as in
    :func:`test_held_gain_matches_the_full_recursion` (forces and displacements to 1e-5 of
    their scale, force variances to 1e-5, ``log p`` to 0.5), and, with numba, the compiled
    kernels agree with the numpy path as in :func:`test_compiled_kernels_equal_the_numpy_path`
    (states 1e-7 of their scale, force variances 1e-7, ``log p`` 1e-6, draws 1e-6 of their
    spread)."""
    data = _simulate(strided, 1500, np.random.default_rng(3))
    rows = strided.base.displacement_rows
    monkeypatch.setenv("VBI_NUMBA", "0")
    held = shared_road.smooth(strided, data)
    draws = shared_road.posterior_draws(strided, data, 30, 11, rows)
    assert held.run.period == strided.stride and held.steady < 1000
    if importlib.util.find_spec("numba") is not None:
        monkeypatch.setenv("VBI_NUMBA", "1")
        compiled = shared_road.smooth(strided, data)
        assert compiled.steady == held.steady
        scale = np.abs(held.states).max(axis=0)
        assert np.all(np.abs(compiled.states - held.states) <= 1e-7 * scale)
        np.testing.assert_allclose(compiled.force_variances, held.force_variances, rtol=1e-7)
        assert compiled.log_likelihood == pytest.approx(held.log_likelihood, abs=1e-6)
        compiled_draws = shared_road.posterior_draws(strided, data, 30, 11, rows)
        assert np.all(np.abs(compiled_draws - draws) <= 1e-6 * draws.std(axis=0, ddof=1))
    monkeypatch.setenv("VBI_NUMBA", "0")
    _check_held_against_full(strided, data, held, monkeypatch)


def _check_held_against_full(model, data, held, monkeypatch):
    """The checks of :func:`test_held_gain_matches_the_full_recursion` of ``held`` against
    the recursion that never holds (its states returned)."""
    monkeypatch.setattr(shared_road, "STEADY_TOLERANCE", 0.0)
    monkeypatch.setattr(shared_road, "STEADY_LOG_DET", -1.0)
    full = shared_road.smooth(model, data)
    assert full.steady == data.shape[0] - 1
    for rows in (model.base.force_rows, model.base.displacement_rows):
        expected = full.states @ rows.T
        error = np.abs(held.states @ rows.T - expected).max(axis=0)
        assert np.all(error <= 1e-5 * np.abs(expected).max(axis=0))
    np.testing.assert_allclose(held.force_variances, full.force_variances, rtol=1e-5)
    assert abs(held.log_likelihood - full.log_likelihood) < 0.5
    return full.states


def test_posterior_draws_have_the_smoother_mean_and_covariance(model, path):
    """4000 draws of ``w_v`` against the dense posterior: sample means within 4 standard
    errors, sample variances within 12 % (the standard error of a variance from 4000 draws is
    2.2 %), at every sample of a 40-sample record."""
    _check_draws(model)


def test_strided_posterior_draws_have_the_smoother_mean_and_covariance(strided, path):
    """As :func:`test_posterior_draws_have_the_smoother_mean_and_covariance`, with nodes a
    stride apart."""
    _check_draws(strided)


def _check_draws(model):
    n_samples, n_draws = 40, 4000
    data = _simulate(model, n_samples, np.random.default_rng(2))
    cov, H, noise, made = _dense(model, n_samples)
    o = _observations(model, data, made)
    S = H @ cov @ H.T + np.diag(noise)
    gain = np.linalg.solve(S, H @ cov).T
    n = model.transition.shape[0]
    w = np.zeros((model.base.displacement_rows.shape[0], n))
    w[:, : model.n_x] = model.base.displacement_rows
    W = np.kron(np.eye(n_samples), w)
    mean = (W @ gain @ o).reshape(n_samples, -1)
    variance = np.diag(W @ (cov - gain @ H @ cov) @ W.T).reshape(n_samples, -1)
    draws = shared_road.posterior_draws(model, data, n_draws, 7, model.base.displacement_rows)
    assert draws.shape == (n_draws, n_samples, 2)
    std_error = np.sqrt(variance / n_draws)
    assert np.all(np.abs(draws.mean(axis=0) - mean) <= 4.0 * std_error)
    np.testing.assert_allclose(draws.var(axis=0, ddof=1), variance, rtol=0.12)


def test_held_gain_matches_the_full_recursion(model, path, monkeypatch):
    """On a record long enough for the filter to settle, holding its gain changes the forces
    and the displacements under the wheels by less than 1e-5 of their scale (measured 7e-7
    and 2e-7; the body pitch, which only the relation between the wheels sees, 1.3e-5 of its
    scale), the force variances by less than 1e-5 and ``log p`` by less than 0.5."""
    data = _simulate(model, 1500, np.random.default_rng(3))
    held = shared_road.smooth(model, data)
    assert held.steady < 1000
    full = _check_held_against_full(model, data, held, monkeypatch)
    scale = np.abs(full).max(axis=0)
    assert np.all(np.abs(held.states - full) <= 1e-4 * scale)


@needs_numba
def test_compiled_kernels_equal_the_numpy_path(model, monkeypatch):
    """The compiled filter, smoothers, force variances and draws against the numpy path on a
    record long enough for the gain to be held (1500 samples): the covariance recursion is
    the same but for rounding (``T P Tᵀ`` with its changed columns mirrored, the order of the
    sums), which the start's condition number amplifies: measured up to 2.5e-9 of the
    states' scale, 6e-9 on the force variances, 2.2e-7 on ``log p`` (of 2 620) and 2.6e-8 of
    the draws' spread; asserted at 1e-7, 1e-7, 1e-6 absolute and 1e-6."""
    data = _simulate(model, 1500, np.random.default_rng(5))
    rows = model.base.displacement_rows
    results = {}
    for setting in ("0", "1"):
        monkeypatch.setenv("VBI_NUMBA", setting)
        posterior = shared_road.smooth(model, data)
        draws = shared_road.posterior_draws(model, data, 30, 11, rows)
        results[setting] = posterior, draws
    (expected, expected_draws), (compiled, compiled_draws) = results["0"], results["1"]
    assert compiled.steady == expected.steady < 1000
    scale = np.abs(expected.states).max(axis=0)
    assert np.all(np.abs(compiled.states - expected.states) <= 1e-7 * scale)
    np.testing.assert_allclose(compiled.force_variances, expected.force_variances, rtol=1e-7)
    assert compiled.log_likelihood == pytest.approx(expected.log_likelihood, abs=1e-6)
    spread = expected_draws.std(axis=0, ddof=1)
    assert np.all(np.abs(compiled_draws - expected_draws) <= 1e-6 * spread)


@pytest.mark.parametrize(("fs", "spacing", "braking"), [
    (100.0, 0.0, 0.0), (100.0, 0.7, 0.0), (1000.0, 0.1, 0.0), (1000.0, 0.1, 1.0)])
def test_relations_read_the_front_road_at_the_rear_wheels_time(vehicle, fs, spacing, braking):
    """The delay line's nodes hold the leading wheel's road at known samples (a node's sample
    index stepped through the line's shifts and holds); each made relation's taps, applied to
    those samples, give the leading wheel's time at the rear wheel's place, ``j − δ_j``
    (the model's delays, checked against their closed form in
    :func:`test_delays_follow_the_axle_positions`), exactly (to rounding) for a linear road
    and, with nodes a stride apart (cubic taps), for a cubic one; a node a sample and nodes
    3 and 4 samples apart, at a constant speed and braking at 1 m/s²."""
    base = latent.latent_force_model(vehicle, vehicle.default_sensors, fs, CORNER, CORNER)
    n_samples = int(1.5 * fs)
    positions = (_braking_positions(vehicle, n_samples, fs, SPEED, braking)[0] if braking
                 else None)
    built = shared_road.shared_road_model(base, vehicle.axle_offsets, SPEED, LAM, SIGMA2,
                                          positions=positions,
                                          node_spacing=spacing)
    assert (built.stride > 1) == (spacing > 0.0) and built.varying == (braking > 0.0)
    columns, weights = built.relation_columns
    axle = built.following[0]
    node_sample = np.full(built.n_delay, np.nan)  # the sample whose w_1 each node holds
    start = built.starts[-1]
    linear, cubic = [], []
    for j in range(n_samples):
        if j >= start:
            row = j % columns.shape[0]
            taps = node_sample[columns[row, 0] - built.n_x:][: weights.shape[2]]
            road_time = j - built.delays[j % built.delays.shape[0], axle]
            linear.append(weights[row, 0] @ taps - road_time)
            cubic.append(weights[row, 0] @ (taps / fs) ** 3 - (road_time / fs) ** 3)
        if built.shifts(j):
            node_sample[1:] = node_sample[:-1].copy()
            node_sample[0] = j
    assert len(linear) > n_samples // 2 and np.all(np.isfinite(linear))
    assert np.max(np.abs(linear)) < 1e-6
    if built.stride > 1:
        assert np.max(np.abs(cubic)) < 1e-9


def test_held_information_is_the_sum_of_its_steps():
    """``Σ_{l < count} (Lᵀ)^l H L^l`` by doubling against the plain sum, for counts with every
    binary pattern up to 9 and a larger one (1e-12 relative)."""
    rng = np.random.default_rng(6)
    L = 0.3 * rng.standard_normal((7, 7))
    root = rng.standard_normal((7, 7))
    H = root @ root.T
    for count in (*range(1, 10), 37):
        expected, power = np.zeros((7, 7)), np.eye(7)
        for _ in range(count):
            expected += power.T @ H @ power
            power = power @ L
        got = shared_road._geometric_information(L, H, count)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())


def test_lost_positive_definiteness_is_a_solver_error(model, path):
    """An innovation covariance that is not positive definite (here: negative noise) stops
    either path at its first sample with a :class:`SolverError` naming it."""
    broken = dataclasses.replace(model, noise=-model.noise)
    with pytest.raises(SolverError, match="at sample 0"):
        shared_road.smooth(broken, np.zeros((20, model.base.observation.shape[0])))


def _braking_positions(vehicle, n_samples, fs, speed, deceleration):
    """Axle positions [m] of a uniformly decelerated vehicle, and the exact delays [samples]
    of each axle behind the front one (the time the front axle took to the axle's place)."""
    t = np.arange(n_samples) / fs
    front = speed * t - 0.5 * deceleration * t**2
    behind = vehicle.axle_offsets.max() - vehicle.axle_offsets
    positions = front[:, None] - behind[None, :]
    # front(t') = front(t) − s: t' = (v − √(v² − 2 a (front(t) − s))) / a
    reach = front[:, None] - behind[None, :]
    with np.errstate(invalid="ignore"):
        t_prime = (speed - np.sqrt(speed**2 - 2.0 * deceleration * reach)) / deceleration
    delays = (t[:, None] - t_prime) * fs
    delays[reach < 0.0] = np.nan
    return positions, delays


def test_delays_follow_the_axle_positions(vehicle, model):
    """At a varying speed the delays come from the axle positions, sample by sample: against
    the exact delays of a braking vehicle to 1e-3 of a sample (the front axle's travel is
    taken linear between samples: at 3 m/s² and 100 Hz it is 4e-5 m off), NaN while the rear
    axle is behind the front's first position, the same for a vehicle travelling in −x;
    positions of the constant speed give the constant model, and positions that stall are
    refused."""
    base = model.base
    positions, exact = _braking_positions(vehicle, 80, FS, SPEED, 3.0)
    braking = shared_road.shared_road_model(base, vehicle.axle_offsets, SPEED, LAM, SIGMA2,
                                            positions=positions)
    assert not braking.constant and braking.delays.shape == (80, 2)
    known = np.isfinite(exact[:, 1])
    np.testing.assert_array_equal(np.isfinite(braking.delays[:, 1]), known)
    np.testing.assert_allclose(braking.delays[known, 1], exact[known, 1], atol=1e-3)
    assert braking.starts[-1] == np.flatnonzero(np.arange(80) >= np.floor(
        np.where(known, exact[:, 1], np.inf)) + 1)[0]
    assert braking.n_delay == int(np.floor(np.nanmax(exact[braking.starts[-1]:, 1]))) + 1
    steady_positions = SPEED * np.arange(80)[:, None] / FS + (
        vehicle.axle_offsets - vehicle.axle_offsets.max())[None, :]
    steady = shared_road.shared_road_model(base, vehicle.axle_offsets, SPEED, LAM, SIGMA2,
                                           positions=steady_positions)
    assert steady.constant
    np.testing.assert_array_equal(steady.transition, model.transition)
    np.testing.assert_array_equal(steady.observation_at(30), model.observation_at(30))
    westward = shared_road.shared_road_model(base, vehicle.axle_offsets, SPEED, LAM, SIGMA2,
                                             positions=100.0 - positions)  # travelling in −x
    np.testing.assert_allclose(westward.delays, braking.delays, atol=1e-9)
    stalled = positions.copy()
    stalled[40:] = stalled[40]
    with pytest.raises(ParameterError, match="advance at every sample"):
        shared_road.shared_road_model(base, vehicle.axle_offsets, SPEED, LAM, SIGMA2,
                                      positions=stalled)
    with pytest.raises(ParameterError, match="samples"):
        shared_road.smooth(braking, np.zeros((60, base.observation.shape[0])))


def test_smoother_equals_dense_conditioning_at_a_varying_speed(vehicle, model, path):
    """As :func:`test_smoother_equals_dense_conditioning` with the delays of a braking vehicle
    (3 m/s²: from 21.6 to 23.3 samples over the record), the relation's rows changing at
    every sample: means to 1e-7 of each state's scale, force variances to 1e-7, ``log p`` to
    1e-5."""
    n_samples = 60
    positions, _ = _braking_positions(vehicle, n_samples, FS, SPEED, 3.0)
    braking = shared_road.shared_road_model(model.base, vehicle.axle_offsets, SPEED, LAM,
                                            SIGMA2, positions=positions)
    data = _simulate(braking, n_samples, np.random.default_rng(8))
    _assert_dense(braking, data)


def test_braking_vehicle_runs_its_wheels_on_one_road():
    """A half-car braking at 2 m/s² from 22 m/s over 40 m of class C road (1 kHz, SNR 20):
    with the delays of its axle positions the rear wheel's identified contact displacement is
    the front's at the same road position to within the bridge term's standard deviation
    (measured 0.08 mm rms; no bridge), and the forces are closer to the truth than the
    independent Matérn prior's (measured 4.43 % against 5.20 % mean RMSE, the channels
    weighted; before the weighting 4.64 %, and on three seeds all six axles' RMSE lower; with
    the record's one speed's delays, as before session 13, the front axle's RMSE was 13–29 %
    on such records, docs/uncertainty.md)."""
    from vbi.metrics import force_rmse_percent

    scenario = vbi.Scenario.from_names("halfcar", None, road_class="C", seed=0,
                                       approach_length=40.0, acceleration=-2.0)
    response = vbi.simulate(scenario)
    m = response.measure(snr_db=20.0, seed=10)
    shared = vbi.identify(m, scenario.vehicle, lam="matern-shared-ml")
    independent = vbi.identify(m, scenario.vehicle, lam="matern-ml")
    x = m.axle_positions
    front = np.interp(x[:, 1], x[:, 0], shared.contact_displacement[:, 0], left=np.nan)
    gap = shared.contact_displacement[:, 1] - front
    assert np.sqrt(np.nanmean(gap**2)) < shared_road.DISCREPANCY_STD
    truth = response.tyre_force
    assert (np.mean(force_rmse_percent(shared.forces, truth))
            < np.mean(force_rmse_percent(independent.forces, truth)))


def test_channel_noise_comes_from_second_differences(default_crossing):
    """Each channel's noise from its second differences: on white noise of two levels over a
    smooth signal (5 Hz at 1 kHz) within 3 % of the true standard deviations (the standard
    error from 5 000 samples is 1–2 %); on the default crossing's record the weights' ratio is
    the true noise's within 2 %, and the shared road reports each channel's noise; a channel
    without noise is refused."""
    rng = np.random.default_rng(9)
    t = np.arange(5000) / 1000.0
    noise = np.array([0.02, 0.2])
    data = np.sin(2 * np.pi * 5 * t)[:, None] * [1.0, 3.0] + noise * rng.standard_normal((5000, 2))
    np.testing.assert_allclose(shared_road.channel_noise_std(data), noise, rtol=0.03)
    scenario, response = default_crossing
    m = response.measure(snr_db=20.0, seed=1)
    std = shared_road.channel_noise_std(m.signals)
    assert std[1] / std[0] == pytest.approx(m.noise_std[1] / m.noise_std[0], rel=0.02)
    n = 1500
    short = vbi.Measurement(m.signals[:n], m.fs, m.speed, m.sensors, m.axle_positions[:n])
    result = vbi.identify(short, scenario.vehicle, lam=3e-9, method="matern-shared")
    reported = result.info["channel_noise_std"]
    assert reported[1] / reported[0] == pytest.approx(m.noise_std[1] / m.noise_std[0], rel=0.05)
    with pytest.raises(ParameterError, match="carry noise"):
        shared_road.channel_noise_std(np.ones((10, 2)))


def test_relations_tie_the_wheels_to_one_road(vehicle):
    """The smoothed rear-wheel displacement is the front's one spacing earlier, up to the bridge
    term (standard deviation DISCREPANCY_STD): on a record of the unconditioned model, whose
    wheels run on two roads, the shared-road posterior's difference is within 3 of those
    standard deviations, and a third of the independent prior's or less."""
    base = latent.latent_force_model(vehicle, vehicle.default_sensors, FS, CORNER, CORNER)
    model = shared_road.shared_road_model(base, vehicle.axle_offsets, SPEED, LAM, SIGMA2)
    data = _simulate(model, 200, np.random.default_rng(4))
    j = np.arange(int(model.starts[-1]), 200)

    def difference(states):
        w = states @ base.displacement_rows.T
        return w[j, 1] - np.interp(j - model.delays[0, 1], np.arange(200), w[:, 0])

    shared = difference(shared_road.smooth(model, data).states)
    independent = difference(road._smooth(base, data, LAM, SIGMA2).states)
    assert np.std(shared) < 3.0 * shared_road.DISCREPANCY_STD
    assert np.std(shared) < np.std(independent) / 3.0


def test_bad_input_is_refused(vehicle, model):
    base = model.base
    with pytest.raises(ParameterError, match="at least two axles"):
        shared_road.shared_road_model(base, np.array([0.0]), SPEED, LAM, SIGMA2)
    with pytest.raises(ParameterError, match="speed"):
        shared_road.shared_road_model(base, vehicle.axle_offsets, -1.0, LAM, SIGMA2)
    with pytest.raises(ParameterError, match="one sample behind"):
        shared_road.shared_road_model(base, np.array([0.01, 0.0]), SPEED, LAM, SIGMA2)
    damped = dataclasses.replace(base, displacement_rows=None)
    with pytest.raises(ParameterError, match="with_deflection_states"):
        shared_road.shared_road_model(damped, vehicle.axle_offsets, SPEED, LAM, SIGMA2)
    with pytest.raises(ParameterError, match="data"):
        shared_road.smooth(model, np.zeros((10, 3)))
    for spacing, error in ((-0.1, ParameterError), (math.inf, ParameterError),
                           (math.nan, ParameterError), ("0.1", TypeError)):
        with pytest.raises(error, match="node_spacing"):
            shared_road.shared_road_model(base, vehicle.axle_offsets, SPEED, LAM, SIGMA2,
                                          node_spacing=spacing)


def test_identify_with_the_rule_takes_its_most_likely_lambda(default_crossing, monkeypatch):
    """``vbi.identify(..., lam="matern-shared-ml")`` on 1500 samples of the default crossing:
    the λ returned is the most likely of those the rule evaluated (factors 2^{−u} of the
    Matérn rule's λ on the search's lattice), and the method returns forces, bands and draws
    of the documented shapes."""
    scenario, response = default_crossing
    m = response.measure(snr_db=20.0, seed=1)
    n = 1500
    measurement = vbi.Measurement(m.signals[:n], m.fs, m.speed, m.sensors, m.axle_positions[:n])
    lam_of, values = {}, {}  # λ of each model built; log p of each model evaluated, by λ
    model_at, evaluations = shared_road._model_at, shared_road._evaluations

    def model_spy(problem, lam):
        model = model_at(problem, lam)
        lam_of[id(model)] = lam
        return model

    def value_spy(models, data):
        found = evaluations(models, data)
        for model, evaluation in zip(models, found, strict=True):
            values.setdefault(lam_of[id(model)], evaluation.log_likelihood)
        return found

    starts, choose_matern = [], latent.choose_matern

    def start_spy(problem, grid):
        choice = choose_matern(problem, grid)
        starts.append(choice.lam)
        return choice

    monkeypatch.setattr(shared_road, "_model_at", model_spy)
    monkeypatch.setattr(shared_road, "_evaluations", value_spy)
    monkeypatch.setattr(latent, "choose_matern", start_spy)
    result = vbi.identify(measurement, scenario.vehicle, lam="matern-shared-ml", draws=20)
    searched = list(values)
    assert len(values) >= 3
    assert result.lam == max(values, key=values.get)
    assert result.method == "matern-shared"
    assert result.forces.shape == (n, 2) and result.force_std.shape == (n, 2)
    assert np.all(result.force_std[1:] > 0.0)
    assert result.info["contact_displacement_draws"].shape == (20, n, 2)
    lam_0 = starts[0]  # the Matérn rule's λ on the weighted channels
    for lam in searched:
        u = -math.log2(lam / lam_0)
        assert shared_road.SEARCH_RANGE[0] <= u <= shared_road.SEARCH_RANGE[1]
        assert u == pytest.approx(round(u / shared_road.SEARCH_STEP) * shared_road.SEARCH_STEP)


LAB_SPEED = 1.63  # m/s: the laboratory study's fastest run, the rear axle 24.5 samples behind
LAB_LAM = 1e-2  # (m/s²)²/N²: the laboratory vehicles' forces are tens of newtons


@pytest.fixture(scope="module")
def lab():
    """The laboratory vehicle V1: rigid wheels, its suspensions the damped contact elements."""
    vehicle = vbi.load_vehicle("lab-v1")
    assert np.all(vehicle.contact_damping > 0.0)
    return vehicle


def test_deflection_states_step_as_the_contact_law(lab):
    """A path of the model with deflection states, its noise drawn from its own process
    covariance: its ``e`` is the deflection that
    :func:`vbi.identification.contact.contact_deflection` gives the path's forces (F linear
    between samples, from the quasi-static start), its w_v rows ``Lᵀy − e``, and its other
    states a path of the base model, to rounding; a vehicle without damping keeps its model."""
    from vbi.identification.contact import contact_deflection

    base = latent.latent_force_model(lab, lab.default_sensors, FS, CORNER, CORNER)
    model = shared_road.with_deflection_states(base, lab)
    n_x, n_e = base.n_state, 2
    assert base.displacement_rows is None
    assert model.n_state == n_x + n_e and model.displacement_rows is not None
    rng = np.random.default_rng(4)
    root = road.covariance_square_root(model.process)
    x = np.zeros((200, n_x + n_e))
    x[0, :n_x] = rng.standard_normal(n_x)
    x[0, n_x:] = (base.force_rows @ x[0, :n_x]) / lab.contact_stiffness  # quasi-static
    plain = x[:, :n_x].copy()
    for j in range(199):
        eta = root @ rng.standard_normal(n_x + n_e)
        x[j + 1] = model.transition @ x[j] + eta
        plain[j + 1] = base.transition @ plain[j] + eta[:n_x]
    np.testing.assert_allclose(x[:, :n_x], plain, rtol=0, atol=1e-12 * np.abs(plain).max())
    expected = contact_deflection(lab, plain @ base.force_rows.T, FS)
    np.testing.assert_allclose(x[:, n_x:], expected, rtol=0,
                               atol=1e-10 * np.abs(expected).max())
    w = plain[:, : base.n_dof] @ lab.contact_matrix - expected
    np.testing.assert_allclose(x @ model.displacement_rows.T, w, rtol=0,
                               atol=1e-10 * np.abs(w).max())
    np.testing.assert_allclose(model.force_rows @ model.rigid_basis, 0.0, atol=1e-12)
    halfcar = vbi.load_vehicle("halfcar")
    half = latent.latent_force_model(halfcar, halfcar.default_sensors, FS, CORNER, CORNER)
    assert shared_road.with_deflection_states(half, halfcar) is half
    assert shared_road.with_deflection_states(model, lab) is model  # added once
    with pytest.raises(ParameterError, match="is not of vehicle 'lab-v1'"):
        shared_road.with_deflection_states(half, lab)


@pytest.fixture(scope="module")
def half_damped(tmp_path_factory):
    """The half-car with a damped rear tyre (5 kN s/m) and an undamped front one: the
    leading wheel's w_v from its force, the following one's from its deflection state."""
    from vbi.parameters import _shipped_folder

    text = (_shipped_folder() / "halfcar.toml").read_text()
    marker = 'tyre_damping = { value = 0.0, unit = "N s/m"'
    head, tail = text.rsplit(marker, 1)
    path = tmp_path_factory.mktemp("vehicle") / "halfcar-damped-rear.toml"
    path.write_text(head + 'tyre_damping = { value = 5.0e3, unit = "N s/m"' + tail)
    vehicle = vbi.load_vehicle(str(path))
    assert vehicle.contact_damping.tolist() == [0.0, 5.0e3]
    return vehicle


@pytest.mark.parametrize("case", ["lab-v1", "half-damped"])
def test_smoother_with_damped_contact_equals_dense_conditioning(lab, half_damped, case, path):
    """The shared road with deflection states (the relation on ``Lᵀy − e``): on the
    laboratory vehicle V1 (both contact elements damped; 60 samples at 100 Hz and 1.63 m/s)
    and on the half-car with its rear tyre damped (22 m/s), means, force variances and
    ``log p`` against the dense conditioning, with the tolerances of
    :func:`test_smoother_equals_dense_conditioning`."""
    vehicle, speed, lam = ((lab, LAB_SPEED, LAB_LAM) if case == "lab-v1"
                           else (half_damped, SPEED, LAM))
    base = latent.latent_force_model(vehicle, vehicle.default_sensors, FS, CORNER, CORNER)
    model = shared_road.shared_road_model(shared_road.with_deflection_states(base, vehicle),
                                          vehicle.axle_offsets, speed, lam, SIGMA2)
    data = _simulate(model, 60, np.random.default_rng(8))
    _assert_dense(model, data)


def test_shared_road_on_a_laboratory_run(lab):
    """Through :func:`vbi.identify` on a simulated V1 run (damped contact elements): the rule
    and method run, their draws are centred on the identified profile (5 σ of a 200-draw
    mean), and the rear wheel's profile meets the front's where both ran, within the bridge
    term's standard deviation."""
    from vbi.study.cases import LabCase, crossing_of

    crossing = crossing_of(LabCase(vehicle="lab-v1", speed=LAB_SPEED))
    measurement = crossing.run().measurement
    result = vbi.identify(measurement, lab, lam="matern-shared-ml", draws=200)
    assert result.method == "matern-shared"
    draws = result.info["contact_displacement_draws"]
    std = result.contact_displacement_std
    used = std > 1e-6 * std.max()
    error = (draws.mean(axis=0) - result.contact_displacement)[used] / std[used]
    assert np.abs(error).max() < 5.0 / math.sqrt(200)
    x, w = measurement.axle_positions, result.contact_displacement
    behind = x[:, 1] >= x[0, 0]
    gap = w[behind, 1] - np.interp(x[behind, 1], x[:, 0], w[:, 0])
    assert np.sqrt(np.mean((gap - gap.mean())**2)) < 2.0 * shared_road.DISCREPANCY_STD


def test_numpy_filters_in_one_batch_equal_each_alone(vehicle, monkeypatch):
    """On the numpy path the rule's models run their filters as one batch
    (``_batched_evaluations``): each model's gains, maps, log det and ``log p`` are those of
    its filter alone, to rounding (1e-12 relative; ``log p``, a sum over the record, 1e-7
    absolute: measured 9e-9), though the three stop at different samples."""
    monkeypatch.setenv("VBI_NUMBA", "0")
    base = latent.latent_force_model(vehicle, vehicle.default_sensors, FS, CORNER, CORNER)
    models = [shared_road.shared_road_model(base, vehicle.axle_offsets, SPEED, lam, SIGMA2)
              for lam in (LAM, LAM / 2.0, LAM / 4.0)]
    data = _simulate(models[0], 400, np.random.default_rng(12))
    batched = shared_road._batched_evaluations(models, data)
    alone = ([shared_road._filtered(model, data) for model in models]
             + [shared_road.relations_log_likelihood(model, data.shape[0]) for model in models])
    steady = [run.steady for run, _, _ in alone[:3]]
    assert len(set(steady)) > 1  # the batch outlives some of its filters
    for (run, innovations, value), (expected, expected_innovations, expected_value) in zip(
            batched[:3], alone[:3], strict=True):
        assert run.steady == expected.steady
        for name in ("gains", "filtered", "innovation_inverse", "maps", "log_det"):
            got, want = getattr(run, name), getattr(expected, name)
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
        np.testing.assert_allclose(innovations, expected_innovations, rtol=0,
                                   atol=1e-12 * np.abs(expected_innovations).max())
        assert value == pytest.approx(expected_value, abs=1e-7)
    for value, expected in zip(batched[3:], alone[3:], strict=True):
        assert value == pytest.approx(expected, abs=1e-7)
