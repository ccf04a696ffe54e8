"""Latent-force priors: tyre forces as a second-order stationary or random-walk process.

The random walk of Eq. (11) gives the force increments a flat spectrum up to the Nyquist
frequency: its force PSD falls as ``f⁻²`` at every frequency and grows without bound towards
``f = 0``. A real dynamic tyre force is neither: the 0.24 m tyre patch averages the road and
the road is band-limited (ISO 8608 to about 10 cycle/m), so at high frequency it falls much
faster, and it has zero mean and a bounded variance (at low frequency the vehicle follows the
road, and the dynamic force vanishes). The priors here are the force of each axle as the
output of a second-order linear filter driven by white noise (a latent-force model, Álvarez,
Luengo & Lawrence 2009; its state-space form, Hartikainen & Särkkä 2010):

    ġ = −ω_L g + s,   ds = −ω_c s dt + √q dW,   ω_L = 2π f_L,  ω_c = 2π f_c

so that ``S_g(f) ∝ 1 / ((ω² + ω_L²)(ω² + ω_c²))``, one process per axle, independent.

* ``"latent"``: ``f_L = 0``, a random walk (``f⁻²``) below the corner ``f_c`` and an integrated
  random walk (``f⁻⁴``) above it; ``f_c → ∞`` is the random walk of Eq. (11);
* ``"matern"``: ``f_L = f_c``, the Matérn-3/2 covariance ``k(t) = σ_g² (1 + ω|t|) e^{−ω|t|}``
  (Rasmussen & Williams 2006, Eq. 4.17 with ``ω = √3 / ℓ``): a stationary force with a
  flat spectrum below ``f_c`` and ``f⁻⁴`` above it.

* ``"matern-tail"``: ``f_L = f_c`` and a zero ``f_z ≥ f_c`` in the shaping filter, the force
  ``−F = g + ġ / ω_z`` (``ω_z = 2π f_z``), so that

      S_F(f) ∝ (ω² + ω_z²) / (ω² + ω_c²)²

  flat below ``f_c``, ``f⁻⁴`` between ``f_c`` and ``f_z``, ``f⁻²`` above ``f_z`` (the road's
  ISO 8608 slope, w = 2, at a constant speed, which a tyre force above wheel hop would follow
  if the wheel stood still: ``F ≈ k_t`` times the road); ``f_z = inf`` is the Matérn force,
  ``f_z = f_c`` an Ornstein–Uhlenbeck force (``f⁻²`` above ``f_c``). The state is unchanged:
  with ``ġ = −ω_L g + s``, ``−F = (1 − ω_L/ω_z) g + s/ω_z`` is a combination of the states,
  and that combination (not ``g``) drives the vehicle, enters ``C`` and is read as the force
  (``force_rows``, ``displacement_rows`` and the ``g`` of the method's states). A sum of a
  Matérn and an independent Ornstein–Uhlenbeck force would give the same two slopes with one
  more state per axle and one more hyperparameter (its corner); with the OU corner at
  ``f_c`` it is this spectrum, ``ω_z² = ω_c² + (variance ratio)⁻¹``.

``g = −F`` are the negated dynamic contact forces of Eq. (1), which drive the vehicle
``M_v ÿ + C_v ẏ + K_v y = L g`` (tyres excluded, as in :mod:`vbi.identification.statespace`).
The state ``x = {y, ẏ, g, s}`` (``2 n_dof + 2 n_axles``) obeys the linear SDE
``dx = A x dt + B √q dW`` with ``B = [0; 0; 0; I]``, discretised exactly over one step ``h``
(Van Loan 1978, as in :mod:`vbi.identification.road`):

    x_{j+1} = Φ x_j + η_j,   η_j ~ N(0, q Q_h),   d_j = C x_j + e_j,   e_j ~ N(0, σ² I)

with ``C = S M_v⁻¹ [−K_v, −C_v, L, 0]``. Unlike Eq. (9) the force is not held over a step: it
is continuous with a continuous rate, and ``g_j`` is the force at the sample time ``t_j``.

Hyperparameters. The corner(s) [Hz] and ``q``; ``q`` is written as a λ in the units of
Eq. (11), the noise variance over the variance of the force increment over one step,
``λ = σ² / Var[F(t + h) − F(t)]``, so the λ grid and the rules' contract are those of the
random walk. For ``f_L = 0`` (``s`` stationary with variance ``q τ / 2``, ``τ = 1/ω_c``)

    Var[g(t + h) − g(t)] = q τ² (h − τ (1 − e^{−h/τ}))                    [N²]

and for ``f_L > 0`` it is ``2 (Var F − Cov[F(t + h), F(t)])`` of the stationary process,
from the discrete Lyapunov equation of the ``{g, s}`` block and the force's combination of it
(``F = −g`` without a zero; Matérn-3/2:
``q (1 − (1 + ωh) e^{−ωh}) / (2 ω³)``). Both are chosen by maximum marginal likelihood. The
method ``"latent"`` (``"matern"``) takes, at its λ, the most likely ``f_c`` of
:func:`corner_grid` and of the corners between the best of them and its neighbours
(:data:`REFINEMENT`: a third and two thirds of a grid step); the λ rule ``"latent-ml"``
(``"matern-ml"``) maximises ``max_{f_c} log p(d | λ, f_c)`` over the grid's corners and the
λ grid, then, searching each as the method does, takes the most likely of that best λ and
the λ between it and its neighbours at the same fractions of a step, so that λ and ``f_c``
are found to a third of a grid step (the grids alone gave up 2–12 in log p on the
uncertainty study's crossings, session 11). When the method follows its rule on the same
problem (as in :func:`vbi.identify`), it takes the rule's corner models, likelihoods and
``P_∞`` at its λ instead of computing them again (:class:`_CornerSearch`).

The zero of ``"matern-tail"`` is searched where it can matter, within ≈ 1.5× the Matérn
search's cost: at each λ of the grid, the 13 Matérn corners (``f_z = inf``), then
``f_z / f_c`` ∈ :data:`TAIL_RATIOS` on the best Matérn corner at that λ and the one below
(a tail adds power at high frequency, which a lower corner balances): 6 models more, each
only at the λ where its corner is the Matérn's best. Rule ``"matern-tail-ml"`` maximises
over that set and λ, the method takes at its λ the most likely model of the set searched at
that λ (the same set, so the method alone and the method after the rule agree).

Unobservable part and start. As for the random walk (:class:`~vbi.identification.statespace.
ObservableSplit`), the free vehicle's rigid-body positions and velocities ``U`` cause no
acceleration; the observable part ``z = Vᵀ x`` is Markov on its own and starts from the
stationary filter covariance ``σ² P_∞``, the rigid part from ``u_1 = 0`` (the vehicle's rigid
position and velocity relative to the start). The filter, the smoothers (mean, covariance,
the simulation smoother of Durbin & Koopman 2002) and the likelihood are those of
:mod:`vbi.identification.road`, which serve any model of this form.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from vbi import _checks, _lti
from vbi.errors import ParameterError
from vbi.identification import road
from vbi.identification.contact import contact_deflection
from vbi.identification.identifiability import indeterminate_forces
from vbi.identification.registry import Estimate, LamChoice, Problem
from vbi.seeds import derived_seed
from vbi.vehicle import Vehicle

__all__ = [
    "CORNER_POINTS",
    "FAMILIES",
    "TAIL_RATIOS",
    "REFINEMENT",
    "LatentForceModel",
    "choose",
    "choose_matern",
    "choose_matern_tail",
    "corner_grid",
    "estimate",
    "estimate_matern",
    "estimate_matern_tail",
    "latent_force_model",
    "log_likelihood",
    "most_likely_model",
]

#: The families without a zero: name -> the low corner ``f_L`` as a function of ``f_c`` [Hz]
#: (``"matern-tail"`` adds the zeros of :data:`TAIL_RATIOS` to the Matérn family).
FAMILIES = {"latent": lambda corner: 0.0, "matern": lambda corner: corner}

#: Zeros of the ``"matern-tail"`` family searched, as multiples of the corner ``f_z / f_c``
#: (a factor 2 apart; ``inf``, the Matérn force, is searched on every corner of the grid).
TAIL_RATIOS = (2.0, 4.0, 8.0)

#: Corner frequencies of :func:`corner_grid` (log-uniform, a factor ≈ 1.6 apart).
CORNER_POINTS = 13
#: Refinement of the maximum-likelihood search of the families without a zero (``"latent"``,
#: ``"matern"``), in fractions of a grid step (log scale) towards the neighbours: the corners
#: of :func:`corner_grid` are a factor 1.56 apart and the default λ grid's points 1.78, and
#: the likelihood's maximum lies between them (session 11, on the uncertainty study's
#: crossings: 2–12 higher in log p within one step of the best grid pair).
REFINEMENT = (-2.0 / 3.0, -1.0 / 3.0, 1.0 / 3.0, 2.0 / 3.0)
#: Lowest corner frequency of the grid [Hz]: below the body modes of a road vehicle
#: (≈ 1–2 Hz), where the roll-off would smooth what the vehicle filters anyway.
_LOWEST_CORNER = 2.0
#: Highest corner frequency of the grid as a share of ``fs`` (0.4 fs, below the Nyquist
#: frequency 0.5 fs, where the roll-off no longer acts on the record).
_HIGHEST_CORNER = 0.4


@dataclass(frozen=True)
class LatentForceModel:
    """Discrete latent-force model of one vehicle and sensor layout (module docstring).

    Attributes
    ----------
    transition : ndarray, shape (n, n)
        ``Φ = e^{A h}``, ``n = 2 n_dof + 2 n_axles``, state ``{y, ẏ, g, s}``.
    process : ndarray, shape (n, n) [s³]
        ``Q_h``: covariance of ``η_j`` per unit intensity ``q`` [N²/s³].
    observation : ndarray, shape (n_sensors, n) [m/s² per state unit]
        ``C``.
    force_rows : ndarray, shape (n_axles, n)
        ``F = −(g + ġ / ω_z)`` (``F = −g`` without a zero).
    displacement_rows : ndarray, shape (n_axles, n) or None
        ``w_v = Lᵀ y − F / k_t`` (Eq. 3–4, undamped contact elements); None if a contact
        element is damped (``w_v`` then needs the deflection's history, which is not a
        state: the method's draws take it from each draw's forces, :func:`_displacement_draws`).
    observable_basis, rigid_basis : ndarray, shape (n, n_z), (n, n_u)
        Orthonormal ``V`` and ``U`` (``x = V z + U u``): ``U`` spans the free vehicle's
        rigid-body positions and velocities, ``Φ U ⊂ U``, ``C U = 0``.
    time_step : float [s]
    corner_frequency : float [Hz]
        ``f_c = 1 / (2π τ)``.
    low_corner : float [Hz]
        ``f_L`` (0: the force is a random walk below ``f_c``).
    zero_frequency : float [Hz]
        ``f_z``, the zero of the shaping filter (``inf``: none; module docstring).
    increment_variance : float [s³]
        ``Var[F(t + h) − F(t)]`` per unit ``q`` [N²/s³] (module docstring; ``F = −g``
        without a zero).
    n_dof : int
    contact_stiffness : ndarray, shape (n_axles,) [N/m]
        ``k_c`` of each axle's contact element.
    deflection_axles : tuple of int
        The axles whose contact element's deflection is a state, the last states in this
        order (:func:`vbi.identification.shared_road.with_deflection_states`); () for the
        models built here.
    """

    transition: np.ndarray
    process: np.ndarray
    observation: np.ndarray
    force_rows: np.ndarray
    displacement_rows: np.ndarray | None
    observable_basis: np.ndarray
    rigid_basis: np.ndarray
    time_step: float
    corner_frequency: float
    low_corner: float
    zero_frequency: float
    increment_variance: float
    n_dof: int
    contact_stiffness: np.ndarray
    deflection_axles: tuple[int, ...] = ()

    @property
    def observable(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(T_z, C_z, Q_z) = (Vᵀ Φ V, C V, Vᵀ Q_h V)``: the model of ``z = Vᵀ x``."""
        V = self.observable_basis
        return V.T @ self.transition @ V, self.observation @ V, V.T @ self.process @ V

    @property
    def n_state(self) -> int:
        """Length of the state ``{y, ẏ, g, s}``."""
        return self.transition.shape[0]

    def process_scale(self, lam: np.ndarray) -> np.ndarray:
        """``q / σ² = 1 / (λ Var[F(t + h) − F(t)] / q)`` [1/(N² s³) per (m/s²)²]: the factor
        of ``Q_h`` in the filter with σ² = 1 (module docstring)."""
        return 1.0 / (np.asarray(lam) * self.increment_variance)


