"""``identify``: dynamic axle forces and road profile from vehicle accelerations (paper Fig. 4).

The orchestrator of the inverse problem: it builds the augmented state space of the vehicle
(Eq. 9–10, :mod:`~vbi.identification.statespace`), chooses λ (L-curve, generalised
cross-validation or maximum likelihood), solves the regularised least-squares problem of Eq. (11)
by dynamic programming (:mod:`~vbi.identification.dp`) or by the equivalent Kalman smoother, and
recovers the displacement under each wheel (Eq. 3–4, :mod:`~vbi.identification.contact`).

Initial state. ``"rest"`` means the vehicle is at static equilibrium at the first sample: no
suspension deflection or rate and zero dynamic force, with the rigid-body position and velocity
taken as zero (so a record on a road that is not level at the start carries a linear drift in the
profile, see ``drift_correction``). ``"unknown"`` suits a record that starts with the vehicle
already moving, e.g. on the bridge in the laboratory: the observable part of the first state
(suspension deflections, rates, forces) is estimated with everything else; the rigid-body
position and velocity, which accelerations cannot determine, start at zero, and the resulting
linear drift is what ``drift_correction`` removes.

Forces at the sample times. Eq. (9) holds each force over a step; :func:`sample_forces` turns
these step values into values at the samples (second-order accurate, see there), which is what
``Identification.forces`` holds and what Eq. (3) combines with the states.

With ``method="smoother"`` the L-curve is still computed by dynamic programming (the smoother's
mean is the same solution); the smoother then gives the posterior at the chosen λ.
"""

from __future__ import annotations

import logging
import os
import time as _time
from typing import Any

import numpy as np

from vbi import _checks
from vbi.errors import ParameterError, ParameterTypeError
from vbi.identification import _parallel, lcurve, registry
from vbi.identification.contact import contact_displacement, linear_drift_correction
from vbi.identification.identifiability import indeterminate_forces, require_identifiable
from vbi.identification.result import Identification
from vbi.identification.statespace import AugmentedStateSpace, vehicle_state_space
from vbi.response import Measurement
from vbi.vehicle import Vehicle

logger = logging.getLogger(__name__)

#: Initial states accepted by :func:`identify` (see the module docstring).
INITIAL_STATES = ("rest", "unknown")
#: The λ rule of :func:`identify` when none is named (with its method, ``"matern"``): the
#: Matérn-3/2 force prior, λ and corner by maximum likelihood, the best measured over the
#: Table 4 grid (``vbi study uncertainty``, 150 crossings, docs/uncertainty.md: force RMSE
#: 4.65 % against GCV's 4.74 % and the L-curve's 5.54 %, IRI error 0.49 % against 0.83 % and
#: 3.32 %, force bands covering 94.9–96.2 % in every cell, IRI within ±2 % at every speed).
#: The studies that reproduce the paper name ``lam="lcurve"`` (its Eq. 12–13) explicitly.
DEFAULT_LAM_RULE = "matern-ml"
#: The λ rule when none is named and the vehicle has statically indeterminate axle forces,
#: which the latent-force priors refuse (the shipped trucks, docs/uncertainty.md):
#: generalised cross-validation with the random-walk prior (method ``"dp"``), the best of
#: the random-walk rules (force RMSE 4.74 %, IRI error 0.83 %).
FALLBACK_LAM_RULE = "gcv"
#: Fewest samples accepted in a record.
MIN_SAMPLES = 4
#: Default grid: log-uniform, 4 values a decade from 10^-6 to 10^4 times λ_ref.
_GRID_DECADES = (-6.0, 4.0)
#: λ values of :func:`default_lam_grid`.
GRID_POINTS = 41


