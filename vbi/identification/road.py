"""The road-driven prior: the road under each wheel as an ISO 8608 random walk in space.

Instead of a random walk on the tyre *forces* (the paper's first-order Tikhonov, Eq. 11), the
contact displacement under each wheel ``w_a`` (Eq. 4: road plus bridge deflection) is a state
of the model, driven by white noise in space through the ISO 8608 shape with ``w = 2``
(``G_d(n) = G_d(n0) (n / n0)⁻²``): its slope ``dw/dx`` is white noise, so ``w(x)`` is a
Brownian motion in space with ``Var[w(x + Δ) − w(x)] = q Δ`` and (structure function of the
one-sided PSD, ``2 ∫ G_d(n) (1 − cos 2πnΔ) dn = 2π² n0² G_d(n0) Δ``)

    q = 2π² n0² G_d(n0)                                        [m² / m]

At speed ``v`` it is a Brownian motion in time of intensity ``q v`` [m²/s]. The tyre forces are
not free: they follow from the vehicle model, ``F = K_t (Lᵀ y − w)`` (Eq. 3, undamped contact),
with the vehicle on its tyres, ``M ÿ + C ẏ + (K + L K_t Lᵀ) y = L K_t w``. The state
``x = {y, ẏ, w}`` (``2 n_dof + n_axles``) obeys the SDE ``dx = A x dt + B √(q v) dW`` with
``B = [0; 0; I]``; its exact discretisation over one sample step ``h`` is (Van Loan 1978)

    x_{j+1} = Φ x_j + η_j,   η_j ~ N(0, q v Q_h),   Φ = e^{A h},
    Q_h = ∫_0^h e^{A s} B Bᵀ e^{Aᵀ s} ds
    d_j = C x_j + e_j,       e_j ~ N(0, σ² I),       C = S M⁻¹ [−(K + L K_t Lᵀ), −C_v, L K_t]

The one hyperparameter is ``G_d(n0)`` (with σ²). To share the λ grid and the contract of the
rules (:mod:`vbi.identification.registry`), it is written as a λ in the units of Eq. (11):
``λ = σ² / (k_ref² q v h)``, the noise variance over the variance of the force increment that
the road causes in one step (``k_ref`` the rms contact stiffness), so that
``G_d(n0) = σ² / (2π² n0² λ k_ref² v h)``.

The two wheels run over the same road one axle spacing ``s`` apart, ``w_2(t) = w_1(t − s/v)``.
This prior does **not** use that: it treats the wheels as two independent random walks. Using
the delay exactly needs the road over the wheelbase as state: ``s v⁻¹ fs`` ≈ 216 further
states for the half-car at 22 m/s and 1 kHz, a ~10⁴-fold dearer Riccati recursion, beyond
the time budget of an identification; the independent prior keeps each wheel's roughness
right and leaves the wheel-to-wheel correlation to the data. The Matérn-3/2 force prior
with the wheels on one road (:mod:`vbi.identification.shared_road`) carries that state, with
a time-varying filter instead of the stationary one.

Unobservable part. A rigid-body position of the vehicle standing on a shifted road
(``y = φ c``, ``ẏ = 0``, ``w = Lᵀ φ c`` for each rigid mode ``φ``) causes no acceleration, and
the random walk drives it: the posterior variance of ``w`` relative to the start grows
linearly in time (the filter's ``P_j`` grows in that subspace ``U`` only). The gains do not
(``C U = 0``), nor the forces' variance (``F`` vanishes on ``U``). The bands of ``w`` are
therefore given relative to the start (``x_1 = 0``, the vehicle at rest), and relative to the
chord of :func:`vbi.profiles.remove_chord` by :mod:`vbi.identification.posterior`.

Start. The rigid-body part starts at ``u_1 = 0`` (the reference of ``w``); the observable
part at ``z_1 ~ N(0, σ² P_∞)``, ``P_∞`` the stationary predicted covariance of the filter (the
solution of its algebraic Riccati equation): the record is read as a window of a longer drive
whose state before the first sample is known as well as a long-running filter would know it.
This makes the filter stationary from the first sample. Starting from a known state instead
(``P_1 = 0``) is exact for a vehicle at rest but not cheaper to get right: the lightly damped
body modes (``|μ| ≈ 0.9996`` a step at 1 kHz) make the Riccati recursion converge over more
steps than a record holds.

Algorithm: the stationary Kalman filter and the smoothers of Durbin & Koopman (2012, §4.3–4.5)
with ``σ² = 1`` (means do not depend on σ², covariances scale with it), batched over λ; the
mean recursions run as LTI recursions in compiled code (:func:`vbi._lti.stationary_recursion`)
and the smoothed covariance is one cumulative sum (:func:`_reduction`). The likelihood needs
only the innovations: :func:`log_likelihoods` solves ``P_∞`` of every (model, λ) pair in one
batched doubling (:func:`_doubling`) and forms the innovations of all pairs at once as the
output of LTI systems driven by the shared data (:func:`vbi._lti.stationary_response`, or the
compiled loop of :mod:`~vbi.identification._road_kernels` when
:func:`vbi.identification._kernels.enabled`), without the predicted means. The posterior
draws step all draws together (:func:`vbi._lti.stepped_response`, or the compiled kernel in
blocks of draws) and carry only the outputs that the next pass reads and the rows asked for
(:func:`posterior_draws`). The initial-state options of :func:`vbi.identify` do not change
this prior.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from vbi import _checks, _lti
from vbi.errors import ParameterError, SolverError
from vbi.identification import _kernels, _parallel, _road_kernels, registry
from vbi.identification.registry import Estimate, LamChoice, Problem
from vbi.profiles import ISO8608_CLASSES, ISO8608_REFERENCE_FREQUENCY
from vbi.seeds import derived_seed
from vbi.vehicle import Vehicle

__all__ = [
    "RoadModel",
    "RoadPosterior",
    "Roughness",
    "choose",
    "covariance_square_root",
    "estimate",
    "log_likelihood",
    "log_likelihoods",
    "posterior_draws",
    "roughness",
    "road_model",
    "sensor_matrix_of",
    "smooth",
]

#: Posterior draws to ask for (:data:`vbi.identification.registry.DEFAULT_DRAWS`; the std of
#: ``w`` from them has a relative standard error of ``1/√(2 (n − 1))`` ≈ 5 %).
DEFAULT_DRAWS = registry.DEFAULT_DRAWS
#: Points per decade of λ of the fine grid on which the roughness interval is read.
_FINE_POINTS_PER_DECADE = 20
#: Half-width of that fine grid around the best λ of the coarse grid [decades].
_FINE_HALF_WIDTH = 1.5


@dataclass(frozen=True)
class RoadModel:
    """Discrete road-driven model of one vehicle and sensor layout (module docstring).

    Attributes
    ----------
    transition : ndarray, shape (n, n)
        ``Φ = e^{A h}``, ``n = 2 n_dof + n_axles``, state ``{y, ẏ, w}``.
    process : ndarray, shape (n, n) [s]
        ``Q_h``: covariance of ``η_j`` per unit road intensity ``q v`` [m²/s].
    observation : ndarray, shape (n_sensors, n)
        ``C``.
    observable_basis, rigid_basis : ndarray, shape (n, n_z), (n, n_u)
        Orthonormal ``V`` and ``U`` with ``x = V z + U u``; ``U`` spans the rigid-body
        positions on a shifted road (module docstring), ``Φ U = U``, ``C U = 0``.
    force_rows : ndarray, shape (n_axles, n) [N per state unit]
        ``F = K_t (Lᵀ y − w)``.
    displacement_rows : ndarray, shape (n_axles, n)
        ``w``: selects the contact displacement under each wheel.
    time_step : float [s]
    speed : float [m/s]
    reference_stiffness : float [N/m]
        ``k_ref``, the rms contact stiffness of the λ scale.
    n_dof : int
    """

    transition: np.ndarray
    process: np.ndarray
    observation: np.ndarray
    force_rows: np.ndarray
    displacement_rows: np.ndarray
    time_step: float
    speed: float
    reference_stiffness: float
    n_dof: int
    observable_basis: np.ndarray
    rigid_basis: np.ndarray

    @property
    def observable(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(T_z, C_z, Q_z) = (Vᵀ Φ V, C V, Vᵀ Q_h V)``: the model of ``z = Vᵀ x`` alone
        (``Vᵀ Φ U = 0``, so ``z`` is Markov on its own and carries all the data)."""
        V = self.observable_basis
        return V.T @ self.transition @ V, self.observation @ V, V.T @ self.process @ V

    @property
    def n_state(self) -> int:
        """Length of the state ``{y, ẏ, w}``."""
        return self.transition.shape[0]

    def roughness(self, lam: np.ndarray | float, noise_variance: np.ndarray | float) -> np.ndarray:
        """``G_d(n0) = σ² / (2π² n0² λ k_ref² v h)`` [m³] (module docstring)."""
        n0 = ISO8608_REFERENCE_FREQUENCY
        return np.asarray(noise_variance) / (
            2.0 * math.pi**2 * n0**2 * np.asarray(lam) * self.reference_stiffness**2
            * self.speed * self.time_step)

    def lam_of(self, roughness: float, noise_variance: float) -> float:
        """λ [(m/s²)² / N²] of a roughness ``G_d(n0)`` [m³] at noise variance σ²."""
        return float(self.roughness(1.0, noise_variance)) / roughness

    def process_scale(self, lam: np.ndarray) -> np.ndarray:
        """``q v / σ² = 1 / (λ k_ref² h)`` [1/s per (m/s²)²]: the factor of ``Q_h`` in the
        filter with σ² = 1 (module docstring)."""
        return 1.0 / (np.asarray(lam) * self.reference_stiffness**2 * self.time_step)