def corner_grid(fs: float) -> np.ndarray:
    """The corner frequencies [Hz] searched by the rule and the method, shape (CORNER_POINTS,).

    Log-uniform from 2 Hz to ``0.4 fs``.
    """
    fs = _checks.positive("fs", fs)
    return np.geomspace(_LOWEST_CORNER, _HIGHEST_CORNER * fs, CORNER_POINTS)


def latent_force_model(vehicle: Vehicle, sensors: Sequence[str], fs: float,
                       corner_frequency: float, low_corner: float = 0.0,
                       zero_frequency: float = math.inf) -> LatentForceModel:
    """The latent-force model of ``vehicle`` measured by ``sensors`` at ``fs`` [Hz].

    Parameters
    ----------
    vehicle : Vehicle
    sensors : sequence of str
    fs : float [Hz]
    corner_frequency : float [Hz]
        ``f_c`` (> 0).
    low_corner : float, default 0.0 [Hz]
        ``f_L``, ``0 ≤ f_L ≤ f_c`` (the spectrum is symmetric in the two corners):
        0 for the random walk rolled off above ``f_c``, ``f_c`` for the Matérn-3/2 force.
    zero_frequency : float, default inf [Hz]
        ``f_z``, the zero of the shaping filter, ``f_c ≤ f_z`` (needs ``f_L > 0``): the
        force is ``−(g + ġ / ω_z)`` and its spectrum falls as ``f⁻²`` above ``f_z``
        (``inf``: no zero; ``f_z = f_L = f_c``: an Ornstein–Uhlenbeck force).
    """
    fs = _checks.positive("fs", fs)
    sensors = vehicle.check_sensors(sensors)
    return _build(vehicle, vehicle.sensor_matrix(sensors), 1.0 / fs, corner_frequency,
                  low_corner, zero_frequency)


