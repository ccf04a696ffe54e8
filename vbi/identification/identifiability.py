"""Which axle forces a sensor layout can identify, from the vehicle matrices (Eq. 1–2, 9).

Two conditions decide it, both independent of the road and of λ:

1. **Dynamic rank** (left invertibility). In Laplace form Eq. (1) gives the measured
   accelerations ``d(s) = H(s) g(s)`` with ``H(s) = s² S (M_v s² + C_v s + K_v)⁻¹ L``
   (shape n_sensors × n_axles). Unless ``H`` has full column rank at a generic ``s`` some
   combination of forces leaves no trace in the data at any frequency, and no λ can recover it.
   Accelerometers on one rigid body see at most its two motions (bounce, pitch), so body
   sensors alone identify at most as many forces as the bodies have independent motions: two
   for a rigid truck whatever its axle count, three for a tractor–semitrailer. Axle
   accelerometers see their tyre force directly. The tyres of a walking-beam group act on the
   vehicle only through the group's bounce and pitch (``L`` loses rank), so no sensor separates
   more than two forces of a group: only their resultant and moment.
2. **Static determinacy**. A constant force combination that is self-equilibrated on the free
   vehicle (``φᵀ L g = 0`` for every rigid-body mode ``K_v φ = C_v φ = 0``) only deflects the
   suspensions: nothing accelerates. Such combinations exist when a vehicle has more axles than
   rigid-body modes: the load sharing of a rigid body on three or more axles (truck3: one
   combination, the tandem against the steer axle) or of a trailer on its tridem and the fifth
   wheel (truck5: two). Their slow part is invisible to every accelerometer; the regularisation
   of Eq. (11) holds it near its start value. On rough roads it is not small (a third of the
   dynamic force energy of truck3, 44 % for truck5 on class A, from the quasi-static load
   shifts over the road's curvature), so forces are scored on their *determinate part*, the
   projection that removes these combinations (:func:`determinate_part`).

:func:`require_identifiable` enforces the dynamic rank and names the sensors to add.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from vbi.errors import ParameterError
from vbi.vehicle import Vehicle

#: Relative singular-value threshold of the rank decisions.
_RANK_TOLERANCE = 1e-8


@dataclass(frozen=True)
class ForceIdentifiability:
    """What a sensor layout can identify of a vehicle's axle forces.

    Attributes
    ----------
    sensors : tuple of str
    rank : int
        Column rank of ``H(s)`` at a generic ``s``: the number of independent force
        combinations the layout sees.
    achievable_rank : int
        The rank with every accelerometer the vehicle can carry (< n_axles for a group).
    indeterminate : ndarray, shape (n_axles, n_indeterminate)
        Orthonormal basis of the statically indeterminate force combinations (condition 2).
    missing : tuple of str
        Sensors to add to reach ``achievable_rank`` (a smallest set found greedily, axle
        accelerometers first); empty when the layout already reaches it.
    """

    sensors: tuple[str, ...]
    rank: int
    achievable_rank: int
    indeterminate: np.ndarray
    missing: tuple[str, ...]

    @property
    def n_forces(self) -> int:
        """Number of axle forces."""
        return self.indeterminate.shape[0]

    @property
    def identifiable(self) -> bool:
        """True if the layout sees every force (full dynamic rank)."""
        return self.rank == self.n_forces


def _transfer(vehicle: Vehicle, sensor_matrix: np.ndarray) -> list[np.ndarray]:
    """``H(s)`` at two generic complex frequencies, columns scaled to unit norm.

    The normal rank is the rank at any ``s`` but finitely many, so the larger of the two ranks
    is it (two values guard against hitting a transmission zero by chance).
    """
    frequencies = vehicle.natural_frequencies()
    reference = 2.0 * np.pi * float(np.median(frequencies[frequencies > 0.0]))
    blocks = []
    for s in (reference * (0.37 + 1.13j), reference * (1.71 + 0.29j)):  # off the poles
        dynamic = vehicle.mass_matrix * s**2 + vehicle.damping_matrix * s + (
            vehicle.stiffness_matrix)
        transfer = s**2 * sensor_matrix @ np.linalg.solve(dynamic, vehicle.contact_matrix)
        blocks.append(transfer / np.linalg.norm(transfer, axis=0))
    return blocks


def _rank(matrices: list[np.ndarray]) -> int:
    ranks = []
    for matrix in matrices:
        values = np.linalg.svd(matrix, compute_uv=False)
        ranks.append(int(np.sum(values > _RANK_TOLERANCE * values.max())))
    return max(ranks)


def _all_sensors(vehicle: Vehicle) -> tuple[str, ...]:
    axles = [f"axle{i + 1}" for i, a in enumerate(vehicle.axles)
             if a.has_unsprung_mass or a.in_group]
    return tuple(axles) + vehicle.default_sensors


def indeterminate_forces(vehicle: Vehicle) -> np.ndarray:
    """Basis of the self-equilibrated force combinations, shape (n_axles, n_indeterminate).

    Columns ``n`` with ``φᵀ L n = 0`` for every rigid-body mode ``φ`` of the free vehicle
    (``K_v φ = C_v φ = 0``), orthonormal; zero columns for a statically determinate vehicle
    (the half-car, the laboratory vehicles).
    """
    rigid = scipy.linalg.null_space(np.vstack([vehicle.stiffness_matrix,
                                               vehicle.damping_matrix]), rcond=1e-12)
    if rigid.shape[1] == 0:
        return np.zeros((vehicle.n_axles, 0))
    return scipy.linalg.null_space(rigid.T @ vehicle.contact_matrix, rcond=1e-12)


def force_identifiability(vehicle: Vehicle, sensors: Sequence[str]) -> ForceIdentifiability:
    """Analyse what ``sensors`` on ``vehicle`` can identify (see the module docstring).

    Parameters
    ----------
    vehicle : Vehicle
    sensors : sequence of str
        ``"body<i>"``, ``"axle<i>"`` (see :meth:`vbi.vehicle.Vehicle.check_sensors`).

    Returns
    -------
    ForceIdentifiability
    """
    sensors = vehicle.check_sensors(sensors)
    candidates = _all_sensors(vehicle)

    def rank_of(layout):
        return _rank(_transfer(vehicle, vehicle.sensor_matrix(layout)))

    rank = rank_of(sensors)
    achievable = rank_of(tuple(dict.fromkeys(sensors + candidates)))
    layout, missing = sensors, []
    current = rank
    while current < achievable:  # greedy: the first candidate that raises the rank most
        gains = [(rank_of(layout + (name,)), -k, name) for k, name in enumerate(candidates)
                 if name not in layout]
        best, _, name = max(gains)
        layout, current = layout + (name,), best
        missing.append(name)
    return ForceIdentifiability(sensors=sensors, rank=rank, achievable_rank=achievable,
                                indeterminate=indeterminate_forces(vehicle),
                                missing=tuple(missing))


def require_identifiable(vehicle: Vehicle, sensors: Sequence[str]) -> ForceIdentifiability:
    """:func:`force_identifiability`, raising if the layout cannot see every axle force.

    Raises
    ------
    ParameterError
        Naming the sensors to add, or, for forces that act through a group, the group whose
        tyre forces no sensor can separate.
    """
    analysis = force_identifiability(vehicle, sensors)
    if analysis.identifiable:
        return analysis
    listed = ", ".join(analysis.sensors)
    seen = (f"sensors ({listed}) see only {analysis.rank} independent combinations of the "
            f"{analysis.n_forces} axle forces of vehicle {vehicle.name!r} (rank of the transfer "
            "from the forces to the accelerations)")
    if analysis.achievable_rank < analysis.n_forces:
        groups = sorted({a.group for a in vehicle.axles if a.in_group})
        members = {g: [str(i + 1) for i, a in enumerate(vehicle.axles) if a.group == g]
                   for g in groups}
        shared = "; ".join(
            f"axles {', '.join(members[g])} share group {g + 1}"
            + (f" ({vehicle.groups[g].name!r})" if vehicle.groups[g].name else "")
            for g in groups)
        raise ParameterError(
            f"{seen}. No sensor layout can do better than {analysis.achievable_rank}: {shared}, "
            "whose tyres act on the vehicle only through the group's bounce and pitch, so only "
            "the group's resultant force and moment are identifiable"
            + (f" (missing sensors for that: {', '.join(analysis.missing)})"
               if analysis.missing else ""))
    raise ParameterError(
        f"{seen}; add the accelerometer(s) {', '.join(analysis.missing)} (body sensors on one "
        "rigid body see at most its bounce and pitch; an axle accelerometer sees its tyre force)")


def determinate_part(forces: np.ndarray, indeterminate: np.ndarray) -> np.ndarray:
    """Forces with the statically indeterminate combinations removed.

    Parameters
    ----------
    forces : ndarray, shape (n_samples, n_axles) [N]
    indeterminate : ndarray, shape (n_axles, n_indeterminate)
        Orthonormal basis from :func:`indeterminate_forces`.

    Returns
    -------
    ndarray, shape (n_samples, n_axles) [N]
        ``F (I − N Nᵀ)``: the part that accelerations determine.
    """
    forces = np.asarray(forces, dtype=float)
    return forces - (forces @ indeterminate) @ indeterminate.T
