"""Tests of the road-driven prior (vbi.identification.road) against dense Gaussian algebra.

Reference: the joint Gaussian of the stacked states and data of the model itself, built
directly from ``x_j = Σ_{i<j} Φ^{j−1−i} η_i`` and conditioned by a dense solve (no filter).
"""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

import vbi
from vbi.errors import ParameterError
from vbi.identification import road
from vbi.profiles import ISO8608_REFERENCE_FREQUENCY

needs_numba = pytest.mark.skipif(importlib.util.find_spec("numba") is None,
                                 reason="numba is not installed (the 'fast' extra)")

FS = 200.0
SPEED = 20.0
LAM = 1e-9  # (m/s²)²/N²: a road of class ~B at this rate and noise
SIGMA2 = 1e-3  # (m/s²)²


@pytest.fixture(scope="module")
def model():
    vehicle = vbi.load_vehicle("halfcar")
    return road.road_model(vehicle, vehicle.default_sensors, FS, SPEED)


def _simulate(model, n_samples, n_records, rng):
    """States and data drawn from the model: x_1 = 0, η ~ N(0, q v Q_h), e ~ N(0, σ² I)."""
    scale = float(road._scale(model, np.array([LAM]))[0]) * SIGMA2  # q v [m²/s]
    factor = road.covariance_square_root(model.process * scale)
    x = np.zeros((n_samples, n_records, model.n_state))
    x[0] = rng.standard_normal((n_records, model.n_state)) @ road.covariance_square_root(
        _start_covariance(model)).T
    for j in range(n_samples - 1):
        x[j + 1] = x[j] @ model.transition.T + rng.standard_normal(
            (n_records, model.n_state)) @ factor.T
    d = x @ model.observation.T + math.sqrt(SIGMA2) * rng.standard_normal(
        (n_samples, n_records, model.observation.shape[0]))
    return x, d


def _start_covariance(model):
    """Cov(x_1) = V σ² P_∞ Vᵀ (z_1 ~ N(0, σ² P_∞), u_1 = 0: the module's prior)."""
    V = model.observable_basis
    return SIGMA2 * V @ road.stationary_covariance(model, LAM) @ V.T


def _dense(model, n_samples):
    """Covariance of the stacked states (N n) and of the stacked data, σ² included."""
    n = model.n_state
    q = model.process * float(road._scale(model, np.array([LAM]))[0]) * SIGMA2
    start = _start_covariance(model)
    powers = [np.eye(n)]
    for _ in range(n_samples):
        powers.append(model.transition @ powers[-1])
    cov = np.zeros((n_samples * n, n_samples * n))
    for j in range(n_samples):
        for k in range(n_samples):
            block = powers[j] @ start @ powers[k].T
            for i in range(min(j, k)):  # η_i enters x_j with Φ^{j−1−i}
                block += powers[j - 1 - i] @ q @ powers[k - 1 - i].T
            cov[j * n:(j + 1) * n, k * n:(k + 1) * n] = block
    C = np.kron(np.eye(n_samples), model.observation)
    data_cov = C @ cov @ C.T + SIGMA2 * np.eye(C.shape[0])
    return cov, C, data_cov


def test_discretisation_is_the_exact_sde_solution(model):
    """Φ and Q_h against a fine Euler–Maruyama moment recursion (independent of Van Loan):
    P(t+δ) = (I + Aδ) P (I + Aδ)ᵀ + B Bᵀ δ over h in 4000 substeps; error O(δ)."""
    A = scipy_log(model.transition) * FS
    n = model.n_state
    B = np.zeros((n, 2))
    B[-2:] = np.eye(2)
    steps = 4000
    delta = 1.0 / FS / steps
    P = np.zeros((n, n))
    step = np.eye(n) + A * delta
    for _ in range(steps):
        P = step @ P @ step.T + B @ B.T * delta
    # relative O(δ ‖A‖) = 1/4000 · (‖A‖ h ≈ 0.7): 2e-4, asserted at 1e-3
    np.testing.assert_allclose(P, model.process, rtol=1e-3, atol=1e-3 * np.abs(P).max())