def road_model(vehicle: Vehicle, sensors: Sequence[str], fs: float, speed: float) -> RoadModel:
    """The road-driven model of ``vehicle`` measured by ``sensors`` at ``fs``, driven at ``speed``.

    Raises
    ------
    ParameterError
        If a contact element is damped (``ẇ`` is white noise, so a damped tyre's force has
        no finite variance under this prior), or on bad ``fs`` / ``speed`` / sensors.
    """
    fs = _checks.positive("fs", fs)
    sensors = vehicle.check_sensors(sensors)
    return _build(vehicle, vehicle.sensor_matrix(sensors), 1.0 / fs, speed)


def _build(vehicle: Vehicle, sensor_matrix: np.ndarray, h: float, speed: float) -> RoadModel:
    """:func:`road_model` from the sensor matrix ``S`` (``a = S ÿ``) and the step ``h`` [s]."""
    speed = _checks.positive("speed", speed)
    if np.any(vehicle.contact_damping != 0.0):
        raise ParameterError(
            f"the road prior needs undamped contact elements (tyres), but vehicle "
            f"{vehicle.name!r} has contact damping {vehicle.contact_damping.tolist()} N s/m: "
            "use method='smoother' or 'dp'")
    n, n_a = vehicle.n_dof, vehicle.n_axles
    mass_inverse = np.linalg.inv(vehicle.mass_matrix)
    L, k = vehicle.contact_matrix, vehicle.contact_stiffness
    size = 2 * n + n_a
    generator = np.zeros((size, size))
    generator[:n, n : 2 * n] = np.eye(n)  # ẏ
    generator[n : 2 * n, :n] = -mass_inverse @ vehicle.grounded_stiffness()  # −M⁻¹(K + L K_t Lᵀ)
    generator[n : 2 * n, n : 2 * n] = -mass_inverse @ vehicle.damping_matrix  # −M⁻¹ C
    generator[n : 2 * n, 2 * n :] = mass_inverse @ L * k  # M⁻¹ L K_t w
    noise_input = np.zeros((size, n_a))
    noise_input[2 * n :] = np.eye(n_a)  # dw = √(q v) dW
    transition, process = _lti.white_noise_response(generator, noise_input @ noise_input.T, h)
    observation = sensor_matrix @ generator[n : 2 * n]  # d = S ÿ
    force_rows = np.zeros((n_a, size))
    force_rows[:, :n] = k[:, None] * L.T  # Eq. (3): F = K_t (Lᵀ y − w)
    force_rows[:, 2 * n :] = -np.diag(k)
    displacement_rows = np.zeros((n_a, size))
    displacement_rows[:, 2 * n :] = np.eye(n_a)
    # rigid-body modes of the free vehicle (K_v φ = C_v φ = 0), standing on the road: y = φ,
    # ẏ = 0, w = Lᵀ φ (tyres undeflected): no acceleration, Φ-invariant
    modes = scipy.linalg.null_space(np.vstack([vehicle.stiffness_matrix,
                                               vehicle.damping_matrix]), rcond=1e-12)
    rigid = np.zeros((size, modes.shape[1]))
    rigid[:n] = modes
    rigid[2 * n :] = L.T @ modes
    rigid = scipy.linalg.orth(rigid) if modes.shape[1] else rigid
    observable = scipy.linalg.null_space(rigid.T) if modes.shape[1] else np.eye(size)
    return RoadModel(transition=transition, process=process, observation=observation,
                     force_rows=force_rows, displacement_rows=displacement_rows,
                     time_step=h, speed=speed,
                     reference_stiffness=float(np.sqrt(np.mean(k**2))), n_dof=n,
                     observable_basis=observable, rigid_basis=rigid)


@dataclass(frozen=True)
class _Gains:
    """Filter quantities of ``z`` for steps ``0 .. first`` (``first`` onward: stationary),
    batched over λ (σ² = 1)."""

    predicted: np.ndarray  # P_j, (n_steps, n_lam, n_z, n_z)
    innovation_inverse: np.ndarray  # F_j⁻¹, (n_steps, n_lam, m, m)
    gain: np.ndarray  # K_j, (n_steps, n_lam, n_z, m)
    closed: np.ndarray  # L_j, (n_steps, n_lam, n_z, n_z)
    log_det: np.ndarray  # log det F_j, (n_steps, n_lam)
    scale: np.ndarray  # q v / σ², (n_lam,)
    first: int

    def index(self, n_samples: int) -> np.ndarray:
        return np.minimum(np.arange(n_samples), self.first)


def _scale(model: RoadModel, lam: np.ndarray) -> np.ndarray:
    """The factor of the process covariance at each λ with σ² = 1 (``model.process_scale``).

    The filter and smoothers below read only ``observable``, ``transition``, ``process``,
    ``observation``, ``observable_basis``, ``rigid_basis``, ``time_step`` and
    ``process_scale`` of the model, so they serve any linear Gaussian model of that form
    (the latent-force prior, :mod:`vbi.identification.latent`, too).
    """
    return model.process_scale(lam)