def _build(vehicle: Vehicle, sensor_matrix: np.ndarray, h: float, corner_frequency: float,
           low_corner: float = 0.0, zero_frequency: float = math.inf) -> LatentForceModel:
    """:func:`latent_force_model` from ``S`` (``a = S ÿ``) and the step ``h`` [s]."""
    corner_frequency = _checks.positive("corner_frequency", corner_frequency)
    low_corner = _checks.in_range("low_corner", low_corner, 0.0, corner_frequency,
                                  high_open=False)
    if not (isinstance(zero_frequency, (int, float, np.floating)) and zero_frequency == math.inf):
        zero_frequency = _checks.real("zero_frequency", zero_frequency)
    zero_frequency = float(zero_frequency)
    if math.isfinite(zero_frequency) and not (low_corner > 0.0
                                              and zero_frequency >= corner_frequency):
        raise ParameterError(
            f"zero_frequency must be inf or >= corner_frequency ({corner_frequency!r} Hz) "
            f"with low_corner > 0 (a stationary force), got zero_frequency="
            f"{zero_frequency!r} Hz, low_corner={low_corner!r} Hz")
    n, n_a = vehicle.n_dof, vehicle.n_axles
    tau = 1.0 / (2.0 * math.pi * corner_frequency)
    # −F = c_g g + c_s s = g + ġ / ω_z with ġ = −ω_L g + s (module docstring)
    omega_z = 2.0 * math.pi * zero_frequency
    c_g, c_s = 1.0 - 2.0 * math.pi * low_corner / omega_z, 1.0 / omega_z
    mass_inverse = np.linalg.inv(vehicle.mass_matrix)
    size = 2 * n + 2 * n_a
    g, rate = slice(2 * n, 2 * n + n_a), slice(2 * n + n_a, size)
    generator = np.zeros((size, size))
    generator[:n, n : 2 * n] = np.eye(n)  # ẏ
    generator[n : 2 * n, :n] = -mass_inverse @ vehicle.stiffness_matrix  # Eq. (1): −M⁻¹K_v
    generator[n : 2 * n, n : 2 * n] = -mass_inverse @ vehicle.damping_matrix  # −M⁻¹C_v
    generator[n : 2 * n, g] = c_g * mass_inverse @ vehicle.contact_matrix  # M⁻¹ L (−F)
    generator[n : 2 * n, rate] = c_s * mass_inverse @ vehicle.contact_matrix
    generator[g, g] = -2.0 * math.pi * low_corner * np.eye(n_a)  # ġ = −ω_L g + s
    generator[g, rate] = np.eye(n_a)
    generator[rate, rate] = -np.eye(n_a) / tau  # ds = −s/τ dt + √q dW
    noise_input = np.zeros((size, n_a))
    noise_input[rate] = np.eye(n_a)
    transition, process = _lti.white_noise_response(generator, noise_input @ noise_input.T, h)
    observation = sensor_matrix @ generator[n : 2 * n]  # d = S ÿ
    force_rows = np.zeros((n_a, size))
    force_rows[:, g] = -c_g * np.eye(n_a)  # F = −(c_g g + c_s s)
    force_rows[:, rate] = -c_s * np.eye(n_a)
    displacement_rows = None
    if not np.any(vehicle.contact_damping != 0.0):  # w_v = Lᵀ y − F / k_t (Eq. 3–4)
        displacement_rows = np.zeros((n_a, size))
        displacement_rows[:, :n] = vehicle.contact_matrix.T
        displacement_rows[:, 2 * n :] = -force_rows[:, 2 * n :] / vehicle.contact_stiffness[:, None]
    # rigid-body modes of the free vehicle (K_v φ = C_v φ = 0): positions, then velocities
    modes = scipy.linalg.null_space(np.vstack([vehicle.stiffness_matrix,
                                               vehicle.damping_matrix]), rcond=1e-12)
    k = modes.shape[1]
    rigid = np.zeros((size, 2 * k))
    rigid[:n, :k] = modes
    rigid[n : 2 * n, k:] = modes
    observable = scipy.linalg.null_space(rigid.T) if k else np.eye(size)
    if low_corner == 0.0:
        increment = tau**2 * (h - tau * -math.expm1(-h / tau))  # τ² (h − τ (1 − e^{−h/τ}))
    else:  # 2 (Var F − Cov[F(t+h), F(t)]) of the stationary {g, s} of the first axle
        pair = [2 * n, 2 * n + n_a]
        T_pair = transition[np.ix_(pair, pair)]
        stationary = scipy.linalg.solve_discrete_lyapunov(T_pair, process[np.ix_(pair, pair)])
        c = np.array([c_g, c_s])
        increment = 2.0 * (c @ stationary @ c - c @ T_pair @ stationary @ c)
    return LatentForceModel(transition=transition, process=process, observation=observation,
                            force_rows=force_rows, displacement_rows=displacement_rows,
                            observable_basis=observable, rigid_basis=rigid, time_step=h,
                            corner_frequency=corner_frequency, low_corner=low_corner,
                            zero_frequency=zero_frequency,
                            increment_variance=float(increment), n_dof=n,
                            contact_stiffness=vehicle.contact_stiffness.copy())


