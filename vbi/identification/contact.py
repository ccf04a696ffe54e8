"""Displacement under each wheel from the identified forces and states (paper §2.4, Eq. 3–4).

Every axle has one contact element (docs/architecture.md) with force
``F = k_c (Lᵀy − w_v) + c_c (Lᵀẏ − ẇ_v)``. Writing ``e = Lᵀy − w_v`` for its deflection,

    k_c e + c_c ė = F                                                             (Eq. 3)

* a tyre without damping (the half-car, paper Eq. 3): ``e = F / K_t``, so
  ``w_v = y_u − F_t / K_t``;
* a damped contact element (the rigid-wheel laboratory vehicles, whose suspension is the contact
  element: its suspension law, paper Eq. 3): ``ė = (F − k_c e) / c_c``, a stable first-order
  relation with time constant ``τ = c_c / k_c``. It is integrated exactly for ``F`` linear
  between samples, starting from the quasi-static deflection ``e_1 = F_1 / k_c``; an error in that
  start decays as ``e^{−t/τ}``.

Off the bridge ``w_v`` is the road profile ``r`` (Eq. 4 with ``w_b = 0``).

Drift. Accelerations do not see the rigid-body position and velocity of the vehicle, so unless
the record starts at rest on level ground ``w_v`` carries an error that is linear in time (hence
in road coordinate at constant speed). :func:`linear_drift_correction` removes it as the paper
does for the laboratory runs: it subtracts, for each wheel, the straight line through its
displacements at two road coordinates ``x_a < x_b`` (for the laboratory, bridge entry and exit),
so the corrected ``w_v`` is zero at both (:func:`vbi.profiles.remove_chord`, the one drift
reference of vbi).
"""

from __future__ import annotations

import numpy as np

from vbi.errors import ParameterError
from vbi.profiles import remove_chord
from vbi.vehicle import Vehicle


def deflection_step(stiffness: np.ndarray, damping: np.ndarray, h: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients of the exact step of ``k_c e + c_c ė = F`` over ``h`` [s] for a force linear
    between samples: ``e_{j+1} = a e_j + (1 − a − b) u_j + b u_{j+1}`` with ``u = F / k_c``,
    ``a = e^{−h/τ}``, ``b = 1 − τ (1 − a) / h``, ``τ = c_c / k_c`` [s].

    Parameters
    ----------
    stiffness, damping : ndarray, shape (k,) [N/m], [N s/m]
        ``k_c`` and ``c_c`` (> 0) of damped contact elements.
    h : float [s]

    Returns
    -------
    a, b : ndarray, shape (k,) [-]
    """
    tau = np.asarray(damping, dtype=float) / np.asarray(stiffness, dtype=float)
    a = np.exp(-h / tau)
    return a, 1.0 - tau * (1.0 - a) / h


def contact_deflection(vehicle: Vehicle, forces: np.ndarray, fs: float) -> np.ndarray:
    """Deflection ``e = Lᵀy − w_v`` of each contact element from its force (Eq. 3).

    Parameters
    ----------
    vehicle : Vehicle
    forces : ndarray, shape (..., n_samples, n_axles) [N]
        Dynamic tyre forces, positive in extension; leading axes (e.g. posterior draws) are
        records of their own.
    fs : float [Hz]
        Sampling frequency.

    Returns
    -------
    ndarray, shape (..., n_samples, n_axles) [m]
    """
    stiffness, damping = vehicle.contact_stiffness, vehicle.contact_damping
    deflection = forces / stiffness  # Eq. (3), undamped: e = F / k_c
    h = 1.0 / fs
    damped = np.flatnonzero(damping > 0.0)
    if damped.size:
        import scipy.signal  # only for damped contact elements (scipy.signal is slow to import)
    for axle, a, b in zip(damped, *deflection_step(stiffness[damped], damping[damped], h),
                          strict=True):
        # exact for F linear over [t_j, t_{j+1}], u = F / k_c:
        # e_{j+1} = a e_j + (1 − a) u_j + b (u_{j+1} − u_j) = a e_j + (1 − a − b) u_j + b u_{j+1}
        u = deflection[..., axle]
        e0 = u[..., :1]  # quasi-static start
        filtered, _ = scipy.signal.lfilter(
            [b, 1.0 - a - b], [1.0, -a], u[..., 1:], axis=-1, zi=a * e0 + (1.0 - a - b) * e0
        )
        deflection[..., axle] = np.concatenate([e0, filtered], axis=-1)
    return deflection


def contact_displacement(
    vehicle: Vehicle, displacement: np.ndarray, forces: np.ndarray, fs: float
) -> np.ndarray:
    """``w_v = Lᵀy − e`` under each wheel (Eq. 3–4).

    Parameters
    ----------
    vehicle : Vehicle
    displacement : ndarray, shape (n_samples, n_dof) [m, rad]
        Identified vehicle DOFs ``y`` from static equilibrium.
    forces : ndarray, shape (n_samples, n_axles) [N]
        Identified dynamic tyre forces, positive in extension.
    fs : float [Hz]

    Returns
    -------
    ndarray, shape (n_samples, n_axles) [m]
    """
    return displacement @ vehicle.contact_matrix - contact_deflection(vehicle, forces, fs)


def linear_drift_correction(
    displacement: np.ndarray, positions: np.ndarray, x_a: float, x_b: float
) -> np.ndarray:
    """Subtract from each wheel's displacement the line through its values at ``x_a``, ``x_b``.

    Parameters
    ----------
    displacement : ndarray, shape (n_samples, n_axles) [m]
        Displacement under each wheel.
    positions : ndarray, shape (n_samples, n_axles) [m]
        Road coordinate of each wheel, increasing in time.
    x_a, x_b : float [m]
        Road coordinates, ``x_a < x_b``, both passed by every wheel during the record.

    Returns
    -------
    ndarray, shape (n_samples, n_axles) [m]
        Corrected displacement, zero at ``x_a`` and ``x_b`` for every wheel.
    """
    if not x_a < x_b:
        raise ParameterError(
            f"drift_correction must be (x_a, x_b) with x_a < x_b, got ({x_a}, {x_b})"
        )
    corrected = np.empty_like(displacement)
    for axle in range(displacement.shape[1]):
        x = positions[:, axle]
        if x_a < x[0] or x_b > x[-1]:
            raise ParameterError(
                f"drift_correction ({x_a}, {x_b}) m must lie within the path of every wheel; "
                f"axle {axle + 1} covers [{x[0]:.6g}, {x[-1]:.6g}] m"
            )
        corrected[:, axle] = remove_chord(x, displacement[:, axle], x_a, x_b)
    return corrected
