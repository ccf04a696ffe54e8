"""Tests of the latent-force prior (vbi.identification.latent) against dense Gaussian algebra.

Reference: the joint Gaussian of the stacked states and data of the model itself, built
directly from ``x_j = Φ^{j−1} x_1 + Σ_{i<j} Φ^{j−1−i} η_i`` and conditioned by a dense solve (no
filter), as in test_road_prior.py; and data simulated from the prior by direct stepping.
"""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest
import scipy.linalg

import vbi
from vbi.errors import ParameterError
from vbi.identification import latent, road

needs_numba = pytest.mark.skipif(importlib.util.find_spec("numba") is None,
                                 reason="numba is not installed (the 'fast' extra)")

FS = 200.0
CORNER = 15.0  # Hz: the roll-off inside the record's band (Nyquist 100 Hz)
LAM = 1e-6  # (m/s²)²/N²
SIGMA2 = 1e-3  # (m/s²)²


@pytest.fixture(scope="module")
def vehicle():
    return vbi.load_vehicle("halfcar")


ZERO = 3.0 * CORNER  # Hz: the "matern-tail" zero, its f⁻² tail inside the record's band


@pytest.fixture(scope="module", params=["latent", "matern", "matern-tail"])
def model(vehicle, request):
    """Each family at the corner CORNER: f_L = 0 (random walk rolled off), f_L = f_c, or
    f_L = f_c with the zero f_z = ZERO (the force g + ġ/ω_z, a combination of two states)."""
    if request.param == "matern-tail":
        return latent.latent_force_model(vehicle, vehicle.default_sensors, FS, CORNER, CORNER,
                                         ZERO)
    low = latent.FAMILIES[request.param](CORNER)
    return latent.latent_force_model(vehicle, vehicle.default_sensors, FS, CORNER, low)


def _start_covariance(model, lam=LAM):
    """Cov(x_1) = V σ² P_∞ Vᵀ (z_1 ~ N(0, σ² P_∞), u_1 = 0: the module's prior)."""
    V = model.observable_basis
    return SIGMA2 * V @ road.stationary_covariance(model, lam) @ V.T


def _simulate(model, n_samples, n_records, rng, lam=LAM):
    """States and data drawn from the model by direct stepping: η ~ N(0, q Q_h)."""
    q = float(model.process_scale(lam)) * SIGMA2  # q [N²/s³]
    factor = road.covariance_square_root(model.process * q)
    x = np.zeros((n_samples, n_records, model.n_state))
    x[0] = rng.standard_normal((n_records, model.n_state)) @ road.covariance_square_root(
        _start_covariance(model, lam)).T
    for j in range(n_samples - 1):
        x[j + 1] = x[j] @ model.transition.T + rng.standard_normal(
            (n_records, model.n_state)) @ factor.T
    d = x @ model.observation.T + math.sqrt(SIGMA2) * rng.standard_normal(
        (n_samples, n_records, model.observation.shape[0]))
    return x, d


def _dense(model, n_samples):
    """Covariance of the stacked states (N n) and of the stacked data, σ² included."""
    n = model.n_state
    q = model.process * float(model.process_scale(LAM)) * SIGMA2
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
    P(t+δ) = (I + Aδ) P (I + Aδ)ᵀ + B Bᵀ δ over h in 4000 substeps, A = log(Φ)/h; error O(δ)
    relative (‖A‖ h ≈ 0.7 at 200 Hz: 2e-4), asserted at 1e-3."""
    A = np.real(scipy.linalg.logm(model.transition)) * FS
    n = model.n_state
    B = np.zeros((n, 2))
    B[-2:] = np.eye(2)
    steps = 4000
    delta = 1.0 / FS / steps
    P = np.zeros((n, n))
    step = np.eye(n) + A * delta
    for _ in range(steps):
        P = step @ P @ step.T + B @ B.T * delta
    np.testing.assert_allclose(P, model.process, rtol=1e-3, atol=1e-3 * np.abs(P).max())


def test_increment_variance_is_that_of_the_integrated_ou_process(vehicle):
    """Var[g(t+h) − g(t)] per unit q: the closed form τ²(h − τ(1 − e^{−h/τ})) against the
    model's own stationary covariance of {g, ġ} propagated one step (Φ, Q_h of the rate
    block; Var ġ = τ/2 per unit q, the OU process's stationary variance)."""
    model = latent.latent_force_model(vehicle, vehicle.default_sensors, FS, CORNER)
    tau = 1.0 / (2 * math.pi * CORNER)
    h = 1.0 / FS
    g, rate = model.n_state - 4, model.n_state - 2  # first wheel's g and ġ
    Phi = model.transition[np.ix_([g, rate], [g, rate])]
    Q = model.process[np.ix_([g, rate], [g, rate])]
    start = np.diag([0.0, tau / 2.0])  # g(t) = 0 as the reference, ġ(t) stationary
    P = Phi @ start @ Phi.T + Q
    assert P[0, 0] == pytest.approx(model.increment_variance, rel=1e-10)
    assert P[1, 1] == pytest.approx(tau / 2.0, rel=1e-10)  # stationary rate stays so
    assert model.increment_variance == pytest.approx(
        tau**2 * (h - tau * (1 - math.exp(-h / tau))), rel=1e-12)


def test_matern_increment_variance_is_the_closed_form(vehicle):
    """f_L = f_c: Var[g(t+h) − g(t)] = q (1 − (1 + ωh) e^{−ωh}) / (2ω³) from the Matérn-3/2
    covariance k(t) = q (1 + ω|t|) e^{−ω|t|} / (4ω³) (Rasmussen & Williams 2006, Eq. 4.17;
    variance ∫ q / (ω'² + ω²)² dω'/2π = q / (4ω³)), against the model's Lyapunov solution."""
    model = latent.latent_force_model(vehicle, vehicle.default_sensors, FS, CORNER, CORNER)
    omega, h = 2 * math.pi * CORNER, 1.0 / FS
    expected = (1 - (1 + omega * h) * math.exp(-omega * h)) / (2 * omega**3)
    assert model.increment_variance == pytest.approx(expected, rel=1e-8)