def _models(problem: Problem, family: str) -> list[LatentForceModel]:
    """One model of ``family`` (:data:`FAMILIES`) per corner frequency of :func:`corner_grid`.

    Raises
    ------
    ParameterError
        If the vehicle has statically indeterminate axle forces (:func:`_require_determinate`).
    """
    _require_determinate(problem.vehicle)
    system = problem.system
    sensor_matrix = road.sensor_matrix_of(problem)
    return [_build(problem.vehicle, sensor_matrix, system.time_step, f_c,
                   FAMILIES[family](f_c))
            for f_c in corner_grid(1.0 / system.time_step)]


def _require_determinate(vehicle: Vehicle) -> None:
    """Refuse a vehicle whose axle forces have statically indeterminate combinations.

    A self-equilibrated combination (three axles on one rigid body, a tandem without axle
    masses: :func:`vbi.identification.identifiability.indeterminate_forces`) causes no
    acceleration, so under these priors it is a state the data never see. With the random walk
    rolled off (``"latent"``) it is undetectable and the stationary Riccati equation has no
    stabilising solution; with the Matérn force it is stable but, on the shipped trucks, neither
    the doubling nor scipy's Schur solver reached an accurate ``P_∞`` for 209 of truck3's and
    352 of truck5's 533 (corner, λ) pairs (session 10). The random-walk prior handles such
    vehicles (it reports the determinate part).
    """
    n_indeterminate = indeterminate_forces(vehicle).shape[1]
    if n_indeterminate:
        raise ParameterError(
            f"the latent-force priors (latent, matern, matern-tail) do not support vehicle "
            f"{vehicle.name!r}: {n_indeterminate} combination(s) of its axle forces are "
            "statically indeterminate (self-equilibrated, they cause no acceleration), and "
            "the stationary Riccati equation of these priors then has no accurate solution; "
            "use the random-walk prior (lam='gcv' or 'ml', method 'dp' or 'smoother'), which "
            "identifies the determinate part")