def default_lam_grid(vehicle: Vehicle) -> np.ndarray:
    """Default λ grid of the rules: 41 values log-uniform over 10 decades [(m/s²)² / N²].

    From ``10⁻⁶ λ_ref`` to ``10⁴ λ_ref`` with ``λ_ref = 1 / m_total²``: a force ``ΔF`` on the
    vehicle changes its mean acceleration by ``ΔF / m_total``, so ``λ_ref`` weighs an
    acceleration misfit of one m/s² like the force increment that would cause it. The optimum
    moves with the noise level and the sampling rate (λ ∝ noise variance / force-increment
    variance), hence the wide grid; it reaches further down than up because the DP gains of a
    large λ converge slowly (dp module) and the over-smoothing arm of the L-curve is reached
    within a few decades of the corner.

    Parameters
    ----------
    vehicle : Vehicle

    Returns
    -------
    ndarray, shape (41,)
    """
    reference = 1.0 / vehicle.total_mass**2
    return reference * np.logspace(*_GRID_DECADES, GRID_POINTS)


def identify(
    measurement: Measurement,
    vehicle: Vehicle | str | os.PathLike,
    *,
    lam: str | float | Any = None,
    lam_grid: Any = None,
    method: str | None = None,
    initial_state: str = "rest",
    drift_correction: tuple[float, float] | None = None,
    noise_std: float | Any = None,
    draws: int = 0,
) -> Identification:
    """Identify the dynamic axle forces and the profile under each wheel (paper §2.3–2.4).

    Minimises Eq. (11), ``Σ_j ‖d_j − Q X̂_j‖² + λ Σ_j ‖r_j‖²`` subject to Eq. (9), with
    ``W = I`` and ``B = λ I`` in SI units, and recovers the displacement under each wheel from
    Eq. (3): ``w_v = y_u − F_t / K_t`` for a tyre, the suspension law for a rigid wheel.

    Parameters
    ----------
    measurement : Measurement
        Accelerometer record (``signals`` (n_samples, n_sensors) [m/s²], ``fs``, ``speed``,
        ``sensors``, ``axle_positions``); at least as many channels as axles.
    vehicle : Vehicle, str or path
        The vehicle model, or a shipped name / TOML file for :func:`vbi.load_vehicle`.
    lam : str, float or array_like, optional
        λ [(m/s²)² / N²]: a rule of :data:`vbi.identification.LAM_RULES` (``"lcurve"``: the
        paper's, ``"gcv"``, ``"ml"``, ``"road-ml"``, ``"matern-ml"``, ...), one value (> 0),
        or an increasing grid on which the L-curve chooses. Default :data:`DEFAULT_LAM_RULE`
        (the Matérn-3/2 force prior), or :data:`FALLBACK_LAM_RULE` for a vehicle with
        statically indeterminate axle forces, which that prior does not support (the rule
        taken is ``lam_rule`` of the result, the reason ``info["default_rule"]``).
    lam_grid : array_like, optional
        Increasing grid (> 0) for the rules; default :func:`default_lam_grid`. Only with a rule.
    method : str, optional
        A method of :data:`vbi.identification.METHODS`: ``"dp"`` (dynamic programming) or
        ``"smoother"`` (the equivalent Rauch–Tung–Striebel smoother, which also gives the
        posterior standard deviations), both under the random-walk force prior of Eq. (11);
        ``"road"``, the road-driven prior (:mod:`vbi.identification.road`), which also
        estimates the roughness G_d(n0); ``"latent"``, ``"matern"``, ``"matern-tail"``, the
        latent-force priors (:mod:`vbi.identification.latent`). Default: the method of the λ
        rule (``"matern"`` for ``"matern-ml"``, ``"road"`` for ``"road-ml"``, ...; ``"dp"``
        for the random-walk rules and a given λ).
    initial_state : {"rest", "unknown"}
        See the module docstring. The random-walk prior (``"dp"``, ``"smoother"``) only: the
        road and latent-force priors (the default ``"matern"`` among them) start from their
        stationary filter, a record read as a window of a longer drive, whatever this says
        (:mod:`vbi.identification.road`, :mod:`vbi.identification.latent`).
    drift_correction : (float, float), optional
        Road coordinates ``x_a < x_b`` [m]: subtract from each wheel's displacement the line
        through its values there (paper's laboratory correction, between bridge entry and exit).
    noise_std : float or array_like, optional
        Measurement noise standard deviation [m/s²] for the smoother (one value, or one per
        channel, whose mean square is used since Eq. (11) weighs channels equally); default
        estimated. Only with ``method="smoother"`` or ``lam="ml"``.
    draws : int, default 0
        Posterior draws of the displacement under each wheel for profile bands and IRI
        intervals (:mod:`vbi.identification.posterior`), kept in
        ``info["contact_displacement_draws"]``, with ``contact_displacement_std`` from them;
        only the methods with draws take them (``"road"``, ``"latent"``, ``"matern"``,
        ``"matern-tail"``; :data:`~vbi.identification.registry.DEFAULT_DRAWS` = 200 is enough
        for a 90 % interval). They are asked for because they cost most of these methods'
        time (the Matérn prior on the default record: 0.50 of 0.65 s).

    Returns
    -------
    Identification

    Raises
    ------
    ParameterError
        Bad values: fewer channels than axles, sensors that the vehicle does not have, a
        record shorter than 4 samples, λ <= 0, a grid that is not increasing, unknown rule or
        method, a drift-correction interval outside the record.
    TypeError
        Arguments of the wrong type, unknown keyword arguments.
    """
    started = _time.perf_counter()
    if not isinstance(measurement, Measurement):
        raise ParameterTypeError(
            f"measurement must be a vbi Measurement (Response.measure() or Measurement(...)), "
            f"got {type(measurement).__name__}"
        )
    vehicle = _resolve_vehicle(vehicle)
    sensors = vehicle.check_sensors(measurement.sensors)
    n_samples = measurement.n_samples
    if measurement.axle_positions.shape[1] != vehicle.n_axles:
        raise ParameterError(
            f"measurement.axle_positions has {measurement.axle_positions.shape[1]} axles but "
            f"vehicle {vehicle.name!r} has {vehicle.n_axles}"
        )
    if n_samples < MIN_SAMPLES:
        raise ParameterError(
            f"measurement has {n_samples} samples; identification needs at least {MIN_SAMPLES}"
        )
    initial_state = _checks.choice("initial_state", initial_state, INITIAL_STATES)
    _parallel.threads()  # VBI_THREADS refused here if malformed, whatever path runs
    rule, lam_value, grid = _parse_lam(lam, lam_grid, vehicle)
    method = registry.method_of(rule) if method is None else method
    estimator = registry.get_method(method)
    drift = _parse_drift(drift_correction)
    noise_variance = _parse_noise(noise_std, method, rule, len(sensors))
    n_draws = _parse_draws(draws, method)

    system = vehicle_state_space(vehicle, sensors, measurement.fs)
    indeterminate = require_identifiable(vehicle, sensors).indeterminate  # names missing sensors
    data = measurement.signals
    if initial_state == "rest":  # static equilibrium: X̂_1 = 0 with g_1 = 0 known
        start, force_known = np.zeros(system.n_state), True
    else:
        start, force_known = None, False
    info: dict[str, Any] = {"initial_state": initial_state, "drift_correction": drift,
                            "indeterminate_forces": indeterminate}
    if lam is None:
        info["default_rule"] = (
            f"{rule}: the default rule {DEFAULT_LAM_RULE!r} does not support vehicles with "
            f"statically indeterminate axle forces" if rule != DEFAULT_LAM_RULE
            else f"{rule}: the default rule")

    problem = registry.Problem(system=system, data=data, vehicle=vehicle, initial_state=start,
                               initial_force_known=force_known, noise_variance=noise_variance,
                               speed=measurement.speed, draws=n_draws,
                               axle_positions=measurement.axle_positions)
    curve, scores = None, {}
    if rule != "given":  # a λ rule of the registry chooses λ on the grid
        choice = registry.get_lam_rule(rule)(problem, grid)
        lam_value, curve = choice.lam, choice.lcurve
        info["n_lam"] = grid.size
        if choice.scores is not None:
            scores[rule] = np.asarray(choice.scores)
            info["lam_grid"] = grid  # the λ of the scores
    info["time_lam"] = _time.perf_counter() - started

    estimate = estimator(problem, lam_value)
    at_samples = bool(estimate.info.pop("forces_at_samples", False))  # else held over steps
    info.update(estimate.info)
    n_dof = system.n_dof
    forces = -estimate.states[:, system.force_slice]  # g = −F (§2.3)
    if not at_samples:  # step-held forces of Eq. (9)
        forces = sample_forces(system, forces)
    force_std = estimate.force_std
    if force_std is not None and not at_samples:
        force_std = sample_forces(system, force_std)  # upper bound, see sample_forces
    states = estimate.states[:, : 2 * n_dof]
    contact = contact_displacement(vehicle, states[:, :n_dof], forces, measurement.fs)
    if drift is not None:
        contact = linear_drift_correction(contact, measurement.axle_positions, *drift)
    info["time_total"] = _time.perf_counter() - started
    logger.info("identify: λ = %.4g (%s), %d samples, %.3f s", lam_value, rule, n_samples,
                info["time_total"])
    return Identification(
        time=measurement.time,
        axle_positions=measurement.axle_positions,
        sensors=sensors,
        fs=measurement.fs,
        speed=measurement.speed,
        method=method,
        forces=forces,
        states=states,
        contact_displacement=contact,
        lam=float(lam_value),
        lam_rule=rule,
        lcurve=curve,
        scores=scores,
        force_std=force_std,
        contact_displacement_std=estimate.contact_displacement_std,
        info=info,
    )