def _rigid_path(model: RoadModel, increment: np.ndarray) -> np.ndarray:
    """``u_1 .. u_N`` from ``u_1 = 0`` and ``u_{j+1} = T_u u_j + f_j``, ``T_u = Uᵀ Φ U``.

    ``increment``: ``f_j``, shape (n_samples − 1, ..., n_u). Two forms of ``T_u`` occur: the
    identity (rigid positions on a shifted road, this module: a cumulative sum) and the Jordan
    block ``[[I, h I], [0, I]]`` of free rigid-body modes (positions and velocities, the
    latent-force prior: :func:`vbi._lti.double_integrator`, which checks the form).
    """
    U = model.rigid_basis
    rigid_transition = U.T @ model.transition @ U
    start = np.zeros(increment.shape[1:])
    if np.allclose(rigid_transition, np.eye(U.shape[1]), rtol=0.0, atol=1e-12):
        return np.concatenate([start[None], np.cumsum(increment, axis=0)])
    return _lti.double_integrator(rigid_transition, increment, start, model.time_step)


def _gains(model: RoadModel, lam: np.ndarray, n_samples: int,
           predicted: np.ndarray | None = None) -> _Gains:
    """Stationary filter of ``z`` for each λ (σ² = 1), from ``z_1 ~ N(0, P_∞)``.

    ``P_∞`` solves the filter's algebraic Riccati equation
    ``P = T P Tᵀ − T P Cᵀ (C P Cᵀ + I)⁻¹ C P Tᵀ + Q_z q v / σ²``; then ``F = C P Cᵀ + I``,
    ``K = T P Cᵀ F⁻¹``, ``L = T − K C`` hold at every step (the module docstring says why the
    start is ``P_∞``). ``predicted``: ``P_∞`` for each λ, shape (n_lam, n_z, n_z), when it is
    known already (:func:`stationary_covariances` otherwise).
    """
    T, Cm, _ = model.observable
    if predicted is None:
        predicted = stationary_covariances(model, lam)
    F_inv, K, L, log_det = _filter_matrices(T, Cm, predicted)
    return _Gains(predicted[None], F_inv[None], K[None], L[None], log_det[None],
                  _scale(model, lam), 0)