@pytest.mark.parametrize("ratio", [1.0, 3.0, 20.0])
def test_tail_increment_variance_and_force_spectrum(vehicle, ratio):
    """f_L = f_c with a zero f_z, F = g + ġ/ω_z: its covariance is k_F = k − k''/ω_z² with
    the Matérn-3/2 k(τ) = (1 + ωτ) e^{−ωτ} / (4ω³) per unit q (Rasmussen & Williams 2006,
    Eq. 4.17), k_F(τ) = e^{−ωτ} [(1 + ωτ) − (ω/ω_z)² (ωτ − 1)] / (4ω³); the model's
    ``increment_variance`` (its Lyapunov solution and force combination) against
    2 (k_F(0) − k_F(h)), to 1e-8. The stated spectrum S_F = (1 + ω²/ω_z²) / (ω² + ω_c²)²:
    its integral ∫ S_F dω/2π (quadrature) against the model's stationary force variance
    (discrete Lyapunov equation of Φ, Q_h with the force rows), to 1e-8. f_z = f_c is the
    Ornstein–Uhlenbeck force."""
    from scipy.integrate import quad

    zero = ratio * CORNER
    model = latent.latent_force_model(vehicle, vehicle.default_sensors, FS, CORNER, CORNER,
                                      zero)
    omega, omega_z, h = 2 * math.pi * CORNER, 2 * math.pi * zero, 1.0 / FS

    def covariance(tau):
        x = omega * tau
        return math.exp(-x) * ((1 + x) - (omega / omega_z) ** 2 * (x - 1)) / (4 * omega**3)

    expected = 2 * (covariance(0.0) - covariance(h))
    assert model.increment_variance == pytest.approx(expected, rel=1e-8)
    variance = quad(lambda w: (1 + w**2 / omega_z**2) / (w**2 + omega**2) ** 2, 0, np.inf,
                    epsabs=0, epsrel=1e-12)[0] / math.pi
    n = model.n_dof
    pair = [2 * n, 2 * n + 2]  # g and s of the first axle
    T = model.transition[np.ix_(pair, pair)]
    P = scipy.linalg.solve_discrete_lyapunov(T, model.process[np.ix_(pair, pair)])
    c = model.force_rows[0, pair]
    assert c @ P @ c == pytest.approx(variance, rel=1e-8)
    assert variance == pytest.approx(covariance(0.0), rel=1e-10)