def scipy_log(matrix):
    import scipy.linalg
    return np.real(scipy.linalg.logm(matrix))


def test_smoother_equals_dense_conditioning(model):
    """Mean of every state, covariance of z and of the forces, and the log likelihood, against
    the dense conditional Gaussian on a 40-sample record, to 1e-8 (rounding of both)."""
    n_samples = 40
    rng = np.random.default_rng(3)
    _, d = _simulate(model, n_samples, 1, rng)
    d = d[:, 0]
    cov, C, data_cov = _dense(model, n_samples)
    gain = np.linalg.solve(data_cov, C @ cov).T  # Σ_xd Σ_dd⁻¹
    mean = (gain @ d.ravel()).reshape(n_samples, model.n_state)
    posterior = cov - gain @ C @ cov
    posterior = posterior.reshape(n_samples, model.n_state, n_samples, model.n_state)
    blocks = posterior[np.arange(n_samples), :, np.arange(n_samples), :]  # (N, n, n)

    result = road.smooth(model, d, LAM, noise_variance=SIGMA2)
    scale = np.abs(mean).max()
    np.testing.assert_allclose(result.states, mean, rtol=0, atol=1e-8 * scale)
    V = model.observable_basis
    z_cov = V.T @ blocks @ V
    np.testing.assert_allclose(result.observable_covariance, z_cov, rtol=0,
                               atol=1e-8 * np.abs(z_cov).max())
    force_maps = model.force_rows @ V
    np.testing.assert_allclose(model.force_rows @ model.rigid_basis, 0.0,
                               atol=1e-9 * np.abs(model.force_rows).max())
    sign, log_det = np.linalg.slogdet(data_cov)
    dense_ll = -0.5 * (d.size * math.log(2 * math.pi) + log_det
                       + d.ravel() @ np.linalg.solve(data_cov, d.ravel()))
    assert sign > 0
    assert result.log_likelihood == pytest.approx(dense_ll, rel=1e-8)
    assert force_maps.shape[1] == V.shape[1]


def test_posterior_draws_have_the_smoother_mean_and_covariance(model):
    """Simulation smoother (D&K 2002) against the dense posterior: with 4000 draws the sample
    mean's error is ≈ σ/√4000 ≈ 0.016 σ and a sample variance's ≈ √(2/4000) ≈ 2.2 %;
    asserted at 5 σ-of-the-estimate (mean: 0.08 σ; variance: 12 %; covariances: 0.08)."""
    n_samples = 30
    rng = np.random.default_rng(5)
    _, d = _simulate(model, n_samples, 1, rng)
    d = d[:, 0]
    cov, C, data_cov = _dense(model, n_samples)
    gain = np.linalg.solve(data_cov, C @ cov).T
    mean = (gain @ d.ravel()).reshape(n_samples, model.n_state)
    posterior = cov - gain @ C @ cov
    draws = road.posterior_draws(model, d, LAM, SIGMA2, 4000, seed=11)
    assert draws.shape == (4000, n_samples, model.n_state)
    flat = draws.reshape(4000, -1)
    std = np.sqrt(np.maximum(np.diag(posterior), 0.0))
    used = std > 1e-6 * std.max()  # u_1 = 0 is known exactly
    error = (flat.mean(axis=0) - mean.ravel())[used] / std[used]
    assert np.abs(error).max() < 0.08
    sample_cov = np.cov(flat[:, used].T)
    np.testing.assert_allclose(np.diag(sample_cov), np.diag(posterior)[used], rtol=0.12)
    corr = sample_cov / np.outer(std[used], std[used])
    true_corr = posterior[np.ix_(used, used)] / np.outer(std[used], std[used])
    assert np.abs(corr - true_corr).max() < 0.08