def sample_forces(system: AugmentedStateSpace, step_forces: np.ndarray) -> np.ndarray:
    """Forces at the sample times from the forces held over each step in Eq. (9).

    Eq. (9) holds ``g_j`` constant over ``[t_j, t_{j+1}]``. Where no channel sees the forces
    directly (``Q_g = 0``: body accelerometers over axles with unsprung masses, the paper's
    layout) the data constrain ``g_j`` only through the motion over that step, so ``g_j``
    estimates the mean force over it, ``F(t_j + h/2)`` to second order; the force at ``t_j`` is
    then ``(g_{j−1} + g_j) / 2``, also second order (the first sample keeps ``g_1``). Taking
    ``g_j`` itself would lag by half a step, a first-order error (1 % of the peak dynamic force
    for the half-car at 1000 Hz). Where a channel sees the forces directly (``Q_g ≠ 0``: the
    rigid-wheel vehicles) ``d_j = Q X̂_j`` ties ``g_j`` to ``t_j`` and it is returned as it is.
    Applied to standard deviations the same average is an upper bound (triangle inequality).

    Parameters
    ----------
    system : AugmentedStateSpace
    step_forces : ndarray, shape (n_samples, n_forces) [N]

    Returns
    -------
    ndarray, shape (n_samples, n_forces) [N]
    """
    if np.any(system.observation[:, system.force_slice] != 0.0):
        return step_forces
    forces = step_forces.copy()
    forces[1:] = 0.5 * (step_forces[:-1] + step_forces[1:])  # F(t_j) ≈ (g_{j−1} + g_j) / 2
    return forces


