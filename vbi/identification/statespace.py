"""Discrete augmented state space of a vehicle for force identification (paper Eq. 9–10).

Continuous model (Eq. 1–2): ``M_v ÿ + C_v ẏ + K_v y = L g`` with ``g = −F`` the negated dynamic
contact forces, one per axle. The state is ``X = {y, ẏ}`` and the augmented state
``X̂ = {y, ẏ, g}`` (``n_state = 2 n_dof + n_axles``). Over one sample step ``h`` the forces are
held constant and change by ``r_j`` between samples (first-order Tikhonov unknown):

    X̂_{j+1} = T X̂_j + P r_j,   T = [[M, G], [0, I]],   P = [0; I]              (Eq. 9)

``M = e^{A h}`` and ``G = ∫_0^h e^{A s} ds B`` (Eq. 10 writes ``G = A⁻¹ (M − I) B``). Without the
contact springs ``K_v`` is singular (the free vehicle has rigid-body modes) and so is ``A``; both
blocks therefore come from one exponential of the block matrix ``[[A, B], [0, 0]] h`` (Van Loan),
which is exact and needs no inverse (:func:`vbi._lti.zero_order_hold`).

Measurements are accelerations ``d_j = Q X̂_j`` with ``Q = S M_v⁻¹ [−K_v, −C_v, L]`` (Eq. 1 solved
for ``ÿ``), so any layout of at least ``n_axles`` accelerometers is accepted. Its ``g`` columns
are zero for sensors on masses that no contact force acts on directly (the body of the half-car):
those channels see the forces only through the dynamics, which Eq. (9) carries.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from vbi import _lti
from vbi.errors import ParameterError
from vbi.vehicle import Vehicle


@dataclass(frozen=True)
class AugmentedStateSpace:
    """Discrete augmented model ``X̂_{j+1} = T X̂_j + P r_j``, ``d_j = Q X̂_j``.

    Attributes
    ----------
    transition : ndarray, shape (n_state, n_state)
        ``T = [[M, G], [0, I]]`` (Eq. 9).
    input_matrix : ndarray, shape (n_state, n_forces)
        ``P = [0; I]``: the force increments enter the force part of the state.
    observation : ndarray, shape (n_sensors, n_state) [m/s² per state unit]
        ``Q`` with ``d_j = Q X̂_j``.
    continuous : ndarray, shape (n_state, n_state) [1/s]
        ``[[A, B], [0, 0]]``, the continuous generator of ``X̂`` with ``g`` held constant.
    time_step : float [s]
        ``h``.
    n_dof : int
        Vehicle DOFs; ``X̂ = {y (n_dof), ẏ (n_dof), g (n_forces)}``.
    """

    transition: np.ndarray
    input_matrix: np.ndarray
    observation: np.ndarray
    continuous: np.ndarray
    time_step: float
    n_dof: int

    @property
    def n_state(self) -> int:
        """Length of the augmented state ``X̂``."""
        return self.transition.shape[0]

    @property
    def n_forces(self) -> int:
        """Number of identified forces (one per axle)."""
        return self.input_matrix.shape[1]

    @property
    def n_sensors(self) -> int:
        """Number of measured channels."""
        return self.observation.shape[0]

    @property
    def force_slice(self) -> slice:
        """Position of ``g`` inside ``X̂``."""
        return slice(2 * self.n_dof, self.n_state)


def continuous_generator(
    mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray, load: np.ndarray
) -> np.ndarray:
    """Generator ``[[A, B], [0, 0]]`` of ``X̂ = {y, ẏ, g}`` for ``M ÿ + C ẏ + K y = L g``.

    Parameters
    ----------
    mass, damping, stiffness : ndarray, shape (n_dof, n_dof)
        ``M_v`` [kg], ``C_v`` [N s/m], ``K_v`` [N/m] (``K_v`` may be singular).
    load : ndarray, shape (n_dof, n_forces)
        ``L``: where the forces ``g`` act.

    Returns
    -------
    ndarray, shape (2 n_dof + n_forces, 2 n_dof + n_forces) [1/s]
    """
    n_dof, n_forces = load.shape
    inverse_mass = np.linalg.inv(mass)
    generator = np.zeros((2 * n_dof + n_forces,) * 2)
    generator[:n_dof, n_dof : 2 * n_dof] = np.eye(n_dof)  # Eq. (10): A = [[0, I], ...
    generator[n_dof : 2 * n_dof, :n_dof] = -inverse_mass @ stiffness  # ... [−M⁻¹K, ...
    generator[n_dof : 2 * n_dof, n_dof : 2 * n_dof] = -inverse_mass @ damping  # ... −M⁻¹C]]
    generator[n_dof : 2 * n_dof, 2 * n_dof :] = inverse_mass @ load  # B = [0; M⁻¹ L]
    return generator


def discretise(
    mass: np.ndarray,
    damping: np.ndarray,
    stiffness: np.ndarray,
    load: np.ndarray,
    sensor_matrix: np.ndarray,
    time_step: float,
) -> AugmentedStateSpace:
    """Build the discrete augmented model of Eq. (9)–(10) from the vehicle matrices.

    Parameters
    ----------
    mass, damping, stiffness : ndarray, shape (n_dof, n_dof)
        ``M_v``, ``C_v``, ``K_v`` with the contact elements excluded.
    load : ndarray, shape (n_dof, n_forces)
        ``L``, the contact matrix.
    sensor_matrix : ndarray, shape (n_sensors, n_dof)
        ``S`` with sensor accelerations ``a = S ÿ``.
    time_step : float [s]
        Sample interval ``h = 1 / fs``.

    Returns
    -------
    AugmentedStateSpace
    """
    n_dof, n_forces = load.shape
    generator = continuous_generator(mass, damping, stiffness, load)
    x = slice(0, 2 * n_dof)  # {y, ẏ}
    # Eq. (9)–(10): T = [[M, G], [0, I]] with M = e^{A h}, G = ∫_0^h e^{A s} ds B (no A⁻¹)
    transition = np.eye(2 * n_dof + n_forces)
    transition[x, :] = np.hstack(
        _lti.zero_order_hold(generator[x, x], generator[x, 2 * n_dof :], time_step)
    )
    input_matrix = np.zeros((2 * n_dof + n_forces, n_forces))
    input_matrix[2 * n_dof :, :] = np.eye(n_forces)  # Eq. (9): P = [0; I]
    # d_j = S ÿ_j = S M_v⁻¹ (−K_v y − C_v ẏ + L g) = Q X̂_j  (Eq. 1)
    observation = sensor_matrix @ generator[n_dof : 2 * n_dof, :]
    return AugmentedStateSpace(
        transition=transition,
        input_matrix=input_matrix,
        observation=observation,
        continuous=generator,
        time_step=float(time_step),
        n_dof=n_dof,
    )


def vehicle_state_space(
    vehicle: Vehicle, sensors: Sequence[str], fs: float
) -> AugmentedStateSpace:
    """Augmented discrete model of ``vehicle`` measured by ``sensors`` at ``fs``.

    Parameters
    ----------
    vehicle : Vehicle
    sensors : sequence of str
        Sensor layout (``"body1"``, ``"axle2"``, ...); at least ``vehicle.n_axles`` channels.
    fs : float [Hz]
        Sampling frequency.

    Raises
    ------
    ParameterError
        If there are fewer channels than forces.
    """
    sensors = vehicle.check_sensors(sensors)
    if len(sensors) < vehicle.n_axles:
        raise ParameterError(
            f"sensors: force identification needs at least as many channels as forces "
            f"({vehicle.n_axles} axles), got {len(sensors)} ({', '.join(sensors)})"
        )
    system = discretise(
        vehicle.mass_matrix,
        vehicle.damping_matrix,
        vehicle.stiffness_matrix,
        vehicle.contact_matrix,
        vehicle.sensor_matrix(sensors),
        1.0 / fs,
    )
    return system


@dataclass(frozen=True)
class ObservableSplit:
    """Orthogonal split ``X̂ = V z + U u`` into an observable part ``z`` and rigid-body part ``u``.

    The rigid-body modes of the free vehicle (``K_v φ = C_v φ = 0``: for the half-car, bounce and
    pitch with the suspensions undeflected) displace or move the vehicle without any acceleration,
    so ``U = span{(φ, 0, 0), (0, φ, 0)}`` is invariant under ``T`` and lies in the kernel of
    ``Q``. In the coordinates ``(z, u)`` (Kalman decomposition)::

        z_{j+1} = T_z z_j + P_z r_j,           d_j = Q_z z_j
        u_{j+1} = T_uz z_j + T_u u_j

    The data determine ``z`` only; ``u`` (a rigid-body offset and velocity at the start, hence
    a drift that is linear in time) has to come from the initial state. Solving Eq. (11) for
    ``z`` alone also keeps the Riccati recursion stable: with ``u`` included, rounding errors in
    the unobservable directions grow through the Jordan blocks of ``T`` (eigenvalue 1).

    Attributes
    ----------
    observable_basis : ndarray, shape (n_state, n_z)
        ``V``, orthonormal; its last ``n_forces`` columns are the unit vectors of ``g``.
    rigid_basis : ndarray, shape (n_state, n_u)
        ``U``, orthonormal (``n_u = 2 n_rigid``; ``n_u = 0`` for a vehicle fixed to ground).
    transition, input_matrix, observation : ndarray
        ``T_z = Vᵀ T V``, ``P_z = Vᵀ P``, ``Q_z = Q V``.
    coupling, rigid_transition : ndarray
        ``T_uz = Uᵀ T V`` and ``T_u = Uᵀ T U``.
    """

    observable_basis: np.ndarray
    rigid_basis: np.ndarray
    transition: np.ndarray
    input_matrix: np.ndarray
    observation: np.ndarray
    coupling: np.ndarray
    rigid_transition: np.ndarray


def observable_split(system: AugmentedStateSpace) -> ObservableSplit:
    """Split ``system`` into its observable part and its rigid-body modes (see ObservableSplit)."""
    n, n_x, n_f = system.n_dof, system.n_state, system.n_forces
    acceleration_rows = system.continuous[n : 2 * n, : 2 * n]  # [−M⁻¹K, −M⁻¹C]
    # rigid-body modes: K_v φ = 0 and C_v φ = 0 (null space of the stacked blocks)
    modes = scipy.linalg.null_space(
        np.vstack([acceleration_rows[:, :n], acceleration_rows[:, n:]]), rcond=1e-12
    )
    n_rigid = modes.shape[1]
    rigid = np.zeros((n_x, 2 * n_rigid))
    rigid[:n, :n_rigid] = modes  # rigid-body displacement
    rigid[n : 2 * n, n_rigid:] = modes  # rigid-body velocity
    observable = np.zeros((n_x, n_x - 2 * n_rigid))
    if n_rigid:
        complement = scipy.linalg.null_space(modes.T)
    else:
        complement = np.eye(n)
    n_c = complement.shape[1]
    observable[:n, :n_c] = complement
    observable[n : 2 * n, n_c : 2 * n_c] = complement
    observable[2 * n :, 2 * n_c :] = np.eye(n_f)
    T, P, Q = system.transition, system.input_matrix, system.observation
    return ObservableSplit(
        observable_basis=observable,
        rigid_basis=rigid,
        transition=observable.T @ T @ observable,
        input_matrix=observable.T @ P,
        observation=Q @ observable,
        coupling=rigid.T @ T @ observable,
        rigid_transition=rigid.T @ T @ rigid,
    )


def rigid_body_motion(
    split: ObservableSplit, z: np.ndarray, start: np.ndarray, time_step: float
) -> np.ndarray:
    """Rigid-body coordinates ``u_j`` from ``u_{j+1} = T_uz z_j + T_u u_j`` (see ObservableSplit).

    ``T_u = [[I, h I], [0, I]]`` exactly (rigid displacement advances by ``h`` times rigid
    velocity), so the recursion is :func:`vbi._lti.double_integrator`.

    Parameters
    ----------
    split : ObservableSplit
    z : ndarray, shape (n_samples, ..., n_z)
        Observable coordinates ``z_j``.
    start : ndarray, shape (n_u,)
        ``u_1``.
    time_step : float [s]
        ``h``.

    Returns
    -------
    ndarray, shape (n_samples, ..., n_u)

    Raises
    ------
    SolverError
        If ``T_u`` is not ``[[I, h I], [0, I]]`` (the rigid-body modes are not free).
    """
    return _lti.double_integrator(split.rigid_transition, z[:-1] @ split.coupling.T, start,
                                  time_step)