def log_likelihood(model: LatentForceModel, data: np.ndarray, lam_grid: np.ndarray,
                   noise_variance: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``log p(d | λ, f_c, σ²)`` on a λ grid at the model's ``f_c``, and σ² at each λ.

    The prediction-error decomposition of :func:`vbi.identification.road.log_likelihood`
    (σ² profiled out unless given).

    Parameters
    ----------
    model : LatentForceModel
    data : ndarray, shape (n_samples, n_sensors) [m/s²]
    lam_grid : ndarray, shape (n_lam,) [(m/s²)² / N²]
    noise_variance : float, optional [(m/s²)²]

    Returns
    -------
    log_likelihood, noise_variance : ndarray, shape (n_lam,)
    """
    return road.log_likelihood(model, data, lam_grid, noise_variance)


@dataclass(frozen=True)
class _CornerSearch:
    """What a λ rule computed for one problem, kept for the method that follows it in the
    same identification (:func:`vbi.identify` calls the rule, then the method, with one
    :class:`~vbi.identification.registry.Problem`): the corner models, and at every (corner,
    λ) pair the log-likelihood and ``P_∞``. The method then builds no model and solves no
    Riccati equation again; its corner and ``P_∞`` are those the rule found, the same numbers
    (:func:`vbi.identification.road._doubling` solves each pair independently of the batch).
    """

    problem: weakref.ref  # the Problem (not kept alive by the search)
    data: np.ndarray  # a copy of its data: a record changed in place is not matched
    models: list[LatentForceModel]
    lam: np.ndarray  # (n_lam,)
    values: np.ndarray  # log p(d | λ, f_c), (n_corners, n_lam)
    predicted: np.ndarray  # P_∞, (n_corners, n_lam, n_z, n_z)

    def of(self, problem: Problem) -> bool:
        """Whether this search is of ``problem`` (the same object, its data unchanged)."""
        return self.problem() is problem and np.array_equal(self.data, problem.data)

    def at(self, problem: Problem, lam: float) -> int | None:
        """The index of λ in the grid if this search is of ``problem`` and λ a grid point."""
        if not self.of(problem):
            return None
        index = np.flatnonzero(self.lam == lam)
        return int(index[0]) if index.size else None


#: The latest rule's search that its method reuses (:class:`_CornerSearch`), by family name:
#: ``_SEARCHES`` the rule's grid (``"matern-tail"``), ``_REFINED`` its best grid point and the
#: λ between it and its neighbours, refined as the method refines (the families with
#: :data:`REFINEMENT`).
_SEARCHES: dict[str, _CornerSearch] = {}
_REFINED: dict[str, _CornerSearch] = {}


def _tail_models(problem: Problem, index: int,
                 built: dict[tuple[int, float], LatentForceModel]
                 ) -> list[LatentForceModel]:
    """The zeros of :data:`TAIL_RATIOS` on the Matérn corners ``index − 1`` and ``index`` of
    :func:`corner_grid` (the lower one only if it exists); ``built`` keeps the models built
    by (corner index, ratio), so a corner shared by two λ is built once."""
    system = problem.system
    corners = corner_grid(1.0 / system.time_step)
    models = []
    for k in range(max(index - 1, 0), index + 1):
        for ratio in TAIL_RATIOS:
            if (k, ratio) not in built:
                built[k, ratio] = _build(problem.vehicle, road.sensor_matrix_of(problem),
                                         system.time_step, corners[k], corners[k],
                                         ratio * corners[k])
            models.append(built[k, ratio])
    return models


def _refined_models(problem: Problem, family: str, index: int,
                    built: dict[tuple[int, float], LatentForceModel]
                    ) -> list[LatentForceModel]:
    """Corners between corner ``index`` of :func:`corner_grid` and its neighbours, at the
    :data:`REFINEMENT` fractions of a grid step (those inside the grid's range); ``built``
    keeps the models built by (corner index, fraction)."""
    system = problem.system
    corners = corner_grid(1.0 / system.time_step)
    step = math.log(corners[1] / corners[0])
    models = []
    for fraction in REFINEMENT:
        if not 0 <= index + fraction <= corners.size - 1:
            continue
        if (index, fraction) not in built:
            corner = float(corners[index] * math.exp(fraction * step))
            built[index, fraction] = _build(problem.vehicle, road.sensor_matrix_of(problem),
                                            system.time_step, corner,
                                            FAMILIES[family](corner))
        models.append(built[index, fraction])
    return models


def _search(problem: Problem, grid: np.ndarray, family: str, *, refine: bool = False,
            models: list[LatentForceModel] | None = None
            ) -> tuple[list[LatentForceModel], np.ndarray, np.ndarray]:
    """The models of ``family`` and, at every (model, λ) pair, ``log p(d | λ, model)`` and
    ``P_∞`` (shapes (n_models, n_lam) and (n_models, n_lam, n_z, n_z)).

    The corners of :func:`corner_grid` (``models``, if they are built already), then at each
    λ the models around the best of them at that λ: ``"matern-tail"`` the zeros on it and the
    corner below (:func:`_tail_models`); ``"latent"`` and ``"matern"`` with ``refine`` the
    corners between it and its neighbours (:data:`REFINEMENT`, :func:`_refined_models`). A
    pair not searched has ``log p = −inf`` (module docstring). The set searched at a λ depends
    on that λ alone, so a method at one λ searches what the rule searched there.
    """
    models = (list(models) if models is not None
              else _models(problem, "matern" if family == "matern-tail" else family))
    values, _, predicted = road._log_likelihoods(models, problem.data, grid,
                                                 problem.noise_variance)
    if family != "matern-tail" and not refine:
        return models, values, predicted
    best = np.argmax(values, axis=0)  # (n_lam,): the best grid corner at each λ
    all_values, all_predicted = [values], [predicted]
    built: dict[tuple[int, float], LatentForceModel] = {}
    for index in np.unique(best):
        at = best == index
        extra = (_tail_models(problem, int(index), built) if family == "matern-tail"
                 else _refined_models(problem, family, int(index), built))
        if not extra:
            continue
        extra_values, _, extra_predicted = road._log_likelihoods(
            extra, problem.data, grid[at], problem.noise_variance)
        block = np.full((len(extra), grid.size), -np.inf)
        block[:, at] = extra_values
        block_predicted = np.zeros((len(extra), *predicted.shape[1:]))
        block_predicted[:, at] = extra_predicted
        models += extra
        all_values.append(block)
        all_predicted.append(block_predicted)
    return models, np.concatenate(all_values), np.concatenate(all_predicted)


def _between(grid: np.ndarray, best: int) -> np.ndarray:
    """The λ at the :data:`REFINEMENT` fractions of the (log) steps from ``grid[best]`` to its
    neighbours in value (none beyond the grid's ends)."""
    order = np.argsort(grid)
    k = int(np.flatnonzero(order == best)[0])
    between = []
    for fraction in REFINEMENT:
        neighbour = k - 1 if fraction < 0 else k + 1
        if 0 <= neighbour < grid.size:
            between.append(grid[best] * (grid[order[neighbour]] / grid[best]) ** abs(fraction))
    return np.array(between)


def _choose(problem: Problem, lam_grid: np.ndarray, family: str) -> LamChoice:
    grid = np.asarray(lam_grid, dtype=float)
    models, values, predicted = _search(problem, grid, family)
    scores = values.max(axis=0)
    best = int(np.argmax(scores))
    if family == "matern-tail":
        _SEARCHES[family] = _CornerSearch(weakref.ref(problem), np.array(problem.data),
                                          models, grid.copy(), values, predicted)
        return LamChoice(lam=float(grid[best]), scores=scores)
    # the best grid point and the λ between it and its neighbours, each searched as the
    # method searches a λ (the grid's corners and those between the best of them)
    lam = np.concatenate([[grid[best]], _between(grid, best)])
    models, values, predicted = _search(problem, lam, family, refine=True,
                                        models=models[:CORNER_POINTS])
    _REFINED[family] = _CornerSearch(weakref.ref(problem), np.array(problem.data), models,
                                     lam, values, predicted)
    return LamChoice(lam=float(lam[np.argmax(values.max(axis=0))]), scores=scores)


def choose(problem: Problem, lam_grid: np.ndarray) -> LamChoice:
    """λ rule ``"latent-ml"``: maximum marginal likelihood over λ and ``f_c`` jointly
    (``f_L = 0``).

    Scores: ``max_{f_c} log p(d | λ, f_c)`` at each λ of the grid (``f_c`` on
    :func:`corner_grid`; σ² from ``problem.noise_variance``, profiled out if None). The λ
    returned is the best of the grid's or, if more likely, one between it and its neighbours
    (module docstring: the refinement), so it need not be a point of the grid.
    """
    return _choose(problem, lam_grid, "latent")


def choose_matern(problem: Problem, lam_grid: np.ndarray) -> LamChoice:
    """λ rule ``"matern-ml"``: as :func:`choose` for the Matérn-3/2 force (``f_L = f_c``)."""
    return _choose(problem, lam_grid, "matern")


def _most_likely(problem: Problem, lam: float, family: str
                 ) -> tuple[LatentForceModel, np.ndarray]:
    """The model of ``family`` that the method takes at λ and its ``P_∞`` (the rule's search
    at λ when it is of this problem, a search at λ otherwise)."""
    refine = family != "matern-tail"  # the families with REFINEMENT
    search = (_REFINED if refine else _SEARCHES).get(family)
    index = None if search is None else search.at(problem, lam)
    if index is not None:  # the rule's corner models and P_∞ at this λ
        models, values = search.models, search.values[:, index]
        predicted = search.predicted[:, index]
    else:  # the grid's corner models of the rule's search of this problem, if any
        corners = (search.models[:CORNER_POINTS] if search is not None and search.of(problem)
                   else None)
        models, values, predicted = _search(problem, np.array([lam]), family, refine=refine,
                                            models=corners)
        values, predicted = values[:, 0], predicted[:, 0]
    best = int(np.argmax(values))
    return models[best], predicted[best]


def most_likely_model(problem: Problem, lam: float, family: str = "matern"
                      ) -> tuple[LatentForceModel, float]:
    """The model of ``family`` (``"latent"``, ``"matern"``, ``"matern-tail"``) that its method
    takes at λ [(m/s²)² / N²], searched as the method searches it, and σ² [(m/s²)²] (the
    problem's, or its maximum-likelihood value under that model at λ)."""
    lam = _checks.positive("lam", lam)
    model, _ = _most_likely(problem, lam, family)
    if problem.noise_variance is not None:
        return model, float(problem.noise_variance)
    return model, float(road.log_likelihood(model, problem.data, np.array([lam]))[1][0])


def _displacement_draws(model: LatentForceModel, vehicle: Vehicle, data: np.ndarray,
                        lam: float, noise_variance: float, n_draws: int, seed: int,
                        predicted: np.ndarray | None = None) -> np.ndarray:
    """Posterior draws of ``w_v`` (n_draws, n_samples, n_axles) [m] of ``model`` (of
    ``vehicle``) on ``data`` at λ and σ² (:func:`vbi.identification.road.posterior_draws`).

    Tyres without damping: the draws of ``displacement_rows`` (``w_v = Lᵀy − F / k_t``).
    Damped contact elements (the laboratory vehicles' suspensions, Eq. 3
    ``k_c e + c_c ė = F``): the draws of ``Lᵀy`` and of the forces, each draw's deflection
    ``e`` from its forces as the identified mean's is from the mean forces
    (:func:`vbi.identification.contact.contact_deflection`: ``F`` linear between samples, a
    quasi-static start), so the draws are centred on the identified profile (``e`` is linear
    in ``F``).
    """
    if model.displacement_rows is not None:
        return road._posterior_draws(model, data, lam, noise_variance, n_draws, seed,
                                     rows=model.displacement_rows, predicted=predicted)
    body_rows = np.zeros_like(model.force_rows)
    body_rows[:, : model.n_dof] = vehicle.contact_matrix.T  # Lᵀ y
    draws = road._posterior_draws(model, data, lam, noise_variance, n_draws, seed,
                                  rows=np.vstack([body_rows, model.force_rows]),
                                  predicted=predicted)
    n_a = body_rows.shape[0]
    return draws[..., :n_a] - contact_deflection(vehicle, draws[..., n_a:],
                                                 1.0 / model.time_step)


def _estimate(problem: Problem, lam: float, family: str) -> Estimate:
    lam = _checks.positive("lam", lam)
    model, predicted = _most_likely(problem, lam, family)
    force_maps = model.force_rows @ model.observable_basis
    posterior = road._smooth(model, problem.data, lam, problem.noise_variance,
                             predicted, variances_of=force_maps)
    n = model.n_dof
    # X̂ = {y, ẏ, g = −F} (with a zero, −F = g + ġ / ω_z is a combination of g and s)
    states = np.hstack([posterior.states[:, : 2 * n], -posterior.states @ model.force_rows.T])
    force_std = np.sqrt(np.maximum(posterior.variances, 0.0))
    info = {
        "noise_variance": posterior.noise_variance,
        "log_likelihood": posterior.log_likelihood,
        "corner_frequency": model.corner_frequency,
        "zero_frequency": model.zero_frequency,
        "forces_at_samples": True,
    }
    w_std = None
    if problem.draws:
        w_draws = _displacement_draws(model, problem.vehicle, problem.data, lam,
                                      posterior.noise_variance, problem.draws,
                                      derived_seed("latent draws", *problem.data.shape),
                                      predicted)
        w_std = np.std(w_draws, axis=0, ddof=1)
        info["contact_displacement_draws"] = w_draws
    return Estimate(states=states, force_std=force_std, contact_displacement_std=w_std,
                    info=info)


def estimate(problem: Problem, lam: float) -> Estimate:
    """Method ``"latent"`` of :data:`vbi.identification.registry.METHODS` (its contract).

    At λ, the corner frequency of largest likelihood on :func:`corner_grid` and between the
    best of its points and their neighbours (:data:`REFINEMENT`; ``f_L = 0``),
    and the posterior under that prior: states ``X̂ = {y, ẏ, g}`` at the sample times
    (``g = −F``), the standard deviations of the forces and of ``w_v``
    from ``problem.draws`` posterior draws, and in ``info``: ``noise_variance``,
    ``log_likelihood``, ``corner_frequency`` [Hz], ``contact_displacement_draws``
    (n_draws, n_samples, n_axles) [m] (``problem.draws > 0`` only, damped contact elements
    too (:func:`_displacement_draws`); with 0 draws neither they nor the std of ``w_v``),
    ``zero_frequency`` [Hz] (``inf`` for these families: no zero).
    The initial-state options of :func:`vbi.identify` do not change this prior (module
    docstring).
    """
    return _estimate(problem, lam, "latent")


def estimate_matern(problem: Problem, lam: float) -> Estimate:
    """Method ``"matern"``: as :func:`estimate` for the Matérn-3/2 force (``f_L = f_c``)."""
    return _estimate(problem, lam, "matern")


def choose_matern_tail(problem: Problem, lam_grid: np.ndarray) -> LamChoice:
    """λ rule ``"matern-tail-ml"``: maximum marginal likelihood of λ, ``f_c`` and the zero
    ``f_z`` of the Matérn-3/2 force with an ``f⁻²`` tail (module docstring: the search).

    Scores: at each λ of the grid, the largest ``log p(d | λ, f_c, f_z)`` over the Matérn
    corners (``f_z = inf``) and the zeros ``f_z`` = :data:`TAIL_RATIOS` × ``f_c`` on the best
    Matérn corner at that λ and the one below.
    """
    return _choose(problem, lam_grid, "matern-tail")


def estimate_matern_tail(problem: Problem, lam: float) -> Estimate:
    """Method ``"matern-tail"``: as :func:`estimate` for the Matérn-3/2 force with an ``f⁻²``
    tail, the model of largest likelihood at λ among those :func:`choose_matern_tail`
    searches there; ``info`` also holds ``zero_frequency`` [Hz] (``inf``: the Matérn force
    itself was the most likely).
    """
    return _estimate(problem, lam, "matern-tail")