def test_bands_calibrated_on_data_from_the_prior(model):
    """Force and w bands (±1.96 σ) cover 95 ± 2 % of records drawn from the prior itself.

    400 records of 300 samples, scored at 3 well-separated samples and both wheels (2400
    near-independent checks per quantity: binomial std 0.45 %; ±2 % is > 4 std)."""
    rng = np.random.default_rng(7)
    n_samples, n_records = 300, 400
    x, d = _simulate(model, n_samples, n_records, rng)
    gains = road._gains(model, np.array([LAM]), n_samples)
    a, v = road._filter(gains, model, d)
    states = road._smoothed(gains, model, a, v)[:, 0]  # (N, records, n)
    posterior = road.smooth(model, d[:, 0], LAM, noise_variance=SIGMA2)
    force_maps = model.force_rows @ model.observable_basis
    force_std = np.sqrt(np.einsum("ai,jik,ak->ja", force_maps,
                                  posterior.observable_covariance, force_maps))
    at = [100, 200, 299]
    force_error = (states[at] - x[at]) @ model.force_rows.T  # (3, records, 2)
    inside = np.abs(force_error) <= 1.96 * force_std[at][:, None, :]
    assert 0.93 <= inside.mean() <= 0.97
    # w: the posterior std from draws of one record (the covariance does not depend on d)
    draws = road.posterior_draws(model, d[:, 0], LAM, SIGMA2, 400, seed=2)
    w_std = np.std(draws @ model.displacement_rows.T, axis=0, ddof=1)
    w_error = (states[at] - x[at]) @ model.displacement_rows.T
    inside_w = np.abs(w_error) <= 1.96 * w_std[at][:, None, :]
    assert 0.93 <= inside_w.mean() <= 0.97


def test_ml_recovers_the_roughness(model):
    """G_d(n0) estimated from data of the prior itself: the interval holds the truth and the
    estimate is within it; the class is the one of the true value."""
    rng = np.random.default_rng(13)
    _, d = _simulate(model, 2000, 1, rng)
    grid = LAM * np.logspace(-2, 2, 17)
    scores, sigma2 = road.log_likelihood(model, d[:, 0], grid)
    best = grid[np.argmax(scores)]
    rough = road.roughness(model, d[:, 0], best)
    true_g = float(model.roughness(LAM, SIGMA2))
    low, high = rough.interval
    assert low < true_g < high
    assert low < rough.estimate < high
    assert sigma2[np.argmax(scores)] == pytest.approx(SIGMA2, rel=0.1)  # 2000×2 data: ±2 %
    assert abs(sum(rough.class_probability.values()) - 1.0) < 1e-9


def test_roughness_conversion_is_the_iso_structure_function(model):
    """G_d(n0) = q / (2π² n0²) with q v = σ² / (λ k_ref² h)."""
    q_v = SIGMA2 / (LAM * model.reference_stiffness**2 * model.time_step)
    expected = q_v / SPEED / (2 * math.pi**2 * ISO8608_REFERENCE_FREQUENCY**2)
    assert float(model.roughness(LAM, SIGMA2)) == pytest.approx(expected, rel=1e-12)
    assert model.lam_of(expected, SIGMA2) == pytest.approx(LAM, rel=1e-12)


def test_bad_input():
    vehicle = vbi.load_vehicle("lab-v1")
    assert np.any(vehicle.contact_damping != 0.0)  # rigid wheels: damped contact
    with pytest.raises(ParameterError, match="undamped"):
        road.road_model(vehicle, vehicle.default_sensors, FS, SPEED)
    halfcar = vbi.load_vehicle("halfcar")
    with pytest.raises(ParameterError, match="speed"):
        road.road_model(halfcar, halfcar.default_sensors, FS, -1.0)


def _filter_log_likelihood(model, data, lam):
    """The prediction-error decomposition from the predicted means of the filter itself
    (``road._filter``, states stored): the formulation that :func:`road.log_likelihoods`
    replaces by innovations only."""
    gains = road._gains(model, lam, data.shape[0])
    _, v = road._filter(gains, model, data[:, None])
    quadratic = np.einsum("jlm,lmn,jln->l", v[:, :, 0], gains.innovation_inverse[0], v[:, :, 0])
    n = data.size
    sigma2 = quadratic / n
    return -0.5 * (n * np.log(2.0 * np.pi * sigma2) + data.shape[0] * gains.log_det[0]
                   + quadratic / sigma2), sigma2


def _record(model, n_samples, seed):
    return _simulate(model, n_samples, 1, np.random.default_rng(seed))[1][:, 0]