def _resolve_vehicle(vehicle: Any) -> Vehicle:
    if isinstance(vehicle, Vehicle):
        return vehicle
    if isinstance(vehicle, (str, os.PathLike)):
        from vbi.parameters import load_vehicle

        return load_vehicle(vehicle)
    raise ParameterTypeError(
        f"vehicle must be a vbi Vehicle, a shipped vehicle name or a path to a TOML file, "
        f"got {type(vehicle).__name__}"
    )


def _check_grid(name: str, values: Any) -> np.ndarray:
    grid = _checks.finite_array(name, values, ndim=1)
    if grid.size < lcurve.MIN_GRID:
        raise ParameterError(
            f"{name} must hold at least {lcurve.MIN_GRID} values, got {grid.size}"
        )
    if not (grid > 0.0).all():
        raise ParameterError(f"{name} must be > 0, got min {grid.min()!r}")
    if not (np.diff(grid) > 0.0).all():
        i = int(np.argmax(np.diff(grid) <= 0.0))
        raise ParameterError(
            f"{name} must be strictly increasing, but {name}[{i}] = {grid[i]!r} >= "
            f"{name}[{i + 1}] = {grid[i + 1]!r}"
        )
    return grid


def default_lam_rule(vehicle: Vehicle) -> str:
    """The λ rule :func:`identify` takes for ``vehicle`` when none is named:
    :data:`DEFAULT_LAM_RULE`, or :data:`FALLBACK_LAM_RULE` if the vehicle has statically
    indeterminate axle forces (which the latent-force priors refuse)."""
    return FALLBACK_LAM_RULE if indeterminate_forces(vehicle).shape[1] else DEFAULT_LAM_RULE


