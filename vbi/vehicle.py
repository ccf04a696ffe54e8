"""Planar multi-axle vehicle model (paper §2.1.1, Eq. 1–3 and 5).

Degrees of freedom, in this order: body bounce ``y_s`` [m], body pitch ``θ_s`` [rad] (only with
two or more axles), then the hop ``y_u,i`` [m] of each axle that has an unsprung mass, front to
rear. All are measured from static equilibrium, ``y`` up, ``θ`` counter-clockwise (nose up) for a
vehicle travelling in +x.

Every axle has a suspension (spring ``K_s``, damper ``C_s``) and one *contact element* between
the vehicle and the road:

* an axle **with** an unsprung mass ``m_u``: the suspension joins the body point above the axle
  to the axle mass and is part of ``K_v``, ``C_v``; the contact element is the tyre (``K_t``,
  optional ``C_t``) between the axle mass and the road;
* an axle **without** one (a rigid wheel, as on the laboratory vehicles): the suspension itself is
  the contact element, between the body point above the axle and the road.

The contact elements are excluded from ``K_v`` and ``C_v`` (Eq. 1); their force is the dynamic
tyre force ``F_i = k_c,i (L_iᵀ y − w_v,i) + c_c,i (L_iᵀ ẏ − ẇ_v,i)`` (Eq. 3), positive in extension,
and the vehicle feels ``f_v = −L F`` (Eq. 2).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from vbi import _checks
from vbi.errors import ParameterError

#: Standard gravity [m/s²], used for the static axle loads.
GRAVITY = 9.81

#: Sensor names: "body<i>" (body point above axle i) or "axle<i>" (unsprung mass of axle i).
SENSOR_PATTERN = re.compile(r"^(body|axle)([1-9][0-9]*)$")


@dataclass(frozen=True)
class Axle:
    """One axle of a planar vehicle.

    Parameters
    ----------
    offset : float [m]
        Position ahead of the body's centre of gravity (negative behind it).
    suspension_stiffness : float [N/m]
        ``K_s``, > 0.
    suspension_damping : float [N s/m]
        ``C_s``, >= 0.
    unsprung_mass : float [kg]
        ``m_u``; 0 for a rigid wheel (the suspension then acts on the road directly).
    tyre_stiffness : float [N/m]
        ``K_t``; required (> 0) with an unsprung mass, must be 0 without one.
    tyre_damping : float [N s/m]
        ``C_t`` (>= 0); only with an unsprung mass.
    """

    offset: float
    suspension_stiffness: float
    suspension_damping: float
    unsprung_mass: float = 0.0
    tyre_stiffness: float = 0.0
    tyre_damping: float = 0.0

    def __post_init__(self) -> None:
        _checks.real("offset", self.offset)
        _checks.positive("suspension_stiffness", self.suspension_stiffness)
        _checks.non_negative("suspension_damping", self.suspension_damping)
        _checks.non_negative("unsprung_mass", self.unsprung_mass)
        _checks.non_negative("tyre_damping", self.tyre_damping)
        if self.unsprung_mass > 0.0:
            _checks.positive("tyre_stiffness (an axle with an unsprung mass)", self.tyre_stiffness)
        elif self.tyre_stiffness != 0.0 or self.tyre_damping != 0.0:
            raise ParameterError(
                "tyre_stiffness and tyre_damping need an unsprung_mass > 0; got "
                f"unsprung_mass=0, tyre_stiffness={self.tyre_stiffness!r}, "
                f"tyre_damping={self.tyre_damping!r} (a rigid wheel has no tyre spring)"
            )

    @property
    def has_unsprung_mass(self) -> bool:
        """True if the axle carries an unsprung mass on a tyre spring."""
        return self.unsprung_mass > 0.0


@dataclass(frozen=True)
class Vehicle:
    """A planar vehicle: a rigid body on one or more axles.

    Parameters
    ----------
    body_mass : float [kg]
        Sprung mass ``m_s`` (> 0).
    pitch_inertia : float [kg m²]
        ``I_s`` about the centre of gravity; > 0 with two or more axles, ignored (must be 0 or
        omitted) with one.
    axles : sequence of Axle
        Front to rear (offsets strictly decreasing).
    name : str, optional
        Label used in outputs.
    """

    body_mass: float
    pitch_inertia: float
    axles: tuple[Axle, ...]
    name: str | None = None
    _matrices: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        _checks.positive("body_mass", self.body_mass)
        axles = tuple(self.axles)
        object.__setattr__(self, "axles", axles)
        if not axles or not all(isinstance(a, Axle) for a in axles):
            raise ParameterError(f"axles must be a non-empty sequence of Axle, got {self.axles!r}")
        offsets = [a.offset for a in axles]
        if any(b >= a for a, b in zip(offsets, offsets[1:], strict=False)):
            raise ParameterError(
                f"axle offsets must decrease strictly from front to rear, got {offsets}"
            )
        if len(axles) >= 2:
            _checks.positive("pitch_inertia", self.pitch_inertia)
        elif self.pitch_inertia not in (0, 0.0, None):
            raise ParameterError(
                f"pitch_inertia must be 0 for a single-axle vehicle (no pitch DOF), "
                f"got {self.pitch_inertia!r}"
            )

    # ------------------------------------------------------------------ layout
    @property
    def n_axles(self) -> int:
        """Number of axles."""
        return len(self.axles)

    @property
    def has_pitch(self) -> bool:
        """True if the body has a pitch DOF (two or more axles)."""
        return self.n_axles >= 2

    @property
    def dof_names(self) -> tuple[str, ...]:
        """Names of the DOFs in ``y_v`` order."""
        names = ["body_bounce"] + (["body_pitch"] if self.has_pitch else [])
        names += [f"axle{i + 1}_hop" for i, a in enumerate(self.axles) if a.has_unsprung_mass]
        return tuple(names)

    @property
    def n_dof(self) -> int:
        """Number of DOFs of ``y_v``."""
        return len(self.dof_names)

    @property
    def axle_offsets(self) -> np.ndarray:
        """Axle positions ahead of the centre of gravity, shape (n_axles,) [m]."""
        return np.array([a.offset for a in self.axles])

    @property
    def axle_spacing(self) -> float:
        """Distance from the front to the rear axle [m] (0 for one axle)."""
        return float(self.axles[0].offset - self.axles[-1].offset)

    def _body_point(self, offset: float) -> np.ndarray:
        """Row vector b with ``b @ y_v`` the body's vertical motion at ``offset`` [m]."""
        row = np.zeros(self.n_dof)
        row[0] = 1.0
        if self.has_pitch:
            row[1] = offset  # small pitch, nose up positive: y = y_s + x θ_s (Eq. 5)
        return row

    def _hop_index(self, axle: int) -> int:
        return self.dof_names.index(f"axle{axle + 1}_hop")

    # ------------------------------------------------------------------ Eq. 1
    @property
    def mass_matrix(self) -> np.ndarray:
        """``M_v``, shape (n_dof, n_dof) [kg, kg m²]."""
        if "M" not in self._matrices:
            diagonal = [self.body_mass] + ([self.pitch_inertia] if self.has_pitch else [])
            diagonal += [a.unsprung_mass for a in self.axles if a.has_unsprung_mass]
            self._matrices["M"] = np.diag(np.asarray(diagonal, dtype=float))
        return self._matrices["M"].copy()

    def _suspension_matrix(self, attribute: str) -> np.ndarray:
        """Assemble suspension springs or dampers of axles with an unsprung mass."""
        matrix = np.zeros((self.n_dof, self.n_dof))
        for i, axle in enumerate(self.axles):
            if not axle.has_unsprung_mass:
                continue  # its suspension is the contact element
            b = self._body_point(axle.offset)
            b[self._hop_index(i)] = -1.0  # elongation measure: body point minus axle
            matrix += getattr(axle, attribute) * np.outer(b, b)
        return matrix

    @property
    def stiffness_matrix(self) -> np.ndarray:
        """``K_v`` with the contact elements excluded, shape (n_dof, n_dof) [N/m, N, N m]."""
        return self._suspension_matrix("suspension_stiffness")

    @property
    def damping_matrix(self) -> np.ndarray:
        """``C_v`` with the contact elements excluded, shape (n_dof, n_dof) [N s/m, ...]."""
        return self._suspension_matrix("suspension_damping")

    # ------------------------------------------------------------------ contact (Eq. 2–3)
    @property
    def contact_matrix(self) -> np.ndarray:
        """``L``, shape (n_dof, n_axles): ``Lᵀ y_v`` is the vehicle end of each contact element.

        The generalised force of the contact forces on the vehicle is ``f_v = −L F`` (Eq. 2).
        """
        matrix = np.zeros((self.n_dof, self.n_axles))
        for i, axle in enumerate(self.axles):
            if axle.has_unsprung_mass:
                matrix[self._hop_index(i), i] = 1.0
            else:
                matrix[:, i] = self._body_point(axle.offset)
        return matrix

    @property
    def contact_stiffness(self) -> np.ndarray:
        """``k_c`` per axle: tyre stiffness, or suspension stiffness for a rigid wheel [N/m]."""
        return np.array(
            [
                a.tyre_stiffness if a.has_unsprung_mass else a.suspension_stiffness
                for a in self.axles
            ]
        )

    @property
    def contact_damping(self) -> np.ndarray:
        """``c_c`` per axle: tyre damping, or suspension damping for a rigid wheel [N s/m]."""
        return np.array(
            [a.tyre_damping if a.has_unsprung_mass else a.suspension_damping for a in self.axles]
        )

    @property
    def has_rigid_wheels(self) -> bool:
        """True if no axle has an unsprung mass (the laboratory vehicles)."""
        return not any(a.has_unsprung_mass for a in self.axles)

    def grounded_stiffness(self) -> np.ndarray:
        """``K_v + L diag(k_c) Lᵀ``: the vehicle on rigid ground, shape (n_dof, n_dof)."""
        L = self.contact_matrix
        return self.stiffness_matrix + L @ np.diag(self.contact_stiffness) @ L.T

    def grounded_damping(self) -> np.ndarray:
        """``C_v + L diag(c_c) Lᵀ``: the vehicle on rigid ground, shape (n_dof, n_dof)."""
        L = self.contact_matrix
        return self.damping_matrix + L @ np.diag(self.contact_damping) @ L.T

    @property
    def static_axle_loads(self) -> np.ndarray:
        """Static axle loads ``P_i`` on rigid level ground, shape (n_axles,) [N], g = 9.81 m/s².

        From the static deflection under gravity with the contact springs to ground, so it
        holds for any number of axles (the lever rule for two).
        """
        if "P" not in self._matrices:
            weight = np.zeros(self.n_dof)
            weight[0] = -self.body_mass * GRAVITY
            for i, axle in enumerate(self.axles):
                if axle.has_unsprung_mass:
                    weight[self._hop_index(i)] = -axle.unsprung_mass * GRAVITY
            deflection = np.linalg.solve(self.grounded_stiffness(), weight)
            # compression of each contact spring carries its share of the weight
            self._matrices["P"] = -self.contact_stiffness * (self.contact_matrix.T @ deflection)
        return self._matrices["P"].copy()

    @property
    def total_mass(self) -> float:
        """Body plus unsprung masses [kg]."""
        return float(self.body_mass + sum(a.unsprung_mass for a in self.axles))

    def natural_frequencies(self) -> np.ndarray:
        """Undamped natural frequencies on rigid ground, ascending, shape (n_dof,) [Hz]."""
        eigenvalues = scipy.linalg.eigh(
            self.grounded_stiffness(), self.mass_matrix, eigvals_only=True
        )
        return np.sqrt(np.clip(eigenvalues, 0.0, None)) / (2.0 * np.pi)

    def mode_shapes(self) -> tuple[np.ndarray, np.ndarray]:
        """Frequencies [Hz] and mass-normalised mode shapes (columns) on rigid ground."""
        eigenvalues, vectors = scipy.linalg.eigh(self.grounded_stiffness(), self.mass_matrix)
        return np.sqrt(np.clip(eigenvalues, 0.0, None)) / (2.0 * np.pi), vectors

    # ------------------------------------------------------------------ sensors (Eq. 5)
    @property
    def default_sensors(self) -> tuple[str, ...]:
        """One body accelerometer above each axle: ``("body1", "body2", ...)`` (paper §2.1.1)."""
        return tuple(f"body{i + 1}" for i in range(self.n_axles))

    def check_sensors(self, sensors: Sequence[str]) -> tuple[str, ...]:
        """Validate a sensor layout and return it as a tuple.

        ``"body<i>"`` is a vertical accelerometer on the body above axle i (Eq. 5; for the
        rigid-wheel laboratory vehicles, the accelerometer at the axle centre); ``"axle<i>"`` one
        on the unsprung mass of axle i. Axles count from 1 at the front.
        """
        if isinstance(sensors, str):
            raise TypeError(f"sensors must be a sequence of names such as ('body1', 'body2'), "
                            f"got the string {sensors!r}")
        sensors = tuple(sensors)
        if not sensors:
            raise ParameterError("sensors must name at least one accelerometer, got ()")
        if len(set(sensors)) != len(sensors):
            raise ParameterError(f"sensors must not repeat a name, got {sensors}")
        for name in sensors:
            match = SENSOR_PATTERN.match(name) if isinstance(name, str) else None
            if match is None:
                raise ParameterError(
                    f"sensor {name!r} is not 'body<i>' or 'axle<i>' (i = 1..{self.n_axles})"
                )
            kind, axle = match.group(1), int(match.group(2))
            if axle > self.n_axles:
                raise ParameterError(
                    f"sensor {name!r} names axle {axle}, but the vehicle has {self.n_axles} axles"
                )
            if kind == "axle" and not self.axles[axle - 1].has_unsprung_mass:
                raise ParameterError(
                    f"sensor {name!r} needs an unsprung mass on axle {axle}, which is a rigid "
                    f"wheel; use 'body{axle}'"
                )
        return sensors

    def sensor_matrix(self, sensors: Sequence[str] | None = None) -> np.ndarray:
        """``S``, shape (n_sensors, n_dof), with sensor accelerations ``a = S ÿ_v`` [m/s²].

        Parameters
        ----------
        sensors : sequence of str, optional
            Sensor layout (see :meth:`check_sensors`); default :attr:`default_sensors`.
        """
        sensors = self.default_sensors if sensors is None else self.check_sensors(sensors)
        rows = []
        for name in sensors:
            match = SENSOR_PATTERN.match(name)
            kind, axle = match.group(1), int(match.group(2)) - 1
            if kind == "body":
                rows.append(self._body_point(self.axles[axle].offset))  # Eq. (5)
            else:
                row = np.zeros(self.n_dof)
                row[self._hop_index(axle)] = 1.0
                rows.append(row)
        return np.vstack(rows)