def test_batched_likelihood_equals_each_model_by_its_own_filter(model):
    """Two models (two speeds) × a λ grid in one call against each model's filter-state
    formulation: the same recursions, associated differently (modal in both), so rounding
    only: 1e-12 relative. And at the true λ with σ² given, against the dense Gaussian
    log-density of the data (40 samples, 1e-8 as the smoother's test)."""
    vehicle = vbi.load_vehicle("halfcar")
    models = [model, road.road_model(vehicle, vehicle.default_sensors, FS, 1.5 * SPEED)]
    d = _record(model, 400, 6)
    grid = LAM * np.logspace(-2.0, 2.0, 9)
    values, sigma2 = road.log_likelihoods(models, d, grid)
    assert values.shape == sigma2.shape == (2, grid.size)
    for index, each in enumerate(models):
        expected, expected_sigma2 = _filter_log_likelihood(each, d, grid)
        np.testing.assert_allclose(values[index], expected, rtol=1e-12)
        np.testing.assert_allclose(sigma2[index], expected_sigma2, rtol=1e-12)
    short = d[:40]
    _, _, data_cov = _dense(model, 40)
    sign, log_det = np.linalg.slogdet(data_cov)
    dense_ll = -0.5 * (short.size * math.log(2 * math.pi) + log_det
                       + short.ravel() @ np.linalg.solve(data_cov, short.ravel()))
    value, _ = road.log_likelihood(model, short, np.array([LAM]), noise_variance=SIGMA2)
    assert sign > 0
    assert value[0] == pytest.approx(dense_ll, rel=1e-8)


@needs_numba
def test_compiled_likelihood_equals_the_numpy_path(model, monkeypatch):
    """The compiled innovation recursion (direct stepping) against the numpy path (modal):
    rounding of both over 400 steps of a stable filter, asserted at 1e-10 relative."""
    d = _record(model, 400, 7)
    grid = LAM * np.logspace(-2.0, 2.0, 9)
    monkeypatch.setenv("VBI_NUMBA", "0")
    expected = road.log_likelihood(model, d, grid)
    monkeypatch.setenv("VBI_NUMBA", "1")
    compiled = road.log_likelihood(model, d, grid)
    for got, want in zip(compiled, expected, strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-10)


def test_draws_of_rows_are_the_rows_of_the_draws(model):
    """``posterior_draws(rows=R)`` carries only ``R x`` through the smoother; with the same
    seed it equals ``R`` applied to the full draws (the same random numbers; only the
    association of the products differs: 1e-10 of the largest value, 60 samples)."""
    d = _record(model, 60, 8)
    rows = np.vstack([model.force_rows, model.displacement_rows])
    full = road.posterior_draws(model, d, LAM, SIGMA2, 50, seed=4)
    part = road.posterior_draws(model, d, LAM, SIGMA2, 50, seed=4, rows=rows)
    expected = full @ rows.T
    assert part.shape == expected.shape
    np.testing.assert_allclose(part, expected, rtol=0, atol=1e-10 * np.abs(expected).max())
    with pytest.raises(ParameterError, match="rows"):
        road.posterior_draws(model, d, LAM, SIGMA2, 5, seed=4, rows=np.ones((2, 3)))


@needs_numba
def test_compiled_draws_equal_the_numpy_path(model, monkeypatch):
    """The compiled simulation smoother against the numpy path, same seed, rows and full
    states: both step the same recursions directly, with sums in the same order, so rounding
    only; asserted at 1e-10 of the largest value (120 samples, 40 draws)."""
    d = _record(model, 120, 9)
    rows = np.vstack([model.force_rows, model.displacement_rows])
    for chosen in (rows, None):
        monkeypatch.setenv("VBI_NUMBA", "0")
        expected = road.posterior_draws(model, d, LAM, SIGMA2, 40, seed=3, rows=chosen)
        monkeypatch.setenv("VBI_NUMBA", "1")
        compiled = road.posterior_draws(model, d, LAM, SIGMA2, 40, seed=3, rows=chosen)
        np.testing.assert_allclose(compiled, expected, rtol=0,
                                   atol=1e-10 * np.abs(expected).max())