def method_for(lam: Any, method: str | None, vehicle: Vehicle | None = None) -> str:
    """The method :func:`identify` uses for its arguments ``lam`` and ``method``: ``method``
    if named, else the method of the rule (:func:`vbi.identification.registry.method_of`;
    ``lam`` None: the default rule for ``vehicle``, :data:`DEFAULT_LAM_RULE` without one; a
    value or a grid: ``"dp"``)."""
    if method is not None:
        return method
    if lam is None:
        lam = DEFAULT_LAM_RULE if vehicle is None else default_lam_rule(vehicle)
    return registry.method_of(lam if isinstance(lam, str) else "given")


def _parse_lam(lam: Any, lam_grid: Any, vehicle: Vehicle) -> tuple[str, float | None, Any]:
    """Return ``(rule, λ or None, grid or None)``, rejecting conflicting arguments."""
    if lam is None:
        lam = default_lam_rule(vehicle)
    if isinstance(lam, str):
        rule = _checks.choice("lam", lam, registry.LAM_RULES)
        grid = default_lam_grid(vehicle) if lam_grid is None else _check_grid("lam_grid", lam_grid)
        return rule, None, grid
    if lam_grid is not None:
        rules = ", ".join(map(repr, registry.LAM_RULES))
        raise ParameterError(
            f"lam_grid is only used with a rule (lam = one of {rules}); got lam={lam!r} as "
            "well: pass the grid as lam for the L-curve on it, or drop lam_grid"
        )
    if np.ndim(lam) == 0:
        return "given", _checks.positive("lam", lam), None
    return "lcurve", None, _check_grid("lam", lam)


def _parse_drift(drift: Any) -> tuple[float, float] | None:
    if drift is None:
        return None
    if isinstance(drift, str) or np.ndim(drift) != 1 or len(drift) != 2:
        raise ParameterError(
            f"drift_correction must be two road coordinates (x_a, x_b) [m], got {drift!r}"
        )
    x_a = _checks.real("drift_correction[0]", drift[0])
    x_b = _checks.real("drift_correction[1]", drift[1])
    if not x_a < x_b:
        raise ParameterError(f"drift_correction must have x_a < x_b, got ({x_a}, {x_b})")
    return x_a, x_b


def _parse_draws(draws: Any, method: str) -> int:
    """The number of posterior draws, > 0 only for a method that draws."""
    draws = _checks.non_negative_int("draws", draws)
    users = registry.draw_users()
    if draws and method not in users:
        raise ParameterError(
            f"draws is used only by the methods with posterior draws "
            f"({', '.join(map(repr, users))}), got draws={draws} with method={method!r}")
    return draws


def _parse_noise(noise_std: Any, method: str, rule: str, n_sensors: int) -> float | None:
    """Noise variance for the entries that use it [(m/s²)²], from one or more std."""
    if noise_std is None:
        return None
    users = registry.noise_variance_users()
    if method not in users["method"] and rule not in users["lam"]:
        accepted = " and ".join(f"{kind}={name!r}" for kind, names in users.items()
                                for name in names)
        raise ParameterError(
            f"noise_std is used only by {accepted}, got method={method!r} and lam rule {rule!r}"
        )
    std = np.atleast_1d(_checks.finite_array("noise_std", noise_std))
    if std.ndim != 1 or std.size not in (1, n_sensors):
        raise ParameterError(
            f"noise_std must be one value or one per channel ({n_sensors}), got shape {std.shape}"
        )
    if not (std > 0.0).all():
        raise ParameterError(f"noise_std must be > 0, got {noise_std!r}")
    return float(np.mean(std**2))  # W = I in Eq. (11): one variance for all channels