def _filter_matrices(T: np.ndarray, Cm: np.ndarray, predicted: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``F⁻¹``, ``K``, ``L`` and ``log det F`` of the stationary filter for a batch of ``P_∞``
    (shape (n_batch, n_z, n_z); ``T``, ``C`` shared or one per batch entry), as in
    :func:`_gains`."""
    F = Cm @ predicted @ np.swapaxes(Cm, -1, -2) + np.eye(Cm.shape[-2])
    F_inv = np.linalg.inv(F)
    F_inv = 0.5 * (F_inv + np.swapaxes(F_inv, 1, 2))
    K = T @ predicted @ np.swapaxes(Cm, -1, -2) @ F_inv
    L = T - K @ Cm
    return F_inv, K, L, np.linalg.slogdet(F)[1]


def stationary_covariance(model: RoadModel, lam: float) -> np.ndarray:
    """``P_∞`` of the observable part for one λ, σ² = 1 (see :func:`_gains`); (n_z, n_z)."""
    return stationary_covariances(model, np.array([float(lam)]))[0]


#: Iterations of the doubling algorithm before the per-λ fallback (it converges
#: quadratically: 10–30 iterations for the vehicles of vbi).
_DOUBLING_ITERATIONS = 60
#: Steps of the matrix powers of :func:`_projected_variances` held at a time.
_POWER_BLOCK = 4096
#: Bytes of innovations (n_samples × pairs × sensors) that the numpy path of the likelihoods
#: holds at a time: the (model, λ) pairs are taken in batches of that size, so that the 533
#: pairs of the latent-force rules stay within a bounded memory per sample on long records.
_INNOVATION_CHUNK_BYTES = 32 * 2**20
#: Floor of the profiled noise variance σ̂² [(m/s²)²]: the smallest normal float, reached only by
#: a record of exact zeros (σ̂² = 0 would make the likelihood infinite).
_SMALLEST_VARIANCE = float(np.finfo(float).tiny)
#: Relative residual of the Riccati equation below which a doubling solution is accepted
#: (the residual of scipy's Schur-method solution is ≈ 1e-13 for these models).
_RICCATI_RESIDUAL = 1e-11


def stationary_covariances(model: RoadModel, lam: np.ndarray) -> np.ndarray:
    """``P_∞`` for every λ of a grid, σ² = 1, shape (n_lam, n_z, n_z).

    The structure-preserving doubling algorithm (:func:`_doubling`), batched over λ.
    """
    T, Cm, Qz = model.observable
    process = Qz[None] * _scale(model, np.asarray(lam, dtype=float))[:, None, None]
    return _doubling(T, Cm, process)


def _doubling(T: np.ndarray, Cm: np.ndarray, process: np.ndarray) -> np.ndarray:
    """``P_∞`` of ``P = T P Tᵀ − T P Cᵀ (C P Cᵀ + I)⁻¹ C P Tᵀ + Q`` for a batch of ``Q``
    (shape (n_batch, n, n)), with ``T`` (n, n) and ``C`` (m, n) shared or one per batch entry
    ((n_batch, n, n), (n_batch, m, n)).

    The structure-preserving doubling algorithm (Chu, Fan & Lin 2005, Linear Algebra Appl.
    396, Alg. SDA for the DARE): with ``A_0 = Tᵀ``, ``G_0 = Cᵀ C`` and ``H_0 = Q``,
    ``W = I + G_k H_k``,

        A_{k+1} = A_k W⁻¹ A_k,  G_{k+1} = G_k + A_k W⁻¹ G_k A_kᵀ,  H_{k+1} = H_k + A_kᵀ H_k W⁻¹ A_k

    and ``H_k → P_∞`` quadratically. Each batch entry stops at its own convergence
    (``|H_{k+1} − H_k| <= 1e-15 max |H_{k+1}|``) and leaves the batch, so that an entry's
    solution does not depend on the others batched with it (several models' λ grids solved in
    one call give each model's own solution). An entry whose solution leaves a relative
    Riccati residual above :data:`_RICCATI_RESIDUAL` (stiff process covariances, as the road
    prior's) is solved by ``scipy.linalg.solve_discrete_are`` instead.
    """
    n_batch, n = process.shape[0], process.shape[-1]
    T = np.broadcast_to(T, (n_batch, n, n))
    Cm = np.broadcast_to(Cm, (n_batch, *Cm.shape[-2:]))
    A = np.swapaxes(T, 1, 2).copy()
    G = np.swapaxes(Cm, 1, 2) @ Cm
    H = process.copy()
    P = np.empty_like(H)
    active = np.arange(n_batch)  # entries still iterating
    identity = np.eye(n)
    with np.errstate(all="ignore"):  # a diverging entry is caught by the residual below
        for _ in range(_DOUBLING_ITERATIONS):
            W = identity + G @ H
            WA, WG = np.linalg.solve(W, A), np.linalg.solve(W, G)
            update = np.swapaxes(A, 1, 2) @ H @ WA
            H = H + update
            G = G + A @ WG @ np.swapaxes(A, 1, 2)
            A = A @ WA
            done = np.all(np.abs(update) <= 1e-15 * np.abs(H).max(axis=(1, 2), keepdims=True),
                          axis=(1, 2))
            P[active[done]] = H[done]
            if done.all():
                break
            if done.any():
                active, A, G, H = active[~done], A[~done], G[~done], H[~done]
        else:
            P[active] = H  # not converged within the iterations: left to the residual test
        P = 0.5 * (P + np.swapaxes(P, 1, 2))
        F = Cm @ P @ np.swapaxes(Cm, 1, 2) + np.eye(Cm.shape[1])
        TPC = T @ P @ np.swapaxes(Cm, 1, 2)
        residual = (T @ P @ np.swapaxes(T, 1, 2)
                    - TPC @ np.linalg.solve(F, np.swapaxes(TPC, 1, 2)) + process - P)
        relative = np.abs(residual).max(axis=(1, 2)) / np.abs(P).max(axis=(1, 2))
    failed = np.flatnonzero(~(relative <= _RICCATI_RESIDUAL))
    for index in failed:
        try:
            solution = scipy.linalg.solve_discrete_are(T[index].T, Cm[index].T, process[index],
                                                       np.eye(Cm.shape[1]))
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise SolverError(
                f"the stationary Riccati equation of the prior (P_∞) has no accurate solution: "
                f"the doubling left a relative residual above {_RICCATI_RESIDUAL:.0e} for "
                f"{failed.size} of its {n_batch} (model, λ) pairs (up to "
                f"{np.nanmax(relative[failed]):.1e}), and scipy.linalg.solve_discrete_are "
                f"failed on one of them ({exc}). This happens with states that the sensors "
                "hardly observe (slow, lightly damped modes of a large vehicle); the random-walk "
                "prior (lam='gcv' or 'ml', method 'dp' or 'smoother') does not need P_∞"
            ) from exc
        P[index] = 0.5 * (solution + solution.T)
    return P


def _filter(gains: _Gains, model: RoadModel, data: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Predicted means ``a_j`` of ``z`` and innovations ``v_j`` from ``a_1 = 0``.

    ``data``: shape (n_samples, n_rhs, m); returns (n_samples, n_lam, n_rhs, n_z | m).
    """
    T, Cm, _ = model.observable
    n_samples, n_rhs = data.shape[:2]
    n_lam = gains.predicted.shape[1]
    a = np.zeros((n_samples, n_lam, n_rhs, T.shape[0]))
    first = gains.first
    for j in range(min(first, n_samples - 1)):  # a_{j+1} = T a_j + K_j (d_j − C a_j)
        v = data[j][None] - a[j] @ Cm.T
        a[j + 1] = a[j] @ T.T + np.einsum("lzm,lrm->lrz", gains.gain[j], v)
    if first < n_samples - 1:  # stationary: a_{j+1} = L a_j + K d_j
        forcing = np.einsum("lzm,jrm->jlrz", gains.gain[first], data[first:-1])
        a[first + 1:] = _lti.stationary_recursion(gains.closed[first], forcing, a[first])
    return a, data[:, None] - a @ Cm.T


def _cumulants(gains: _Gains, model: RoadModel, v: np.ndarray) -> np.ndarray:
    """``r[j] = Cᵀ F_j⁻¹ v_j + L_jᵀ r[j+1]``, ``r[N] = 0`` (D&K's ``r_{j−1}``); shape of ``a``."""
    _, Cm, _ = model.observable
    n_samples = v.shape[0]
    first = gains.first
    weighted = np.einsum("jlmn,jlrn->jlrm", gains.innovation_inverse[gains.index(n_samples)],
                         v) @ Cm
    r = np.empty(weighted.shape)
    later = np.zeros(weighted.shape[1:])
    stop = n_samples
    if first < n_samples - 1:
        closed_t = np.swapaxes(gains.closed[first], 1, 2)
        r[first:] = _lti.stationary_recursion(closed_t, weighted[first:][::-1], later)[::-1]
        later, stop = r[first], first
    for j in range(stop - 1, -1, -1):
        later = weighted[j] + np.einsum("lzy,lrz->lry", gains.closed[j], later)
        r[j] = later
    return r


def _smoothed(gains: _Gains, model: RoadModel, a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Posterior means of the full state ``x = V z + U u`` (shape (n_samples, n_lam, n_rhs, n)).

    ``ẑ_j = a_j + P_j r_{j−1}`` (D&K §4.4.2); ``u`` from ``u_1 = 0`` and
    ``u_{j+1} = T_u u_j + Uᵀ Φ V z_j + Uᵀ η_j`` (:func:`_rigid_path`):
    ``E[Uᵀ η_j | d] = Uᵀ Q_h V r_j q v / σ²`` (the smoothed disturbance
    ``E[Vᵀ η_j | d] = Q_z r_j``, D&K §4.5.3, regressed on, as the data see ``η`` only through
    ``Vᵀ η``).
    """
    r = _cumulants(gains, model, v)
    z = a + r @ gains.predicted[0][None]  # P_j = P_∞ (symmetric) at every step: first = 0
    V, U = model.observable_basis, model.rigid_basis
    states = z @ V.T
    if U.shape[1]:
        coupling = U.T @ model.transition @ V  # Uᵀ Φ V
        noise = U.T @ model.process @ V  # Uᵀ Q_h V
        increment = z[:-1] @ coupling.T
        increment += gains.scale[None, :, None, None] * (r[1:] @ noise.T)
        states = states + _rigid_path(model, increment) @ U.T
    return states


def _reduction(gains: _Gains, model: RoadModel, n_samples: int) -> np.ndarray:
    """``P N_{j−1} P`` for every sample of the first λ, shape (n_samples, n_z, n_z).

    With stationary gains ``N_{j−1} = Σ_{k=0}^{N−1−j} (Lᵀ)^k Cᵀ F⁻¹ C L^k`` (the backward
    recursion ``N_{j−1} = Cᵀ F⁻¹ C + Lᵀ N_j L`` from ``N_N = 0`` unrolled), so
    ``P N_{j−1} P = Σ_{k<N−j} G_kᵀ F⁻¹ G_k`` with ``G_k = C L^k P``: one cumulative sum.
    """
    _, Cm, _ = model.observable
    P, L, F_inv = gains.predicted[0, 0], gains.closed[0, 0], gains.innovation_inverse[0, 0]
    m = Cm.shape[0]
    # rows of H_k = C L^k: h_kᵀ = Lᵀ h_{k−1}ᵀ, an LTI recursion without forcing
    H = np.empty((n_samples, m, P.shape[0]))
    H[0] = Cm
    if n_samples > 1:
        H[1:] = _lti.stationary_recursion(L.T[None], np.zeros((n_samples - 1, 1, m, P.shape[0])),
                                          Cm[None])[:, 0]
    G = H @ P  # G_k = C L^k P
    terms = np.swapaxes(G, 1, 2) @ F_inv @ G
    cumulative = np.cumsum(terms, axis=0)  # S_K = Σ_{k<K}, at K − 1
    return cumulative[::-1]  # sample j takes S_{N−j}


def _projected_variances(gains: _Gains, model: RoadModel, maps: np.ndarray,
                         n_samples: int) -> np.ndarray:
    """``diag(A V_j Aᵀ)`` of the first λ for every sample, σ² = 1, shape (n_samples, k):
    the posterior variances of ``A z_j`` for the rows ``A`` (k, n_z) (e.g. the forces), without
    the covariances ``V_j = P − P N_{j−1} P`` themselves (n_z² numbers per sample).

    As in :func:`_reduction`, ``a P N_{j−1} P aᵀ = Σ_{k<N−j} w_kᵀ F⁻¹ w_k`` with
    ``w_k = C u_k``, ``u_k = L^k P aᵀ``: one cumulative sum of k numbers per sample. The
    ``u_k`` are stepped in blocks of :data:`_POWER_BLOCK` (:func:`vbi._lti.stationary_recursion`
    within a block, its last state carried to the next), so that only the k terms per sample
    are kept.
    """
    _, Cm, _ = model.observable
    P, F_inv, L = gains.predicted[0, 0], gains.innovation_inverse[0, 0], gains.closed[0, 0]
    k, n_z = maps.shape
    terms = np.empty((n_samples, k))
    u = (P @ maps.T).T  # u_0, one row per map: (k, n_z)
    for first in range(0, n_samples, _POWER_BLOCK):
        count = min(_POWER_BLOCK, n_samples - first)
        states = np.empty((count, k, n_z))
        states[0] = u
        if count > 1:  # u_{i+1} = L u_i
            states[1:] = _lti.stationary_recursion(L[None], np.zeros((count - 1, 1, k, n_z)),
                                                   u[None])[:, 0]
        w = states @ Cm.T  # (count, k, m)
        terms[first:first + count] = np.einsum("jkm,mn,jkn->jk", w, F_inv, w)
        u = states[-1] @ L.T
    cumulative = np.cumsum(terms, axis=0)[::-1]  # sample j takes S_{N−j}
    return np.einsum("ka,ab,kb->k", maps, P, maps)[None] - cumulative


def log_likelihood(model: RoadModel, data: np.ndarray, lam_grid: np.ndarray,
                   noise_variance: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Log marginal likelihood ``log p(d | λ, σ²)`` on a grid, and σ² at each λ.

    ``log p = −½ [N m log 2πσ² + Σ log det F_j + Σ v_jᵀ F_j⁻¹ v_j / σ²]`` (prediction-error
    decomposition, D&K §7.2); σ² profiled out (``σ̂² = Σ vᵀF⁻¹v / (N m)``) unless given.

    Parameters
    ----------
    model : RoadModel
    data : ndarray, shape (n_samples, n_sensors) [m/s²]
    lam_grid : ndarray, shape (n_lam,) [(m/s²)² / N²]
    noise_variance : float, optional [(m/s²)²]

    Returns
    -------
    log_likelihood : ndarray, shape (n_lam,)
    noise_variance : ndarray, shape (n_lam,) [(m/s²)²]
    """
    value, sigma2 = log_likelihoods([model], data, lam_grid, noise_variance)
    return value[0], sigma2[0]


def log_likelihoods(models: Sequence[RoadModel], data: np.ndarray, lam_grid: np.ndarray,
                    noise_variance: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`log_likelihood` of several models of one state size on one λ grid at once.

    Only the innovations are formed: with stationary gains ``v_j = d_j − C a_j`` and
    ``a_{j+1} = L a_j + K d_j`` from ``a_1 = 0``, so ``C a_j`` is the output of an LTI system
    driven by the data, the same input for every (model, λ) pair
    (:func:`vbi._lti.stationary_response`); the predicted means themselves are not stored.

    Parameters
    ----------
    models : sequence of RoadModel (or any model of its form, e.g. the latent-force models)
    data : ndarray, shape (n_samples, n_sensors) [m/s²]
    lam_grid : ndarray, shape (n_lam,) [(m/s²)² / N²]
    noise_variance : float, optional [(m/s²)²]

    Returns
    -------
    log_likelihood, noise_variance : ndarray, shape (n_models, n_lam)
    """
    values, sigma2, _ = _log_likelihoods(models, data, lam_grid, noise_variance)
    return values, sigma2


def _pair_covariances(models: Sequence[RoadModel], lam: np.ndarray) -> np.ndarray:
    """``P_∞`` of every (model, λ) pair in one batched :func:`_doubling`, shape
    (n_models, n_lam, n_z, n_z); each pair's solution is that of
    :func:`stationary_covariances` for its model."""
    observables = [model.observable for model in models]
    n_lam = lam.size
    T = np.repeat(np.stack([each[0] for each in observables]), n_lam, axis=0)
    Cm = np.repeat(np.stack([each[1] for each in observables]), n_lam, axis=0)
    process = np.concatenate([each[2][None] * _scale(model, lam)[:, None, None]
                              for model, each in zip(models, observables, strict=True)])
    P = _doubling(T, Cm, process)
    return P.reshape(len(models), n_lam, *P.shape[1:])


#: Fewest (model, λ) pairs a thread's group of innovations holds (:func:`_log_likelihoods`):
#: the kernel's loops over the pairs run short for a few. With groups of 4 or more,
#: ``matern-tail-ml`` (whose searches add calls of 6 to 13 pairs) ran slower in two threads
#: than in one (session 15, settings alternated as in ``benchmarks/bench_threads.py``); the
#: Matérn rule's 533 pairs split.
_PARALLEL_PAIRS = 32


def _log_likelihoods(models: Sequence[RoadModel], data: np.ndarray, lam_grid: np.ndarray,
                     noise_variance: float | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`log_likelihoods`, and ``P_∞`` of each pair, shape (n_models, n_lam, n_z, n_z).

    Compiled, the innovations of the pairs run in contiguous groups, one per thread
    (:mod:`vbi.identification._parallel`; each pair's sum is the one it has alone)."""
    lam = np.asarray(lam_grid, dtype=float)
    n_samples = data.shape[0]
    predicted = _pair_covariances(models, lam)
    observables = [model.observable for model in models]
    T = np.repeat(np.stack([each[0] for each in observables]), lam.size, axis=0)
    observation = np.repeat(np.stack([each[1] for each in observables]), lam.size, axis=0)
    inverse, gain, closed, log_det = _filter_matrices(
        T, observation, predicted.reshape(-1, *predicted.shape[2:]))
    if _kernels.enabled():
        kernel = _road_kernels.kernel("innovation_quadratics")
        records = np.ascontiguousarray(data, dtype=float)
        quadratic = np.concatenate(_parallel.ordered_map(
            lambda pairs: kernel(closed[pairs], gain[pairs], observation[pairs], inverse[pairs],
                                 records),
            _parallel.split(closed.shape[0], minimum=_PARALLEL_PAIRS)))
    else:  # the innovations of a bounded number of pairs at a time
        n_pairs, m = closed.shape[0], data.shape[1]
        size = max(1, _INNOVATION_CHUNK_BYTES // (8 * n_samples * m))
        quadratic = np.empty(n_pairs)
        for start in range(0, n_pairs, size):
            pairs = slice(start, start + size)
            innovations = np.broadcast_to(
                data[:, None], (n_samples, closed[pairs].shape[0], m)).copy()
            if n_samples > 1:  # v_j = d_j − C a_j, C a_1 = 0
                innovations[1:] -= _lti.stationary_response(closed[pairs], gain[pairs],
                                                            data[:-1], observation[pairs])
            # Σ_j v_jᵀ F⁻¹ v_j = Σ_mn F⁻¹_mn Σ_j v_jm v_jn
            quadratic[pairs] = np.einsum("bmn,jbm,jbn->b", inverse[pairs], innovations,
                                         innovations, optimize=True)
    n = data.size
    # σ̂² floored at the smallest normal float: an all-zero record (a flat road, noise scaled
    # to no signal) has σ̂² = 0, and its likelihood then ranks the pairs by log det F alone
    sigma2 = (np.maximum(quadratic / n, _SMALLEST_VARIANCE) if noise_variance is None
              else np.full(quadratic.size, noise_variance))
    value = -0.5 * (n * np.log(2.0 * np.pi * sigma2) + n_samples * log_det + quadratic / sigma2)
    shape = (len(models), lam.size)
    return value.reshape(shape), sigma2.reshape(shape), predicted


@dataclass(frozen=True)
class RoadPosterior:
    """Posterior under the road prior for one λ.

    Attributes
    ----------
    lam : float [(m/s²)² / N²]
    states : ndarray, shape (n_samples, n_state)
        Posterior mean of ``{y, ẏ, w}``.
    observable_covariance : ndarray, shape (n_samples, n_z, n_z), or None
        Posterior covariance of each ``z_j = Vᵀ x_j`` (σ² included); the forces are maps of
        ``z`` (``F U = 0``). That of ``u`` (and so of ``w``) comes from
        :func:`posterior_draws`. None when only ``variances`` were asked for.
    variances : ndarray, shape (n_samples, k), or None
        Posterior variances of the rows ``A z_j`` asked for (σ² included), or None.
    noise_variance : float [(m/s²)²]
        Given, or the maximum-likelihood ``σ̂²``.
    log_likelihood : float
    """

    lam: float
    states: np.ndarray
    observable_covariance: np.ndarray | None
    noise_variance: float
    log_likelihood: float
    variances: np.ndarray | None = None


def covariance_square_root(covariance: np.ndarray) -> np.ndarray:
    """``R`` with ``R Rᵀ = covariance`` for a symmetric PSD matrix (eigenvalues below 0 from
    rounding set to 0).

    The matrix is scaled to unit diagonal first, ``covariance = D C D`` with
    ``D = diag(√c_ii)``, and ``R = D E diag(√μ)`` from ``C = E diag(μ) Eᵀ``: the process
    covariances span many orders of magnitude between states (displacements against force
    rates), and an eigendecomposition of the unscaled matrix would give the small ones an
    error of rounding times the largest.
    """
    scale = np.sqrt(np.maximum(np.diag(covariance), 0.0))
    scale = np.where(scale > 0.0, scale, 1.0)
    mu, vectors = np.linalg.eigh(covariance / np.outer(scale, scale))
    return scale[:, None] * vectors * np.sqrt(np.maximum(mu, 0.0))


def posterior_draws(model: RoadModel, data: np.ndarray, lam: float, noise_variance: float,
                    n_draws: int, seed: int | np.random.Generator | None,
                    rows: np.ndarray | None = None) -> np.ndarray:
    """Draws of ``x_1 .. x_N`` (or of ``R x_1 .. R x_N``) from the posterior: the simulation
    smoother of Durbin & Koopman (2002, Biometrika 89, §2.3).

    Draw ``x⁺`` and ``d⁺`` from the model itself (``z⁺_1 ~ N(0, σ² P_∞)``, ``u⁺_1 = 0``),
    smooth ``d⁺`` with the same filter, and return ``x̂ + x⁺ − x̂⁺``: the posterior mean plus
    an error with the posterior covariance, using only mean smoothing (one right-hand side
    per draw). Only the outputs ``R x`` are carried through the smoother (``R z`` and ``R u``
    separately: ``x = V z + U u``), never the full states of every draw.

    Parameters
    ----------
    model : RoadModel
    data : ndarray, shape (n_samples, n_sensors) [m/s²]
    lam : float [(m/s²)² / N²]
    noise_variance : float [(m/s²)²]
    n_draws : int
    seed : int, Generator or None
    rows : ndarray, shape (k, n_state), optional
        ``R``: draw ``R x`` only (e.g. ``model.displacement_rows``); default the identity.

    Returns
    -------
    ndarray, shape (n_draws, n_samples, k)
        ``k = n_state`` without ``rows``.
    """
    return _posterior_draws(model, data, lam, noise_variance, n_draws, seed, rows)


def _posterior_draws(model: RoadModel, data: np.ndarray, lam: float, noise_variance: float,
                     n_draws: int, seed: int | np.random.Generator | None,
                     rows: np.ndarray | None = None,
                     predicted: np.ndarray | None = None) -> np.ndarray:
    """:func:`posterior_draws`, with ``P_∞`` at λ (n_z, n_z) when it is known already."""
    n_draws = _checks.positive_int("n_draws", n_draws)
    sigma2 = _checks.positive("noise_variance", noise_variance)
    rows = np.eye(model.n_state) if rows is None else np.atleast_2d(np.asarray(rows, float))
    if rows.ndim != 2 or rows.shape[1] != model.n_state:
        raise ParameterError(f"rows must have shape (k, {model.n_state}), got {rows.shape}")
    rng = np.random.default_rng(seed)
    n_samples, m = data.shape
    gains = _gains(model, np.array([float(lam)]), n_samples,
                   None if predicted is None else predicted[None])
    # x⁺_{j+1} = Φ x⁺_j + η_j, η_j ~ N(0, σ² (q v / σ²) Q_h); Q_h = E diag(μ) Eᵀ (PSD)
    factor = covariance_square_root(model.process * sigma2 * gains.scale[0])
    # in (z, u): z⁺_{j+1} = T_z z⁺_j + Vᵀ η_j and u⁺_{j+1} = T_u u⁺_j + Uᵀ Φ V z⁺_j + Uᵀ η_j,
    # stepped together (:func:`_joint_transition`; Φ itself has the repeated eigenvalue 1 of
    # the random walks, whose modal form is ill-conditioned)
    V, U = model.observable_basis, model.rigid_basis
    n_z = V.shape[1]
    normals = rng.standard_normal((n_samples - 1, n_draws, model.n_state))  # η_j = W ξ_j
    start = np.zeros((n_draws, model.n_state))
    start[:, :n_z] = rng.standard_normal((n_draws, n_z)) @ covariance_square_root(
        sigma2 * gains.predicted[0, 0]).T
    maps = np.vstack([model.observation, rows])  # [C; R]: the data and the drawn outputs
    if _kernels.enabled():
        return _compiled_draws(model, gains, data, sigma2, rng, factor, rows, maps, normals,
                               start)
    simulated_rows = np.hstack([maps @ V, maps @ U])  # [d⁺; R x⁺] of (z⁺, u⁺)
    simulated = np.empty((n_samples, n_draws, maps.shape[0]))  # (n_samples, n_draws, m + k)
    simulated[0] = start @ simulated_rows.T
    simulated[1:] = _lti.stepped_response(_joint_transition(model), normals, start,
                                          simulated_rows,  # {Vᵀ η_j, Uᵀ η_j}
                                          input_matrix=np.hstack([V, U]).T @ factor)
    del normals
    noise = np.sqrt(sigma2) * rng.standard_normal((n_samples, n_draws, m))
    # the smoother is linear in the data (a_1 = 0, u_1 = 0): x̂ − x̂⁺ = x̂(d − d⁺)
    difference = data[:, None] - (simulated[..., :m] + noise)
    draws = simulated[..., m:] + _smoothed_rows(gains, model, difference, rows)
    return np.ascontiguousarray(np.swapaxes(draws, 0, 1))


def _compiled_draws(model: RoadModel, gains: _Gains, data: np.ndarray, sigma2: float,
                    rng: np.random.Generator, factor: np.ndarray, rows: np.ndarray,
                    maps: np.ndarray, normals: np.ndarray, start: np.ndarray) -> np.ndarray:
    """:func:`posterior_draws` from ``normals`` and ``start`` by the compiled simulation
    smoother (:func:`vbi.identification._road_kernels.draw_outputs`); the noise is drawn
    last, as on the numpy path."""
    n_samples, m = data.shape
    V, U = model.observable_basis, model.rigid_basis
    noise = np.sqrt(sigma2) * rng.standard_normal((n_samples, normals.shape[1], m))
    basis = np.hstack([V, U])
    P = gains.predicted[0, 0]
    outputs = np.vstack([rows @ V, U.T @ model.transition @ V])
    draws = _road_kernels.kernel("draw_outputs")(
        normals, start, noise, np.ascontiguousarray(data, dtype=float), _joint_transition(model),
        basis.T @ factor, maps @ basis, gains.closed[0, 0],
        gains.gain[0, 0], model.observable[1], gains.innovation_inverse[0, 0] @ model.observable[1],
        outputs, outputs @ P, gains.scale[0] * (U.T @ model.process @ V), _rigid_transition(model),
        rows @ U)
    return np.ascontiguousarray(np.transpose(draws, (2, 0, 1)))


def _joint_transition(model: RoadModel) -> np.ndarray:
    """The transition of ``(z, u)``: ``[[T_z, 0], [Uᵀ Φ V, T_u]]`` (``Vᵀ Φ U = 0``), with
    ``T_u`` in its exact form (:func:`_rigid_transition`)."""
    V, U = model.observable_basis, model.rigid_basis
    n_z = V.shape[1]
    joint = np.zeros((model.n_state, model.n_state))
    joint[:n_z, :n_z] = model.observable[0]
    joint[n_z:, :n_z] = U.T @ model.transition @ V
    joint[n_z:, n_z:] = _rigid_transition(model)
    return joint


def _rigid_transition(model: RoadModel) -> np.ndarray:
    """``T_u = Uᵀ Φ U`` in the exact form that :func:`_rigid_path` assumes: the identity or
    the Jordan block ``[[I, h I], [0, I]]`` (checked to 1e-12)."""
    U = model.rigid_basis
    rigid_transition = U.T @ model.transition @ U
    n_u = U.shape[1]
    identity = np.eye(n_u)
    if np.allclose(rigid_transition, identity, rtol=0.0, atol=1e-12):
        return identity
    k = n_u // 2
    jordan = identity.copy()
    jordan[:k, k:] = model.time_step * np.eye(k)
    if not np.allclose(rigid_transition, jordan, rtol=0.0, atol=1e-12):
        raise SolverError(
            "the rigid-body block of the transition matrix is neither I nor [[I, hI], [0, I]]; "
            "the vehicle's rigid-body modes are not free (check K_v and C_v)")
    return jordan


def _smoothed_rows(gains: _Gains, model: RoadModel, data: np.ndarray,
                   rows: np.ndarray) -> np.ndarray:
    """``R x̂_j`` of the posterior means for several right-hand sides at the first λ.

    As :func:`_filter` and :func:`_smoothed` (``ẑ_j = a_j + P r_{j−1}``, the rigid part as in
    :func:`_rigid_path`), stepped directly (:func:`vbi._lti.stepped_response`: hundreds of
    right-hand sides), carrying only the outputs that the next pass reads (``C a``, ``O a``;
    ``O P r``, the rigid increments; ``R U û``) instead of the states.
    ``data``: shape (n_samples, n_rhs, m); returns (n_samples, n_rhs, k).
    """
    T, Cm, _ = model.observable
    P, K, L = gains.predicted[0, 0], gains.gain[0, 0], gains.closed[0, 0]
    n_samples, n_rhs, m = data.shape
    V, U = model.observable_basis, model.rigid_basis
    n_k, n_u = rows.shape[0], U.shape[1]
    # O ẑ_j = O a_j + O P r[j] (P symmetric) for O = [R V; Uᵀ Φ V]: the rows drawn and the
    # rigid increments, without forming ẑ itself
    outputs = np.vstack([rows @ V, U.T @ model.transition @ V])
    # a_{j+1} = L a_j + K d_j from a_1 = 0: C a_j (the innovations) and O a_j
    filtered = np.empty((n_samples, n_rhs, m + outputs.shape[0]))
    filtered[0] = 0.0
    _lti.stepped_response(L, data[:-1], np.zeros(T.shape[0]), np.vstack([Cm, outputs]),
                          input_matrix=K, out=filtered[1:])
    v = data - filtered[..., :m]
    smoothed = filtered[..., m:]
    # r[j] = Cᵀ F⁻¹ v_j + Lᵀ r[j+1], r[N] = 0 (:func:`_cumulants`), backwards in time:
    # O P r[j] and the rigid increments' (q v / σ²) Uᵀ Q_h V r[j]
    n_o = outputs.shape[0]
    backward = np.empty((n_samples, n_rhs, n_o + n_u))
    _lti.stepped_response(L.T, v[::-1], np.zeros(T.shape[0]),
                          np.vstack([outputs @ P, gains.scale[0] * (U.T @ model.process @ V)]),
                          input_matrix=(gains.innovation_inverse[0, 0] @ Cm).T,
                          out=backward[::-1])
    del v
    smoothed += backward[..., :n_o]
    if n_u:  # û_{j+1} = T_u û_j + Uᵀ Φ V ẑ_j + (q v / σ²) Uᵀ Q_h V r[j+1], û_1 = 0
        increment = backward[1:, :, n_o:]
        increment += smoothed[:-1, :, n_k:]
        smoothed[1:, :, :n_k] += _lti.stepped_response(_rigid_transition(model), increment,
                                                       np.zeros(n_u), rows @ U)
    return smoothed[..., :n_k]


def smooth(model: RoadModel, data: np.ndarray, lam: float,
           noise_variance: float | None = None) -> RoadPosterior:
    """Posterior mean and covariance of ``{y, ẏ, w}`` for one λ (module docstring).

    ``V_j = P_j − P_j N_{j−1} P_j`` (D&K §4.4.3) for ``z``, times σ².

    Parameters
    ----------
    model : RoadModel
    data : ndarray, shape (n_samples, n_sensors) [m/s²]
    lam : float [(m/s²)² / N²]
    noise_variance : float, optional [(m/s²)²]
        σ²; default its maximum-likelihood value.
    """
    return _smooth(model, data, lam, noise_variance)


def _smooth(model: RoadModel, data: np.ndarray, lam: float, noise_variance: float | None = None,
            predicted: np.ndarray | None = None,
            variances_of: np.ndarray | None = None) -> RoadPosterior:
    """:func:`smooth`, with ``P_∞`` at λ (n_z, n_z) when it is known already; with
    ``variances_of`` (rows ``A``, (k, n_z)) only the posterior variances of ``A z_j``
    (:func:`_projected_variances`: k numbers per sample kept instead of the n_z² of the
    covariances, so that long records stay within a bounded memory per sample)."""
    data = _checks.finite_array("data", data, ndim=2)
    if data.shape[1] != model.observation.shape[0]:
        raise ParameterError(
            f"data must have {model.observation.shape[0]} columns (sensors), got {data.shape}")
    lam_value = _checks.positive("lam", lam)
    gains = _gains(model, np.array([lam_value]), data.shape[0],
                   None if predicted is None else predicted[None])
    a, v = _filter(gains, model, data[:, None])
    states = _smoothed(gains, model, a, v)[:, 0, 0]
    del a
    covariance = variances = None
    if variances_of is None:
        covariance = gains.predicted[0, 0][None] - _reduction(gains, model, data.shape[0])
        covariance = 0.5 * (covariance + np.swapaxes(covariance, 1, 2))
    else:
        variances = _projected_variances(gains, model, np.atleast_2d(variances_of),
                                         data.shape[0])
    index = gains.index(data.shape[0])
    quadratic = float(np.einsum("jm,jmn,jn->", v[:, 0, 0], gains.innovation_inverse[index, 0],
                                v[:, 0, 0]))
    n = data.size
    sigma2 = max(quadratic / n, _SMALLEST_VARIANCE) if noise_variance is None else (
        _checks.positive("noise_variance", noise_variance))  # floor: see _log_likelihoods
    value = -0.5 * (n * math.log(2.0 * math.pi * sigma2) + gains.log_det[index, 0].sum()
                    + quadratic / sigma2)
    return RoadPosterior(
        lam=lam_value, states=states,
        observable_covariance=None if covariance is None else sigma2 * covariance,
        noise_variance=float(sigma2), log_likelihood=float(value),
        variances=None if variances is None else sigma2 * variances)


@dataclass(frozen=True)
class Roughness:
    """``G_d(n0)`` estimated from the accelerations, with its interval and class.

    Attributes
    ----------
    estimate : float [m³]
        Maximum-likelihood ``G_d(n0)``.
    interval : (float, float) [m³]
        95 % interval (posterior of ``log G_d`` under a flat prior, from the likelihood).
    road_class : str
        The ISO 8608 class of largest probability.
    class_probability : dict of str to float
        Probability of each class (sums to 1 over the classes listed).
    """

    estimate: float
    interval: tuple[float, float]
    road_class: str
    class_probability: dict[str, float]


def roughness(model: RoadModel, data: np.ndarray, lam_best: float,
              noise_variance: float | None = None) -> Roughness:
    """The roughness ``G_d(n0)`` and its uncertainty from a fine λ grid around ``lam_best``.

    The likelihood (σ² profiled or given) is evaluated on :data:`_FINE_POINTS_PER_DECADE`
    points a decade over ±:data:`_FINE_HALF_WIDTH` decades; ``exp(log p)`` normalised over
    ``log G_d`` is its posterior under a flat prior in ``log G_d`` (σ² held at its profile
    value at each λ), from which the 2.5 % / 97.5 % quantiles and the mass of each ISO 8608
    class (limits of :data:`vbi.profiles.ISO8608_CLASSES`) are read.
    """
    count = int(2 * _FINE_HALF_WIDTH * _FINE_POINTS_PER_DECADE) + 1
    fine = lam_best * np.logspace(-_FINE_HALF_WIDTH, _FINE_HALF_WIDTH, count)
    value, sigma2 = log_likelihood(model, data, fine, noise_variance)
    g = model.roughness(fine, sigma2)
    order = np.argsort(g)
    g, value = g[order], value[order]
    weight = np.exp(value - value.max())
    log_g = np.log(g)
    # trapezoidal cumulative mass over log G_d
    mass = np.concatenate([[0.0], np.cumsum(0.5 * (weight[1:] + weight[:-1]) * np.diff(log_g))])
    cdf = mass / mass[-1]
    low, high = np.exp(np.interp([0.025, 0.975], cdf, log_g))
    probability = {}
    for letter, (lower, _, upper) in ISO8608_CLASSES.items():
        lo = -np.inf if letter == "A" else math.log(lower)
        hi = np.inf if letter == "H" else math.log(upper)
        probability[letter] = float(np.interp(hi, log_g, cdf, right=1.0)
                                    - np.interp(lo, log_g, cdf, left=0.0))
    best = float(g[np.argmax(value)])
    return Roughness(estimate=best, interval=(float(low), float(high)),
                     road_class=max(probability, key=probability.get),
                     class_probability=probability)


def sensor_matrix_of(problem: Problem) -> np.ndarray:
    """The sensor matrix ``S`` (``a = S ÿ``) of a problem, shape (n_sensors, n_dof).

    ``Q = S M⁻¹ [−K_v, −C_v, L]`` (:mod:`vbi.identification.statespace`): ``S`` is recovered
    from it, exactly to rounding (the stacked blocks have full row rank).
    """
    vehicle = problem.vehicle
    blocks = np.hstack([-vehicle.stiffness_matrix, -vehicle.damping_matrix,
                        vehicle.contact_matrix])
    return problem.system.observation @ np.linalg.pinv(blocks) @ vehicle.mass_matrix


def _model_of(problem: Problem) -> RoadModel:
    if problem.speed is None:
        raise ParameterError("the road prior needs the vehicle speed (Problem.speed) [m/s]")
    return _build(problem.vehicle, sensor_matrix_of(problem), problem.system.time_step,
                  problem.speed)


def choose(problem: Problem, lam_grid: np.ndarray) -> LamChoice:
    """λ rule ``"road-ml"``: maximum marginal likelihood of ``G_d(n0)`` under the road prior.

    Returns the grid point of largest :func:`log_likelihood` (σ² from
    ``problem.noise_variance``, profiled out if None), with ``log p`` on the grid as scores.
    """
    model = _model_of(problem)
    grid = np.asarray(lam_grid, dtype=float)
    scores, _ = log_likelihood(model, problem.data, grid, problem.noise_variance)
    return LamChoice(lam=float(grid[np.argmax(scores)]), scores=scores)


def estimate(problem: Problem, lam: float) -> Estimate:
    """Method ``"road"`` of :data:`vbi.identification.registry.METHODS` (its contract).

    The posterior under the road prior at λ: states ``X̂ = {y, ẏ, g}`` with ``g = −F`` at the
    sample times, the standard deviations of the forces and of ``w`` (relative to the start,
    from the posterior draws), and in ``info``: ``noise_variance``, ``log_likelihood``,
    ``roughness`` (G_d(n0) [m³] at this λ), ``roughness_interval``, ``roughness_class``,
    ``roughness_class_probability``, ``contact_displacement_draws`` (``problem.draws`` draws
    of ``w``, shape (n_draws, n_samples, n_axles) [m]; with ``problem.draws = 0`` neither the
    draws nor the std of ``w``).
    """
    model = _model_of(problem)
    lam = _checks.positive("lam", lam)
    predicted = stationary_covariance(model, lam)  # P_∞ once, for the smoother and the draws
    force_maps = model.force_rows @ model.observable_basis  # F = K_t (Lᵀ y − w) = (F V) z
    posterior = _smooth(model, problem.data, lam, problem.noise_variance, predicted,
                        variances_of=force_maps)
    n = model.n_dof
    forces = posterior.states @ model.force_rows.T
    states = np.hstack([posterior.states[:, : 2 * n], -forces])  # X̂ = {y, ẏ, g = −F}
    force_std = np.sqrt(np.maximum(posterior.variances, 0.0))
    rough = roughness(model, problem.data, lam, problem.noise_variance)
    info = {
        "noise_variance": posterior.noise_variance,
        "log_likelihood": posterior.log_likelihood,
        "roughness": float(model.roughness(lam, posterior.noise_variance)),
        "roughness_interval": rough.interval,
        "roughness_class": rough.road_class,
        "roughness_class_probability": rough.class_probability,
        "forces_at_samples": True,
    }
    w_std = None
    if problem.draws:
        w_draws = _posterior_draws(model, problem.data, lam, posterior.noise_variance,
                                   problem.draws,
                                   derived_seed("posterior draws", *problem.data.shape),
                                   rows=model.displacement_rows,
                                   predicted=predicted)  # (n_draws, n_samples, n_axles)
        w_std = np.std(w_draws, axis=0, ddof=1)
        info["contact_displacement_draws"] = w_draws
    return Estimate(states=states, force_std=force_std, contact_displacement_std=w_std,
                    info=info)