def test_infinite_zero_is_the_matern_model(vehicle):
    """f_z = inf is the Matérn-3/2 model itself (the same matrices, exactly)."""
    a = latent.latent_force_model(vehicle, vehicle.default_sensors, FS, CORNER, CORNER)
    b = latent.latent_force_model(vehicle, vehicle.default_sensors, FS, CORNER, CORNER,
                                  math.inf)
    for name in ("transition", "process", "observation", "force_rows", "displacement_rows"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.increment_variance == b.increment_variance


def test_bad_zero(vehicle):
    sensors = vehicle.default_sensors
    with pytest.raises(ParameterError, match="zero_frequency"):  # below the corner
        latent.latent_force_model(vehicle, sensors, FS, CORNER, CORNER, 0.5 * CORNER)
    with pytest.raises(ParameterError, match="zero_frequency"):  # random-walk family
        latent.latent_force_model(vehicle, sensors, FS, CORNER, 0.0, ZERO)
    with pytest.raises(ParameterError, match="zero_frequency"):
        latent.latent_force_model(vehicle, sensors, FS, CORNER, CORNER, math.nan)


def test_bad_corners(vehicle):
    with pytest.raises(ParameterError, match="low_corner"):
        latent.latent_force_model(vehicle, vehicle.default_sensors, FS, CORNER, 2 * CORNER)
    with pytest.raises(ParameterError, match="corner_frequency"):
        latent.latent_force_model(vehicle, vehicle.default_sensors, FS, 0.0)


def test_smoother_equals_dense_conditioning(model):
    """Mean of every state, covariance of z and the log likelihood against the dense
    conditional Gaussian on a 40-sample record, to 1e-8 (rounding of both)."""
    n_samples = 40
    rng = np.random.default_rng(3)
    _, d = _simulate(model, n_samples, 1, rng)
    d = d[:, 0]
    cov, C, data_cov = _dense(model, n_samples)
    gain = np.linalg.solve(data_cov, C @ cov).T  # Σ_xd Σ_dd⁻¹
    mean = (gain @ d.ravel()).reshape(n_samples, model.n_state)
    posterior = cov - gain @ C @ cov
    posterior = posterior.reshape(n_samples, model.n_state, n_samples, model.n_state)
    blocks = posterior[np.arange(n_samples), :, np.arange(n_samples), :]

    result = road.smooth(model, d, LAM, noise_variance=SIGMA2)
    for rows in (np.eye(model.n_state), model.force_rows, model.displacement_rows):
        expected = mean @ rows.T
        np.testing.assert_allclose(result.states @ rows.T, expected, rtol=0,
                                   atol=1e-8 * np.abs(expected).max())
    V = model.observable_basis
    z_cov = V.T @ blocks @ V
    np.testing.assert_allclose(result.observable_covariance, z_cov, rtol=0,
                               atol=1e-8 * np.abs(z_cov).max())
    np.testing.assert_allclose(model.force_rows @ model.rigid_basis, 0.0, atol=1e-12)
    sign, log_det = np.linalg.slogdet(data_cov)
    dense_ll = -0.5 * (d.size * math.log(2 * math.pi) + log_det
                       + d.ravel() @ np.linalg.solve(data_cov, d.ravel()))
    assert sign > 0
    assert result.log_likelihood == pytest.approx(dense_ll, rel=1e-8)


def test_posterior_draws_have_the_dense_mean_and_covariance(model):
    """Simulation smoother against the dense posterior of w_v and F: with 4000 draws a sample
    mean's error is ≈ σ/√4000 ≈ 0.016 σ and a sample variance's ≈ √(2/4000) ≈ 2.2 %;
    asserted at 5 σ-of-the-estimate (mean: 0.08 σ; variance: 12 %)."""
    n_samples = 30
    rng = np.random.default_rng(5)
    _, d = _simulate(model, n_samples, 1, rng)
    d = d[:, 0]
    cov, C, data_cov = _dense(model, n_samples)
    gain = np.linalg.solve(data_cov, C @ cov).T
    rows = np.kron(np.eye(n_samples), np.vstack([model.force_rows, model.displacement_rows]))
    mean = rows @ gain @ d.ravel()
    posterior = rows @ (cov - gain @ C @ cov) @ rows.T
    draws = road.posterior_draws(model, d, LAM, SIGMA2, 4000, seed=11)
    mapped = draws @ np.vstack([model.force_rows, model.displacement_rows]).T
    flat = mapped.reshape(4000, -1)
    std = np.sqrt(np.diag(posterior))
    used = std > 1e-6 * std.max()  # w_v at the start is known (u_1 = 0 and z_1 from P_∞)
    error = (flat.mean(axis=0) - mean)[used] / std[used]
    assert np.abs(error).max() < 0.08
    np.testing.assert_allclose(np.var(flat[:, used], axis=0, ddof=1), std[used]**2, rtol=0.12)


def test_bands_calibrated_on_data_from_the_prior(model):
    """Force and w_v bands (±1.96 σ, w_v relative to the start) cover 95 ± 2 % on records
    drawn from the prior itself: 400 records of 300 samples, scored at 3 well-separated samples
    and both wheels (2400 near-independent checks: binomial std 0.45 %; ±2 % is > 4 std)."""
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
    draws = road.posterior_draws(model, d[:, 0], LAM, SIGMA2, 400, seed=2)
    w_std = np.std(draws @ model.displacement_rows.T, axis=0, ddof=1)
    w_error = (states[at] - x[at]) @ model.displacement_rows.T
    inside_w = np.abs(w_error) <= 1.96 * w_std[at][:, None, :]
    assert 0.93 <= inside_w.mean() <= 0.97


@pytest.mark.parametrize("family", ["latent", "matern"])
def test_ml_recovers_the_hyperparameters(vehicle, family):
    """λ and f_c by maximum likelihood from 3000 samples of the prior itself (λ = 1e-8: forces
    well above the noise). The generating pair lies inside the 99 % likelihood-ratio region
    (2 Δlog p < χ²₂(0.99) = 9.21, Wilks); the maximum is within two grid steps of f_c (a
    factor 1.59: the profile likelihood falls by ≈ 3 within two steps, so the 95 % interval is
    about that wide) and one of λ; σ̂² within 10 % (6000 data: ±2 % std)."""
    corner, lam = 25.0, 1e-8
    low = latent.FAMILIES[family]
    true = latent.latent_force_model(vehicle, vehicle.default_sensors, FS, corner, low(corner))
    _, d = _simulate(true, 3000, 1, np.random.default_rng(13), lam=lam)
    d = d[:, 0]
    lam_grid = lam * np.logspace(-1.0, 1.0, 9)  # 4 points a decade
    corners = corner * np.geomspace(1 / 4, 4, 13)  # a factor 1.26 apart
    scores = np.array([latent.log_likelihood(
        latent.latent_force_model(vehicle, vehicle.default_sensors, FS, f_c, low(f_c)), d,
        lam_grid)[0] for f_c in corners])
    truth, sigma2 = latent.log_likelihood(true, d, np.array([lam]))
    assert 2.0 * (scores.max() - truth[0]) < 9.21
    i, j = np.unravel_index(np.argmax(scores), scores.shape)
    assert abs(i - 6) <= 2 and abs(j - 4) <= 1  # the truth is at (6, 4)
    assert sigma2[0] == pytest.approx(SIGMA2, rel=0.1)


@pytest.mark.slow  # the default crossing's simulation and 26 likelihood grids: ≈ 15 s loaded
@pytest.mark.parametrize("method", ["matern", "matern-tail"])
def test_rule_and_method_through_identify(default_crossing, method):
    """λ rule '<method>-ml' with method '<method>' on the first 1500 samples of the default
    crossing: the forces at the sample times, their bands and the draws have the documented
    shapes, the corner is a point of the grid or (the Matérn prior) between its points at the
    fractions REFINEMENT of a step, and the force error is of the size of the band (RMS error
    over RMS σ within [0.3, 3]: the bands are neither vacuous nor far too narrow)."""
    scenario, response = default_crossing
    n = 1500
    m = response.measure(snr_db=20.0, seed=1)
    measurement = vbi.Measurement(m.signals[:n], m.fs, m.speed, m.sensors, m.axle_positions[:n])
    result = vbi.identify(measurement, scenario.vehicle, lam=f"{method}-ml", method=method,
                          draws=road.DEFAULT_DRAWS)
    assert result.forces.shape == result.force_std.shape == (n, 2)
    grid = latent.corner_grid(measurement.fs)
    fractions = (0.0,) + (latent.REFINEMENT if method == "matern" else ())
    steps = np.log(result.info["corner_frequency"] / grid[0]) / np.log(grid[1] / grid[0])
    assert np.min(np.abs(steps - (np.arange(grid.size)[:, None] + fractions))) < 1e-9
    assert result.info["contact_displacement_draws"].shape == (road.DEFAULT_DRAWS, n, 2)
    error = result.forces - response.tyre_force[:n]
    ratio = np.sqrt(np.mean(error[1:]**2)) / np.sqrt(np.mean(result.force_std[1:]**2))
    assert 0.3 < ratio < 3.0, ratio


def test_doubling_solution_equals_scipy_riccati(model, vehicle):
    """P_∞ of the batched doubling algorithm against scipy's Schur-method DARE for every λ of
    the default grid, to 1e-8 of the largest entry (two independent algorithms, each accepted
    at a relative Riccati residual of 1e-11; the margin covers the equation's conditioning)."""
    import scipy.linalg

    grid = vbi.identification.default_lam_grid(vehicle)
    T, Cm, Qz = model.observable
    P = road.stationary_covariances(model, grid)
    for lam, solution in zip(grid, P, strict=True):
        expected = scipy.linalg.solve_discrete_are(T.T, Cm.T, Qz * model.process_scale(lam),
                                                   np.eye(Cm.shape[0]))
        np.testing.assert_allclose(solution, expected, rtol=0, atol=1e-8 * np.abs(expected).max())


def _corner_models(vehicle, family):
    return [latent._build(vehicle, vehicle.sensor_matrix(vehicle.default_sensors), 1.0 / FS,
                          f_c, latent.FAMILIES[family](f_c)) for f_c in latent.corner_grid(FS)]


@pytest.mark.parametrize("family", ["latent", "matern"])
def test_all_corners_in_one_call_equal_each_corner_alone(vehicle, family):
    """The rule's 13 corner models × a λ grid in one batched call against each corner's
    filter-state formulation (``road._filter``, the former path): rounding only, 1e-12
    relative (the modal form in both, associated differently)."""
    models = _corner_models(vehicle, family)
    d = _simulate(models[6], 400, 1, np.random.default_rng(12))[1][:, 0]
    grid = LAM * np.logspace(-2.0, 2.0, 7)
    values, _ = road.log_likelihoods(models, d, grid)
    for index, each in enumerate(models):
        gains = road._gains(each, grid, d.shape[0])
        _, v = road._filter(gains, each, d[:, None])
        quadratic = np.einsum("jlm,lmn,jln->l", v[:, :, 0], gains.innovation_inverse[0],
                              v[:, :, 0])
        sigma2 = quadratic / d.size
        expected = -0.5 * (d.size * np.log(2 * np.pi * sigma2) + d.shape[0] * gains.log_det[0]
                           + quadratic / sigma2)
        np.testing.assert_allclose(values[index], expected, rtol=1e-12)


@needs_numba
@pytest.mark.parametrize("family", ["latent", "matern"])
def test_compiled_likelihood_equals_the_numpy_path(vehicle, family, monkeypatch):
    """The compiled innovation recursion (direct stepping) against the numpy path (modal) for
    the 13 corners × a λ grid: rounding of both over 400 steps, asserted at 1e-10 relative."""
    models = _corner_models(vehicle, family)
    d = _simulate(models[6], 400, 1, np.random.default_rng(13))[1][:, 0]
    grid = LAM * np.logspace(-2.0, 2.0, 7)
    monkeypatch.setenv("VBI_NUMBA", "0")
    expected = road.log_likelihoods(models, d, grid)
    monkeypatch.setenv("VBI_NUMBA", "1")
    compiled = road.log_likelihoods(models, d, grid)
    for got, want in zip(compiled, expected, strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-10)


def test_draws_of_the_displacement_rows_are_those_of_the_full_draws(model):
    """``posterior_draws(rows=w_v rows)`` (what the method keeps) against the rows of the
    full draws with the same seed: the same random numbers, products associated
    differently; 1e-10 of the largest value (60 samples)."""
    d = _simulate(model, 60, 1, np.random.default_rng(14))[1][:, 0]
    full = road.posterior_draws(model, d, LAM, SIGMA2, 50, seed=4)
    part = road.posterior_draws(model, d, LAM, SIGMA2, 50, seed=4,
                                rows=model.displacement_rows)
    expected = full @ model.displacement_rows.T
    np.testing.assert_allclose(part, expected, rtol=0, atol=1e-10 * np.abs(expected).max())


@needs_numba
@pytest.mark.parametrize("case", ["halfcar", "truck3"])
def test_compiled_draws_equal_the_numpy_path(model, case, monkeypatch):
    """The compiled simulation smoother against the numpy path for the displacement rows and
    the full states, same seed: the same direct recursions, sums in the same order; 1e-10 of
    the largest value (120 samples, 40 draws; the rigid drift that the draws cancel is small
    over 0.6 s). truck3 with six sensors: more data columns than rigid coordinates."""
    if case == "truck3":
        truck = vbi.load_vehicle("truck3")
        sensors = ("body1", "body2", "body3", "axle1", "axle2", "axle3")
        model = latent.latent_force_model(truck, sensors, FS, CORNER, model.low_corner,
                                          model.zero_frequency)
    d = _simulate(model, 120, 1, np.random.default_rng(15))[1][:, 0]
    for rows in (model.force_rows, None):
        monkeypatch.setenv("VBI_NUMBA", "0")
        expected = road.posterior_draws(model, d, LAM, SIGMA2, 40, seed=3, rows=rows)
        monkeypatch.setenv("VBI_NUMBA", "1")
        compiled = road.posterior_draws(model, d, LAM, SIGMA2, 40, seed=3, rows=rows)
        np.testing.assert_allclose(compiled, expected, rtol=0,
                                   atol=1e-10 * np.abs(expected).max())


def test_pairs_solved_together_equal_each_lam_solved_alone(vehicle):
    """The batched doubling of all (corner, λ) pairs against each pair solved alone
    (:func:`road.stationary_covariances` with one λ): each pair stops at its own convergence,
    so a pair's P_∞ does not depend on what it is batched with (1e-14 of the largest entry:
    the products of a batch may take another BLAS path than those of one matrix)."""
    models = _corner_models(vehicle, "matern")
    grid = vbi.identification.default_lam_grid(vehicle)[::4]
    together = road._pair_covariances(models, grid)
    for each, solutions in zip(models, together, strict=True):
        for lam, solution in zip(grid, solutions, strict=True):
            alone = road.stationary_covariances(each, np.array([lam]))[0]
            np.testing.assert_allclose(solution, alone, rtol=0,
                                       atol=1e-14 * np.abs(alone).max())


def _problem(vehicle, data, draws=road.DEFAULT_DRAWS):
    from vbi.identification.registry import Problem
    from vbi.identification.statespace import vehicle_state_space

    system = vehicle_state_space(vehicle, vehicle.default_sensors, FS)
    return Problem(system=system, data=data, vehicle=vehicle, initial_state=None,
                   initial_force_known=False, draws=draws)


#: Rule and method of each family.
_RULES = {"latent": (latent.choose, latent.estimate),
          "matern": (latent.choose_matern, latent.estimate_matern),
          "matern-tail": (latent.choose_matern_tail, latent.estimate_matern_tail)}


def _tail_model(vehicle, index, ratio):
    """The "matern-tail" model on corner ``index`` of corner_grid(FS) with f_z = ratio f_c."""
    corner = latent.corner_grid(FS)[index]
    return latent.latent_force_model(vehicle, vehicle.default_sensors, FS, corner, corner,
                                     ratio * corner)


def test_ml_detects_the_tail_and_recovers_its_zero(vehicle):
    """Rule and method "matern-tail" on 3000 samples drawn from a tail model (f_c = 17 Hz, a
    corner of the grid; f_z = 4 f_c = 69 Hz below the Nyquist frequency; λ = 1e-8): the
    search's best model has a finite zero, better than the best Matérn model (f_z = inf) by
    more than χ²₁(0.95)/2 = 1.92 in log p (Wilks: the extra parameter is detected), the
    generating triple lies inside the search's 99 % region (2 Δlog p < χ²₃(0.99) = 11.34) and
    the method's zero is within a factor 2 of the truth (one point of TAIL_RATIOS)."""
    lam = 1e-8
    true = _tail_model(vehicle, 7, 4.0)
    d = _simulate(true, 3000, 1, np.random.default_rng(21), lam=lam)[1][:, 0]
    grid = lam * np.logspace(-1.0, 1.0, 9)
    problem = _problem(vehicle, d)
    choice = latent.choose_matern_tail(problem, grid)
    search = latent._SEARCHES["matern-tail"]
    finite = np.array([math.isfinite(m.zero_frequency) for m in search.models])
    best_tail, best_matern = search.values[finite].max(), search.values[~finite].max()
    assert best_tail - best_matern > 1.92, (best_tail, best_matern)
    assert choice.scores.max() == best_tail
    truth = latent.log_likelihood(true, d, np.array([lam]))[0][0]
    assert 2.0 * (best_tail - truth) < 11.34
    found = latent.estimate_matern_tail(problem, choice.lam).info
    ratio = found["zero_frequency"] / true.zero_frequency
    assert 0.5 <= ratio <= 2.0, found


def test_tail_search_on_matern_data_keeps_the_matern_model(vehicle):
    """On data drawn from the Matérn-3/2 prior (no zero), the zeros do not win decisively:
    the best tail model's log p exceeds the best Matérn model's by less than χ²₁(0.99)/2 =
    3.32 (Wilks, one extra parameter under the null)."""
    lam = 1e-8
    corner = latent.corner_grid(FS)[7]
    true = latent.latent_force_model(vehicle, vehicle.default_sensors, FS, corner, corner)
    d = _simulate(true, 3000, 1, np.random.default_rng(22), lam=lam)[1][:, 0]
    latent.choose_matern_tail(_problem(vehicle, d), lam * np.logspace(-1.0, 1.0, 9))
    search = latent._SEARCHES["matern-tail"]
    finite = np.array([math.isfinite(m.zero_frequency) for m in search.models])
    assert search.values[finite].max() - search.values[~finite].max() < 3.32


@pytest.mark.parametrize("family", ["latent", "matern", "matern-tail"])
def test_method_after_the_rule_equals_the_method_alone(vehicle, family):
    """The method reuses the rule's corner models, likelihoods and P_∞ when it follows the
    rule on the same problem (what vbi.identify does): its corner, forces, bands and draws
    against the method run on an equal but new problem, which builds and solves everything
    again (the same arithmetic: 1e-12 of the largest value). A record changed in place after
    the rule is not matched."""
    generator = (_tail_model(vehicle, 6, 2.0) if family == "matern-tail"
                 else _corner_models(vehicle, family)[6])
    d = _simulate(generator, 300, 1, np.random.default_rng(16))[1][:, 0]
    grid = LAM * np.logspace(-2.0, 2.0, 9)
    problem = _problem(vehicle, d.copy())
    choose, estimate = _RULES[family]
    lam = choose(problem, grid).lam
    after_rule = estimate(problem, lam)
    alone = estimate(_problem(vehicle, d.copy()), lam)
    assert after_rule.info["corner_frequency"] == alone.info["corner_frequency"]
    assert after_rule.info["zero_frequency"] == alone.info["zero_frequency"]
    for got, want in [(after_rule.states, alone.states),
                      (after_rule.force_std, alone.force_std),
                      (after_rule.info["contact_displacement_draws"],
                       alone.info["contact_displacement_draws"])]:
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
    # the search the method reused: the rule's grid (the tail), or its refined λ (the others)
    search = (latent._SEARCHES if family == "matern-tail" else latent._REFINED)[family]
    assert search.at(problem, lam) is not None
    assert search.at(problem, lam * 1.01) is None  # not a point searched
    problem.data[0, 0] += 1.0
    assert search.at(problem, lam) is None


def test_smoothed_rows_of_one_record_are_the_smoother_mean(model):
    """The draws' mean smoother (``road._smoothed_rows``: outputs only, stepped directly)
    for one right-hand side against ``R x̂`` of :func:`road.smooth` (the modal filter and
    smoother of the full states): two formulations of the same mean, 1e-10 of the largest
    value (modal against direct rounding over 300 steps)."""
    d = _simulate(model, 300, 1, np.random.default_rng(17))[1][:, 0]
    gains = road._gains(model, np.array([LAM]), d.shape[0])
    rows = np.vstack([model.displacement_rows, model.force_rows])
    got = road._smoothed_rows(gains, model, d[:, None], rows)[:, 0]
    expected = road.smooth(model, d, LAM, SIGMA2).states @ rows.T
    for column in range(rows.shape[0]):  # each row at its own scale (m and N)
        np.testing.assert_allclose(got[:, column], expected[:, column], rtol=0,
                                   atol=1e-10 * np.abs(expected[:, column]).max())


@needs_numba
def test_compiled_draws_in_several_blocks_equal_the_numpy_path(model, monkeypatch):
    """More draws than one block of the compiled kernel (2 full blocks and a part): each
    block steps its own draws, so block edges must not mix draws; against the numpy path,
    same seed, 1e-10 of the largest value (as the one-block test)."""
    from vbi.identification import _road_kernels

    n_draws = 2 * _road_kernels.DRAW_BLOCK + 7
    d = _simulate(model, 80, 1, np.random.default_rng(18))[1][:, 0]
    monkeypatch.setenv("VBI_NUMBA", "0")
    expected = road.posterior_draws(model, d, LAM, SIGMA2, n_draws, seed=6,
                                    rows=model.displacement_rows)
    monkeypatch.setenv("VBI_NUMBA", "1")
    compiled = road.posterior_draws(model, d, LAM, SIGMA2, n_draws, seed=6,
                                    rows=model.displacement_rows)
    np.testing.assert_allclose(compiled, expected, rtol=0, atol=1e-10 * np.abs(expected).max())


def test_an_unsolvable_stationary_riccati_equation_is_a_solver_error():
    """truck5 with one accelerometer on each body and axle, Matérn corner 2 Hz, the fifth λ of
    its default grid: the doubling leaves a residual far above its tolerance and scipy's Schur
    solver fails too (found by trying every corner and λ alone); the failure is a SolverError
    that says so and names the prior that works, not scipy's LinAlgError."""
    from vbi.errors import SolverError
    from vbi.study.trucks import sensors_of

    truck = vbi.load_vehicle("truck5")
    model = latent.latent_force_model(truck, sensors_of(truck), 1000.0, 2.0, 2.0)
    fifth = vbi.identification.default_lam_grid(truck)[4:5]
    with pytest.raises(SolverError, match=r"P_∞.*lam='gcv'"):
        road.stationary_covariances(model, fifth)


@pytest.mark.parametrize("lam, method", [("latent-ml", "latent"), ("matern-ml", "matern"),
                                         (1e-9, "matern"), ("matern-tail-ml", "matern-tail")])
def test_vehicles_with_indeterminate_forces_are_refused_before_any_work(lam, method):
    """truck3 (a tandem on one rigid body: one self-equilibrated force combination) with an
    accelerometer on each body and axle passes the identifiability check of vbi.identify, but
    its indeterminate combination is a state the latent-force priors' data never see: refused
    with a ParameterError that names the vehicle, the cause and the prior to use; the same
    record is identified by the random-walk prior."""
    from vbi.study.trucks import sensors_of

    truck = vbi.load_vehicle("truck3")
    sensors = sensors_of(truck)
    n = 400
    rng = np.random.default_rng(0)
    positions = 22.0 * np.arange(n)[:, None] / 1000.0 + truck.axle_offsets[None, :]
    record = vbi.Measurement(1e-2 * rng.standard_normal((n, len(sensors))), 1000.0, 22.0,
                             sensors, positions)
    with pytest.raises(ParameterError, match=r"'truck3'.*statically indeterminate.*lam='gcv'"):
        vbi.identify(record, truck, lam=lam, method=method)
    assert vbi.identify(record, truck, lam="gcv").forces.shape == (n, 3)


@pytest.mark.parametrize("lam, method", [("matern-ml", "matern"), (1e-9, "road")])
def test_draws_on_request_change_nothing_else(short_record, lam, method):
    """``draws`` asked for are kept (``DEFAULT_DRAWS``, or k), none by default, and then no
    profile std either; the posterior mean, the force bands and (road prior) the roughness are
    the same numbers whatever the draws (taken after the smoother, from their own stream)."""
    vehicle, measurement = short_record
    full = vbi.identify(measurement, vehicle, lam=lam, method=method, draws=road.DEFAULT_DRAWS)
    none = vbi.identify(measurement, vehicle, lam=lam, method=method)
    some = vbi.identify(measurement, vehicle, lam=lam, method=method, draws=7)
    n = measurement.n_samples
    assert full.info["contact_displacement_draws"].shape == (road.DEFAULT_DRAWS, n, 2)
    assert some.info["contact_displacement_draws"].shape == (7, n, 2)
    assert "contact_displacement_draws" not in none.info
    assert none.contact_displacement_std is None and full.contact_displacement_std is not None
    for other in (none, some):
        assert other.lam == full.lam
        np.testing.assert_array_equal(other.forces, full.forces)
        np.testing.assert_array_equal(other.force_std, full.force_std)
        np.testing.assert_array_equal(other.contact_displacement, full.contact_displacement)
        if method == "road":
            assert other.info["roughness"] == full.info["roughness"]


def test_bad_draws(short_record):
    vehicle, measurement = short_record
    with pytest.raises(ParameterError, match=r"draws is used only by .*'matern'.*method='dp'"):
        vbi.identify(measurement, vehicle, lam=1e-9, draws=10)  # a given λ: "dp"
    with pytest.raises(ParameterError, match="draws must be >= 0, got -1"):
        vbi.identify(measurement, vehicle, lam=1e-9, method="matern", draws=-1)
    with pytest.raises(TypeError, match="draws must be an integer, got 2.5"):
        vbi.identify(measurement, vehicle, lam=1e-9, method="matern", draws=2.5)


def test_the_default_is_the_matern_prior_or_gcv_where_it_does_not_apply(short_record):
    """No rule and no method named: the Matérn-3/2 rule with its own method for the half-car
    (forces with bands, no draws unless asked), GCV with DP for truck3 (statically
    indeterminate forces, which the latent-force priors refuse), each saying why."""
    from vbi.study.trucks import sensors_of

    vehicle, measurement = short_record
    default = vbi.identify(measurement, vehicle)
    assert (default.lam_rule, default.method) == ("matern-ml", "matern")
    assert default.force_std is not None and "contact_displacement_draws" not in default.info
    assert default.info["default_rule"] == "matern-ml: the default rule"
    truck = vbi.load_vehicle("truck3")
    sensors = sensors_of(truck)
    n = 400
    positions = 22.0 * np.arange(n)[:, None] / 1000.0 + truck.axle_offsets[None, :]
    record = vbi.Measurement(1e-2 * np.random.default_rng(1).standard_normal((n, len(sensors))),
                             1000.0, 22.0, sensors, positions)
    fallback = vbi.identify(record, truck)
    assert (fallback.lam_rule, fallback.method) == ("gcv", "dp")
    assert "statically indeterminate" in fallback.info["default_rule"]
    named = vbi.identify(measurement, vehicle, lam="gcv")  # a named rule: no default_rule
    assert named.method == "dp" and "default_rule" not in named.info


@pytest.mark.parametrize("block", [road._POWER_BLOCK, 7])
def test_projected_variances_are_those_of_the_covariances(model, block, monkeypatch):
    """The force variances from ``_smooth(..., variances_of=A)`` (one cumulative sum of k
    numbers per sample, no covariances kept; the powers in one block or in blocks of 7 steps)
    equal ``diag(A V_j Aᵀ)`` of the full posterior covariances, to 1e-10 of the largest (two
    orders of the same sums), on every family."""
    monkeypatch.setattr(road, "_POWER_BLOCK", block)
    d = _simulate(model, 300, 1, np.random.default_rng(21))[1][:, 0]
    maps = model.force_rows @ model.observable_basis
    full = road._smooth(model, d, LAM, SIGMA2)
    projected = road._smooth(model, d, LAM, SIGMA2, variances_of=maps)
    expected = np.einsum("ai,jik,ak->ja", maps, full.observable_covariance, maps)
    assert projected.observable_covariance is None
    np.testing.assert_allclose(projected.variances, expected, rtol=0,
                               atol=1e-10 * np.abs(expected).max())
    np.testing.assert_array_equal(projected.states, full.states)
    assert projected.log_likelihood == full.log_likelihood


@pytest.mark.parametrize("family", ["latent", "matern"])
def test_likelihoods_in_batches_of_pairs_equal_one_batch(vehicle, family, monkeypatch):
    """The numpy path takes the (model, λ) pairs in batches of bounded memory; batches of a
    few pairs give the likelihoods of one batch (each pair's recursion is its own)."""
    models = _corner_models(vehicle, family)
    d = _simulate(models[6], 400, 1, np.random.default_rng(13))[1][:, 0]
    grid = LAM * np.logspace(-2.0, 2.0, 7)
    monkeypatch.setenv("VBI_NUMBA", "0")
    one = road.log_likelihoods(models, d, grid)
    monkeypatch.setattr(road, "_INNOVATION_CHUNK_BYTES", 8 * 400 * 2 * 5)  # 5 pairs a batch
    batched = road.log_likelihoods(models, d, grid)
    for got, want in zip(batched, one, strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-13)


@pytest.mark.parametrize("family", ["latent", "matern"])
def test_refinement_finds_the_likelihood_between_grid_points(vehicle, family):
    """On 3000 samples of a prior whose corner and λ lie half a grid step from the grids'
    points (the grid's worst case), the rule's (λ, f_c) is at least as likely as the best
    grid pair and recovers at least half of what a brute-force search finds within one step
    of it (25 corners × 25 λ), and the method at the rule's λ takes the rule's corner."""
    corners = latent.corner_grid(FS)
    step = corners[1] / corners[0]
    corner = corners[6] * math.sqrt(step)
    grid = LAM * np.geomspace(1e-2, 1e2, 9)  # a factor 3.16 apart
    lam = LAM * math.sqrt(grid[1] / grid[0])
    generator = latent._build(vehicle, vehicle.sensor_matrix(vehicle.default_sensors),
                              1.0 / FS, corner, latent.FAMILIES[family](corner))
    d = _simulate(generator, 3000, 1, np.random.default_rng(21), lam=lam)[1][:, 0]
    choose, estimate = _RULES[family]
    problem = _problem(vehicle, d, draws=0)
    chosen = choose(problem, grid).lam
    chosen_corner = estimate(problem, chosen).info["corner_frequency"]

    def log_p(f_c, lams):
        model = latent._build(vehicle, vehicle.sensor_matrix(vehicle.default_sensors),
                              1.0 / FS, f_c, latent.FAMILIES[family](f_c))
        return latent.log_likelihood(model, d, np.atleast_1d(lams))[0]

    on_grid = np.array([log_p(f_c, grid) for f_c in corners])
    i, j = np.unravel_index(np.argmax(on_grid), on_grid.shape)
    fine_corners = corners[i] * np.geomspace(1 / step, step, 25)
    fine_lam = grid[j] * np.geomspace(grid[0] / grid[1], grid[1] / grid[0], 25)
    brute = max(log_p(f_c, fine_lam).max() for f_c in fine_corners)
    got = float(log_p(chosen_corner, chosen)[0])
    assert got >= on_grid.max()
    assert brute - got <= 0.5 * (brute - on_grid.max()) + 1e-9
    assert chosen not in grid or chosen_corner not in corners  # the refinement acted here


def test_profile_bands_and_iri_intervals_calibrated_on_data_from_the_prior(vehicle):
    """The chord-referenced 95 % profile band (both wheels) and the 90 % IRI interval (rear
    wheel), scored as the uncertainty study scores them, on 120 records of 400 samples (40 m
    at 20 m/s) drawn from the Matérn prior itself, 100 posterior draws each. The sample
    quantiles of 100 draws cover ≈ 93 % (band) and ≈ 88 % (interval) of a new draw; per record
    the band's coverage scatters by ≈ 20 % (a long-wavelength error is one error over the
    record), so the pooled band has a standard error of ≈ 1.5 %, the interval's share a
    binomial one of ≈ 3 %: the band must cover 88–97 %, the interval hold the truth in 78–96 %
    (measured: 94 %; draws with 0.7 times their spread about the mean give a band of 81 %)."""
    from vbi.identification.posterior import profile_bands
    from vbi.metrics import iri
    from vbi.profiles import Profile, remove_chord

    model = latent.latent_force_model(vehicle, vehicle.default_sensors, FS, CORNER, CORNER)
    n_samples, n_records, speed = 400, 120, 20.0
    x_true, d = _simulate(model, n_samples, n_records, np.random.default_rng(31))
    truth = x_true @ model.displacement_rows.T  # (n_samples, records, 2) [m]
    x = speed * np.arange(n_samples) / FS
    x_a, x_b = 0.0, float(x[-1])
    inside, held = [], []
    for r in range(n_records):
        draws = road.posterior_draws(model, d[:, r], LAM, SIGMA2, 100, seed=r,
                                     rows=model.displacement_rows)
        for axle in range(2):
            bands = profile_bands(x, draws[:, :, axle], x_a, x_b, level=0.95)
            referenced = remove_chord(x, truth[:, r, axle], *bands.reference)
            inside.append((referenced >= bands.lower) & (referenced <= bands.upper))
        values = [iri(Profile(x, draw)) for draw in draws[:, :, 1]]
        low, high = np.quantile(values, [0.05, 0.95])
        held.append(low <= iri(Profile(x, truth[:, r, 1])) <= high)
    assert 0.88 <= np.mean(inside) <= 0.97, np.mean(inside)
    assert 0.78 <= np.mean(held) <= 0.96, np.mean(held)


def test_damped_contact_bands_calibrated_on_data_from_the_prior():
    """Damped contact elements (laboratory vehicle V1, its suspensions the contact: Eq. 3
    ``k_c e + c_c ė = F``): the w_v bands of the draws (``Lᵀy`` and the forces drawn, each
    draw's deflection from its forces) cover 95 ± 2 % of the truth on records drawn from the
    Matérn prior itself, the truth's deflection from its own forces by the same map: 400
    records of 300 samples at 100 Hz, 3 well-separated samples, both wheels (2400 checks,
    binomial std 0.45 %)."""
    from vbi.identification.contact import contact_displacement

    lab = vbi.load_vehicle("lab-v1")
    assert np.all(lab.contact_damping > 0.0)
    fs, corner = 100.0, 5.0
    model = latent.latent_force_model(lab, lab.default_sensors, fs, corner, corner)
    assert model.displacement_rows is None  # w_v is no combination of the states
    n_samples, n_records, n = 300, 400, model.n_dof
    x, d = _simulate(model, n_samples, n_records, np.random.default_rng(41))
    gains = road._gains(model, np.array([LAM]), n_samples)
    a, v = road._filter(gains, model, d)
    states = road._smoothed(gains, model, a, v)[:, 0]  # (N, records, n)

    def profile(path):  # (N, records, n) -> (records, N, axles)
        path = np.swapaxes(path, 0, 1)
        return contact_displacement(lab, path[..., :n], path @ model.force_rows.T, fs)

    error = profile(states) - profile(x)
    draws = latent._displacement_draws(model, lab, d[:, 0], LAM, SIGMA2, 400, seed=9)
    assert draws.shape == (400, n_samples, 2)
    w_std = np.std(draws, axis=0, ddof=1)  # the same for every record (linear Gaussian)
    at = [100, 200, 299]
    inside = np.abs(error[:, at]) <= 1.96 * w_std[at][None]
    assert 0.93 <= inside.mean() <= 0.97, inside.mean()
    # centred on the posterior mean of record 0 (e is linear in F): 5 σ of a 400-draw mean
    centre = draws.mean(axis=0) - profile(states)[0]
    used = w_std > 1e-6 * w_std.max()
    assert np.abs(centre[used] / w_std[used]).max() < 5.0 / math.sqrt(400)


def test_damped_contact_draws_through_identify():
    """A simulated laboratory run of V1 (damped contact) identified with the default prior
    and draws: the draws of w_v exist, are centred on the identified profile (within 5 σ of
    a 300-draw mean) and give its std."""
    from vbi.study.cases import LabCase, crossing_of

    crossing = crossing_of(LabCase(vehicle="lab-v1", speed=1.63))
    measurement, vehicle = crossing.run().measurement, crossing.measured_vehicle
    result = vbi.identify(measurement, vehicle, draws=300)
    assert result.lam_rule == "matern-ml"
    draws = result.info["contact_displacement_draws"]
    assert draws.shape == (300, measurement.n_samples, 2)
    std = result.contact_displacement_std
    np.testing.assert_allclose(std, np.std(draws, axis=0, ddof=1))
    used = std > 1e-6 * std.max()
    error = (draws.mean(axis=0) - result.contact_displacement)[used] / std[used]
    assert np.abs(error).max() < 5.0 / math.sqrt(300)
