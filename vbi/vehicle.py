"""Planar vehicles: rigid bodies on axles, trailers on hinges, axle groups (paper §2.1.1).

A vehicle is built from rigid *units*, each moving vertically (bounce, y up [m]) and, where it
has two or more supports, in pitch (θ counter-clockwise, nose up [rad], for travel in +x):

* the **body** (the lead body: a rigid truck, or the tractor of an articulated vehicle);
* **trailers**, each joined to the unit ahead by a hinge (the fifth wheel: the two bodies share
  the vertical displacement of the hinge point, their pitches are free), so a trailer's bounce is
  a dependent coordinate;
* **axle groups** (walking-beam or balanced tandem/tridem): a group mass with its own pitch
  inertia, hung from a body by one suspension at the group centre and carrying several tyres;
* the **unsprung mass** (hop) of each axle that has one.

A point ``x`` [m] ahead of a unit's centre moves by ``y + x θ`` (small rotations, paper Eq. 5).

Degrees of freedom ``y_v`` (the independent coordinates, in this order, all measured from static
equilibrium): ``body_bounce``; ``body_pitch`` (if the body has two or more supports);
``trailer<k>_pitch`` for each trailer k = 1, 2, ...; then, front to rear, for each axle either
``axle<i>_hop`` (an axle with an unsprung mass) or, at the first axle of a group,
``group<g>_bounce`` and ``group<g>_pitch``. The *physical* coordinates ``p`` are ``y_v``
followed by the dependent ``trailer<k>_bounce``; ``p = T y_v`` with the constraint matrix ``T``
(:attr:`Vehicle.constraint_matrix`). The hinge of trailer k, at ``h_k`` ahead of the centre of
the unit in front (body or trailer k − 1) and ``c_k`` ahead of the trailer's own centre, makes

    y_k + c_k θ_k = y_{k−1} + h_k θ_{k−1}   ⇒   y_k = y_{k−1} + h_k θ_{k−1} − c_k θ_k,

and the reduced matrices are ``M_v = Tᵀ M_p T``, ``K_v = Tᵀ K_p T``, ``C_v = Tᵀ C_p T``,
``L = Tᵀ L_p`` and sensor rows ``S = S_p T`` (the constraint eliminated, as VBI-2D does for its
tractor–semitrailer: 8 independent DOF for 5 axles). VBI-2D counts axle distances backwards
(``d_j`` > 0 behind the centre) and its pitch positive rear up; vbi's offsets are positive
*ahead* and its pitch positive nose up, so both signs flip and ``d θ`` is the same product.

Every axle has one *contact element* between the vehicle and the road:

* an axle **with** an unsprung mass ``m_u``: the suspension joins the body point above the axle
  to the axle mass and is part of ``K_v``, ``C_v``; the contact element is the tyre (``K_t``,
  optional ``C_t``) between the axle mass and the road;
* an axle **without** one (a rigid wheel, as on the laboratory vehicles): the suspension itself is
  the contact element, between the body point above the axle and the road;
* an axle **of a group**: the tyre (``K_t``, ``C_t``) between the group point above the wheel
  and the road (the group mass is its unsprung mass; the group's suspension is in ``K_v``).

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
from vbi.errors import ParameterError, ParameterTypeError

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
        Position ahead of the centre of gravity of its body (negative behind it); for an axle of
        a group, ahead of the group centre.
    suspension_stiffness : float [N/m]
        ``K_s``, > 0; must be 0 for an axle of a group (the group has the suspension).
    suspension_damping : float [N s/m]
        ``C_s``, >= 0; 0 for an axle of a group.
    unsprung_mass : float [kg]
        ``m_u``; 0 for a rigid wheel (the suspension then acts on the road directly) and for an
        axle of a group (the group mass is its unsprung mass).
    tyre_stiffness : float [N/m]
        ``K_t``; required (> 0) with an unsprung mass or in a group, must be 0 otherwise.
    tyre_damping : float [N s/m]
        ``C_t`` (>= 0); only with an unsprung mass or in a group.
    body : int
        The body that carries the axle: 0 the lead body, k the k-th trailer (default 0). For an
        axle of a group, the group's body.
    group : int or None
        Index of the :class:`AxleGroup` (in ``Vehicle.groups``) the axle belongs to, or None.
    """

    offset: float
    suspension_stiffness: float = 0.0
    suspension_damping: float = 0.0
    unsprung_mass: float = 0.0
    tyre_stiffness: float = 0.0
    tyre_damping: float = 0.0
    body: int = 0
    group: int | None = None

    def __post_init__(self) -> None:
        _checks.real("offset", self.offset)
        if isinstance(self.body, bool) or not isinstance(self.body, (int, np.integer)) or (
                self.body < 0):
            raise ParameterError(f"body must be an integer >= 0 (0 the lead body, k the k-th "
                                 f"trailer), got {self.body!r}")
        _checks.non_negative("tyre_damping", self.tyre_damping)
        if self.group is not None:
            if isinstance(self.group, bool) or not isinstance(self.group, (int, np.integer)) or (
                    self.group < 0):
                raise ParameterError(f"group must be None or an index >= 0, got {self.group!r}")
            if self.suspension_stiffness != 0.0 or self.suspension_damping != 0.0 or (
                    self.unsprung_mass != 0.0):
                raise ParameterError(
                    "an axle of a group has no suspension and no unsprung mass of its own (the "
                    "group has them); got suspension_stiffness="
                    f"{self.suspension_stiffness!r}, suspension_damping="
                    f"{self.suspension_damping!r}, unsprung_mass={self.unsprung_mass!r}"
                )
            _checks.positive("tyre_stiffness (an axle of a group)", self.tyre_stiffness)
            return
        _checks.positive("suspension_stiffness", self.suspension_stiffness)
        _checks.non_negative("suspension_damping", self.suspension_damping)
        _checks.non_negative("unsprung_mass", self.unsprung_mass)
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
        """True if the axle carries an unsprung mass of its own on a tyre spring."""
        return self.unsprung_mass > 0.0

    @property
    def in_group(self) -> bool:
        """True if the axle belongs to an axle group."""
        return self.group is not None


@dataclass(frozen=True)
class Trailer:
    """A (semi)trailer: a rigid body hinged to the unit ahead of it (the fifth wheel).

    Parameters
    ----------
    mass : float [kg]
        Body mass (> 0).
    pitch_inertia : float [kg m²]
        About its centre of gravity (> 0).
    hitch_offset : float [m]
        Hinge position ahead of the centre of gravity of the unit in front (the lead body for
        the first trailer); negative behind it (a fifth wheel over the tractor's rear axle).
    kingpin_offset : float [m]
        Hinge position ahead of the trailer's own centre of gravity (> 0 for a semitrailer).
    name : str, optional
        Label used in messages.
    centre_of_gravity_height : float [m]
        Above the road (>= 0), for the braking load transfer (see
        :attr:`Vehicle.longitudinal_inertia_load`); 0 ignores it.
    """

    mass: float
    pitch_inertia: float
    hitch_offset: float
    kingpin_offset: float
    name: str | None = None
    centre_of_gravity_height: float = 0.0

    def __post_init__(self) -> None:
        label = f"trailer {self.name!r}: " if self.name else "trailer "
        _checks.positive(f"{label}mass", self.mass)
        _checks.positive(f"{label}pitch_inertia", self.pitch_inertia)
        _checks.real(f"{label}hitch_offset", self.hitch_offset)
        _checks.real(f"{label}kingpin_offset", self.kingpin_offset)
        _checks.non_negative(f"{label}centre_of_gravity_height", self.centre_of_gravity_height)


@dataclass(frozen=True)
class AxleGroup:
    """A walking-beam (balanced) axle group: one mass in bounce and pitch carrying several tyres.

    Parameters
    ----------
    offset : float [m]
        Group centre ahead of the centre of gravity of its body.
    mass : float [kg]
        Group mass (the unsprung mass of all its axles), > 0.
    pitch_inertia : float [kg m²]
        About the group centre, > 0.
    suspension_stiffness : float [N/m]
        The suspension between the body point above the group centre and the group (> 0).
    suspension_damping : float [N s/m]
        Its damping (>= 0).
    body : int
        0 for the lead body, k for the k-th trailer.
    name : str, optional
        Label used in messages.
    """

    offset: float
    mass: float
    pitch_inertia: float
    suspension_stiffness: float
    suspension_damping: float
    body: int = 0
    name: str | None = None

    def __post_init__(self) -> None:
        label = f"group {self.name!r}: " if self.name else "group "
        _checks.real(f"{label}offset", self.offset)
        _checks.positive(f"{label}mass", self.mass)
        _checks.positive(f"{label}pitch_inertia", self.pitch_inertia)
        _checks.positive(f"{label}suspension_stiffness", self.suspension_stiffness)
        _checks.non_negative(f"{label}suspension_damping", self.suspension_damping)


@dataclass(frozen=True)
class _Layout:
    """Coordinates of a vehicle (see the module docstring)."""

    dof_names: tuple[str, ...]
    physical_names: tuple[str, ...]
    constraint: np.ndarray  # T, (n_physical, n_dof)
    body_bounce: tuple[int, ...]  # physical index per body (lead, trailers)
    body_pitch: tuple[int | None, ...]
    group_bounce: tuple[int, ...]
    group_pitch: tuple[int, ...]
    hop: tuple[int | None, ...]  # physical index per axle, None without an unsprung mass
    body_origin: tuple[float, ...]  # centre of gravity of each body ahead of the lead's [m]


@dataclass(frozen=True)
class Vehicle:
    """A planar vehicle: a rigid body on axles, optionally with trailers and axle groups.

    Parameters
    ----------
    body_mass : float [kg]
        Sprung mass ``m_s`` of the lead body (> 0).
    pitch_inertia : float [kg m²]
        ``I_s`` of the lead body about its centre of gravity; > 0 if the body has two or more
        supports (axles, groups, the hinge of a trailer), else 0 (no pitch DOF).
    axles : sequence of Axle
        All axles of the vehicle, front to rear (road positions strictly decreasing).
    name : str, optional
        Label used in outputs.
    trailers : sequence of Trailer
        Trailer k (from 1) is hinged to body k − 1; axles with ``body=k`` ride on it.
    groups : sequence of AxleGroup
        Axle groups; axles with ``group=g`` belong to ``groups[g]`` (at least two each).
    centre_of_gravity_height : float [m]
        Height of the lead body's centre of gravity above the road (>= 0), for the braking
        load transfer (:attr:`longitudinal_inertia_load`); 0 (the default) ignores it.
    """

    body_mass: float
    pitch_inertia: float
    axles: tuple[Axle, ...]
    name: str | None = None
    trailers: tuple[Trailer, ...] = ()
    groups: tuple[AxleGroup, ...] = ()
    centre_of_gravity_height: float = 0.0
    _matrices: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        _checks.positive("body_mass", self.body_mass)
        _checks.non_negative("centre_of_gravity_height", self.centre_of_gravity_height)
        axles = tuple(self.axles)
        object.__setattr__(self, "axles", axles)
        if not axles or not all(isinstance(a, Axle) for a in axles):
            raise ParameterError(f"axles must be a non-empty sequence of Axle, got {self.axles!r}")
        trailers, groups = tuple(self.trailers), tuple(self.groups)
        object.__setattr__(self, "trailers", trailers)
        object.__setattr__(self, "groups", groups)
        if not all(isinstance(t, Trailer) for t in trailers):
            raise ParameterError(f"trailers must be a sequence of Trailer, got {trailers!r}")
        if not all(isinstance(g, AxleGroup) for g in groups):
            raise ParameterError(f"groups must be a sequence of AxleGroup, got {groups!r}")
        n_bodies = 1 + len(trailers)
        for g, group in enumerate(groups):
            if group.body >= n_bodies:
                raise ParameterError(
                    f"{self._group_label(g)} rides on body {group.body}, but the vehicle has "
                    f"{n_bodies} bodies (0 the lead body, 1..{len(trailers)} trailers)")
        for i, axle in enumerate(axles):
            if axle.in_group:
                if axle.group >= len(groups):
                    raise ParameterError(
                        f"axle {i + 1} names group {axle.group}, but the vehicle has "
                        f"{len(groups)} groups")
                if axle.body not in (0, groups[axle.group].body):
                    raise ParameterError(
                        f"axle {i + 1} is in {self._group_label(axle.group)} on body "
                        f"{groups[axle.group].body} but names body {axle.body}")
            elif axle.body >= n_bodies:
                raise ParameterError(
                    f"axle {i + 1} rides on body {axle.body}, but the vehicle has {n_bodies} "
                    f"bodies (0 the lead body, 1..{len(trailers)} trailers)")
        for g in range(len(groups)):
            members = [i for i, a in enumerate(axles) if a.group == g]
            if len(members) < 2:
                raise ParameterError(
                    f"{self._group_label(g)} carries {len(members)} tyre(s); a walking-beam "
                    "group needs at least two (with one, its pitch would be free): give it "
                    "axles with group=" + str(g) + " or make the axle a plain one")
        for k in range(1, n_bodies):
            if not any(self._axle_body(a) == k for a in axles):
                raise ParameterError(
                    f"{self._body_label(k)} has no axle: a trailer must rest on at least one "
                    "axle or group besides its hinge")
        offsets = self.axle_offsets
        for i in range(1, len(axles)):
            if not offsets[i] < offsets[i - 1]:
                raise ParameterError(
                    "axle offsets must decrease strictly from front to rear, got "
                    f"{offsets.tolist()}: axle {i + 1} (at {offsets[i]:g} m from the centre of "
                    f"gravity of the lead body) is not behind axle {i} (at {offsets[i - 1]:g} "
                    "m); list the axles front to rear"
                )
        self._check_hinges()
        if self.has_pitch:
            _checks.positive("pitch_inertia", self.pitch_inertia)
        elif self.pitch_inertia not in (0, 0.0, None):
            raise ParameterError(
                f"pitch_inertia must be 0 for a single-axle vehicle (no pitch DOF), "
                f"got {self.pitch_inertia!r}"
            )
        if trailers or groups:
            try:  # every unit must rest on the road (no mechanism on rigid ground)
                np.linalg.cholesky(self.grounded_stiffness())
            except np.linalg.LinAlgError as exc:
                raise ParameterError(
                    f"vehicle {self.name!r}: its stiffness on rigid ground is singular; some "
                    "body or group can move without deflecting a spring") from exc

    # ------------------------------------------------------------------ layout
    def _group_label(self, g: int) -> str:
        name = self.groups[g].name
        return f"group {g} ({name!r})" if name else f"group {g}"

    def _body_label(self, k: int) -> str:
        if k == 0:
            return "the lead body"
        name = self.trailers[k - 1].name
        return f"trailer {k} ({name!r})" if name else f"trailer {k}"

    def _axle_body(self, axle: Axle) -> int:
        return self.groups[axle.group].body if axle.in_group else axle.body

    def _axle_local(self, axle: Axle) -> float:
        """Axle position ahead of its body's centre of gravity [m]."""
        return axle.offset + (self.groups[axle.group].offset if axle.in_group else 0.0)

    @property
    def body_origins(self) -> np.ndarray:
        """Centre of gravity of each body (lead, trailers) ahead of the lead body's, shape
        (1 + n_trailers,) [m]."""
        origins = [0.0]
        for trailer in self.trailers:
            origins.append(origins[-1] + trailer.hitch_offset - trailer.kingpin_offset)
        return np.array(origins)

    def _check_hinges(self) -> None:
        """A hinge must lie within the body ahead or within the trailer (their axle spans)."""
        origins = self.body_origins
        for k, trailer in enumerate(self.trailers, start=1):
            hinge = origins[k - 1] + trailer.hitch_offset
            spans = []
            for b in (k - 1, k):
                points = [origins[b]] + [origins[b] + self._axle_local(a) for a in self.axles
                                         if self._axle_body(a) == b]
                if b == k - 1 and k >= 2:  # the unit ahead reaches back to its own hinge
                    points.append(origins[k - 2] + self.trailers[k - 2].hitch_offset)
                spans.append((min(points), max(points)))
            if not any(low - 1e-12 <= hinge <= high + 1e-12 for low, high in spans):
                raise ParameterError(
                    f"{self._body_label(k)}: its hinge at {hinge:g} m (from the lead body's "
                    f"centre of gravity) lies outside both bodies: {self._body_label(k - 1)} "
                    f"spans {spans[0][0]:g}..{spans[0][1]:g} m and the trailer "
                    f"{spans[1][0]:g}..{spans[1][1]:g} m (centre of gravity and axles); check "
                    "hitch_offset and kingpin_offset")

    @property
    def n_axles(self) -> int:
        """Number of axles."""
        return len(self.axles)

    @property
    def has_pitch(self) -> bool:
        """True if the lead body has a pitch DOF (two or more supports)."""
        supports = sum(1 for a in self.axles if not a.in_group and a.body == 0)
        supports += sum(1 for g in self.groups if g.body == 0)
        return supports + (1 if self.trailers else 0) >= 2

    @property
    def is_articulated(self) -> bool:
        """True if the vehicle has trailers (hinged bodies)."""
        return bool(self.trailers)

    @property
    def _layout(self) -> _Layout:
        if "layout" not in self._matrices:
            self._matrices["layout"] = self._build_layout()
        return self._matrices["layout"]

    def _build_layout(self) -> _Layout:
        names = ["body_bounce"] + (["body_pitch"] if self.has_pitch else [])
        bounce: list[int] = [0]
        pitch: list[int | None] = [1 if self.has_pitch else None]
        for k in range(1, len(self.trailers) + 1):
            pitch.append(len(names))
            names.append(f"trailer{k}_pitch")
        group_bounce = [0] * len(self.groups)
        group_pitch = [0] * len(self.groups)
        hop: list[int | None] = [None] * self.n_axles
        for i, axle in enumerate(self.axles):
            if axle.in_group:
                g = axle.group
                if not any(a.group == g for a in self.axles[:i]):  # first axle of its group
                    group_bounce[g] = len(names)
                    group_pitch[g] = len(names) + 1
                    names += [f"group{g + 1}_bounce", f"group{g + 1}_pitch"]
            elif axle.has_unsprung_mass:
                hop[i] = len(names)
                names.append(f"axle{i + 1}_hop")
        n_dof = len(names)
        physical = list(names)
        rows = [np.eye(n_dof)[j] for j in range(n_dof)]
        for k, trailer in enumerate(self.trailers, start=1):
            # hinge: y_k = y_{k-1} + h_k θ_{k-1} − c_k θ_k (module docstring)
            row = rows[bounce[k - 1]].copy()
            row[pitch[k - 1]] += trailer.hitch_offset  # the unit ahead pitches
            row[pitch[k]] -= trailer.kingpin_offset
            bounce.append(len(physical))
            physical.append(f"trailer{k}_bounce")
            rows.append(row)
        origins = tuple(self.body_origins.tolist())
        return _Layout(tuple(names), tuple(physical), np.vstack(rows), tuple(bounce),
                       tuple(pitch), tuple(group_bounce), tuple(group_pitch), tuple(hop), origins)

    @property
    def dof_names(self) -> tuple[str, ...]:
        """Names of the DOFs in ``y_v`` order."""
        return self._layout.dof_names

    @property
    def physical_dof_names(self) -> tuple[str, ...]:
        """Names of the physical coordinates ``p = T y_v``: the DOFs, then trailer bounces."""
        return self._layout.physical_names

    @property
    def constraint_matrix(self) -> np.ndarray:
        """``T``, shape (n_physical, n_dof): physical coordinates ``p = T y_v`` (hinges)."""
        return self._layout.constraint.copy()

    @property
    def n_dof(self) -> int:
        """Number of DOFs of ``y_v``."""
        return len(self.dof_names)

    @property
    def axle_offsets(self) -> np.ndarray:
        """Axle positions ahead of the lead body's centre of gravity, shape (n_axles,) [m]."""
        origins = self.body_origins
        return np.array([origins[self._axle_body(a)] + self._axle_local(a) for a in self.axles])

    @property
    def axle_spacing(self) -> float:
        """Distance from the front to the rear axle [m] (0 for one axle)."""
        offsets = self.axle_offsets
        return float(offsets[0] - offsets[-1])

    def _physical_point(self, body: int, offset: float) -> np.ndarray:
        """Row r with ``r @ p`` the vertical motion of body ``body`` at ``offset`` [m]."""
        layout = self._layout
        row = np.zeros(len(layout.physical_names))
        row[layout.body_bounce[body]] = 1.0
        if layout.body_pitch[body] is not None:
            row[layout.body_pitch[body]] = offset  # small pitch, nose up: y + x θ (Eq. 5)
        return row

    def _group_point(self, group: int, offset: float) -> np.ndarray:
        layout = self._layout
        row = np.zeros(len(layout.physical_names))
        row[layout.group_bounce[group]] = 1.0
        row[layout.group_pitch[group]] = offset
        return row

    def _body_point(self, offset: float) -> np.ndarray:
        """Row vector b with ``b @ y_v`` the lead body's vertical motion at ``offset`` [m]."""
        return self._physical_point(0, offset) @ self._layout.constraint

    def _hop_index(self, axle: int) -> int:
        return self.dof_names.index(f"axle{axle + 1}_hop")

    def physical_mass_matrix(self) -> np.ndarray:
        """``M_p``, diagonal, shape (n_physical, n_physical) [kg, kg m²]."""
        layout = self._layout
        diagonal = np.zeros(len(layout.physical_names))
        masses = [self.body_mass] + [t.mass for t in self.trailers]
        inertias = [self.pitch_inertia] + [t.pitch_inertia for t in self.trailers]
        for b, (mass, inertia) in enumerate(zip(masses, inertias, strict=True)):
            diagonal[layout.body_bounce[b]] = mass
            if layout.body_pitch[b] is not None:
                diagonal[layout.body_pitch[b]] = inertia
        for g, group in enumerate(self.groups):
            diagonal[layout.group_bounce[g]] = group.mass
            diagonal[layout.group_pitch[g]] = group.pitch_inertia
        for i, axle in enumerate(self.axles):
            if layout.hop[i] is not None:
                diagonal[layout.hop[i]] = axle.unsprung_mass
        return np.diag(diagonal)

    def suspensions(self) -> list[tuple[np.ndarray, float, float]]:
        """Suspension elements in ``K_v``, ``C_v``: (elongation row on ``p``, K_s, C_s) each.

        The elongation ``r @ p`` is the body point above minus the axle (or group centre)
        below [m]; rigid wheels are contact elements and not listed.
        """
        layout = self._layout
        elements = []
        for i, axle in enumerate(self.axles):
            if layout.hop[i] is None:
                continue  # a rigid wheel's suspension is its contact element; groups below
            row = self._physical_point(axle.body, axle.offset)
            row[layout.hop[i]] -= 1.0  # elongation measure: body point minus axle
            elements.append((row, axle.suspension_stiffness, axle.suspension_damping))
        for g, group in enumerate(self.groups):
            row = self._physical_point(group.body, group.offset)
            row[layout.group_bounce[g]] -= 1.0  # body point minus group centre
            elements.append((row, group.suspension_stiffness, group.suspension_damping))
        return elements

    def physical_contact_matrix(self) -> np.ndarray:
        """``L_p``, shape (n_physical, n_axles): the vehicle end of each contact element."""
        layout = self._layout
        matrix = np.zeros((len(layout.physical_names), self.n_axles))
        for i, axle in enumerate(self.axles):
            if axle.in_group:
                matrix[:, i] = self._group_point(axle.group, axle.offset)
            elif layout.hop[i] is not None:
                matrix[layout.hop[i], i] = 1.0
            else:
                matrix[:, i] = self._physical_point(axle.body, axle.offset)
        return matrix

    # ------------------------------------------------------------------ Eq. 1
    @property
    def mass_matrix(self) -> np.ndarray:
        """``M_v = Tᵀ M_p T``, shape (n_dof, n_dof) [kg, kg m², kg m]."""
        if "M" not in self._matrices:
            T = self._layout.constraint
            self._matrices["M"] = T.T @ self.physical_mass_matrix() @ T
        return self._matrices["M"].copy()

    def _suspension_matrix(self, column: int) -> np.ndarray:
        """Assemble suspension springs (column 1) or dampers (column 2) on ``y_v``."""
        T = self._layout.constraint
        matrix = np.zeros((T.shape[0], T.shape[0]))
        for element in self.suspensions():
            matrix += element[column] * np.outer(element[0], element[0])
        return T.T @ matrix @ T

    @property
    def stiffness_matrix(self) -> np.ndarray:
        """``K_v`` with the contact elements excluded, shape (n_dof, n_dof) [N/m, N, N m]."""
        return self._suspension_matrix(1)

    @property
    def damping_matrix(self) -> np.ndarray:
        """``C_v`` with the contact elements excluded, shape (n_dof, n_dof) [N s/m, ...]."""
        return self._suspension_matrix(2)

    # ------------------------------------------------------------------ contact (Eq. 2–3)
    @property
    def contact_matrix(self) -> np.ndarray:
        """``L = Tᵀ L_p``, shape (n_dof, n_axles): ``Lᵀ y_v`` is the vehicle end of each contact.

        The generalised force of the contact forces on the vehicle is ``f_v = −L F`` (Eq. 2).
        """
        return self._layout.constraint.T @ self.physical_contact_matrix()

    @property
    def contact_stiffness(self) -> np.ndarray:
        """``k_c`` per axle: tyre stiffness, or suspension stiffness for a rigid wheel [N/m]."""
        return np.array(
            [
                a.tyre_stiffness if a.has_unsprung_mass or a.in_group else a.suspension_stiffness
                for a in self.axles
            ]
        )

    @property
    def contact_damping(self) -> np.ndarray:
        """``c_c`` per axle: tyre damping, or suspension damping for a rigid wheel [N s/m]."""
        return np.array(
            [a.tyre_damping if a.has_unsprung_mass or a.in_group else a.suspension_damping
             for a in self.axles]
        )

    @property
    def has_rigid_wheels(self) -> bool:
        """True if every contact element is a suspension on a body (the laboratory vehicles)."""
        return not any(a.has_unsprung_mass or a.in_group for a in self.axles)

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
            # weight on the physical coordinates (bounce of every mass), then on y_v: Tᵀ w_p
            weight = -GRAVITY * np.diag(self.physical_mass_matrix()).copy()
            layout = self._layout
            for index in [p for p in layout.body_pitch if p is not None] + list(
                    layout.group_pitch):
                weight[index] = 0.0  # inertias carry no weight
            weight = layout.constraint.T @ weight
            deflection = np.linalg.solve(self.grounded_stiffness(), weight)
            # compression of each contact spring carries its share of the weight
            self._matrices["P"] = -self.contact_stiffness * (self.contact_matrix.T @ deflection)
        return self._matrices["P"].copy()

    @property
    def longitudinal_inertia_load(self) -> np.ndarray:
        """``r``, shape (n_dof,) [kg m]: the generalised force ``a(t) r`` of an acceleration.

        A vehicle accelerating at ``a`` [m/s²] is driven (or braked) by longitudinal tyre
        forces at road level while the inertia ``m a`` of each body acts at its centre of
        gravity, a height ``h`` above the road: the couple ``m a h`` pitches the body nose up
        when accelerating and nose down when braking (load moves to the front axle). Each body
        carries its own couple (its axles brake its own mass; the hinge is taken at road level,
        so it passes no couple), on the physical pitch coordinates, ``r = Tᵀ Σ_b m_b h_b e_θ,b``.
        The unsprung masses' inertia acts near road level and is neglected; a body without
        pitch (one axle) feels no couple. All heights 0 give ``r = 0``: today's behaviour.
        """
        return self._layout.constraint.T @ self.physical_inertia_load()

    def physical_inertia_load(self) -> np.ndarray:
        """``Σ_b m_b h_b e_θ,b`` on the physical coordinates ``p``, shape (n_physical,) [kg m]."""
        layout = self._layout
        couple = np.zeros(len(layout.physical_names))
        masses = [self.body_mass] + [t.mass for t in self.trailers]
        heights = [self.centre_of_gravity_height] + [
            t.centre_of_gravity_height for t in self.trailers]
        for b, (mass, height) in enumerate(zip(masses, heights, strict=True)):
            if layout.body_pitch[b] is not None:
                couple[layout.body_pitch[b]] = mass * height
        return couple

    @property
    def total_mass(self) -> float:
        """Bodies, groups and unsprung masses [kg]."""
        return float(self.body_mass + sum(t.mass for t in self.trailers)
                     + sum(g.mass for g in self.groups)
                     + sum(a.unsprung_mass for a in self.axles))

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
        rigid-wheel laboratory vehicles, the accelerometer at the axle centre; for an axle of a
        group or of a trailer, on the body that carries it); ``"axle<i>"`` one on the unsprung
        mass of axle i (for an axle of a group, on the group beam above its wheel). Axles
        count from 1 at the front.
        """
        if isinstance(sensors, str):
            raise ParameterTypeError(
                f"sensors must be a sequence of names such as ('body1', 'body2'), "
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
            if kind == "axle" and not (self.axles[axle - 1].has_unsprung_mass
                                       or self.axles[axle - 1].in_group):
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
        rows = [self.physical_sensor_row(name) for name in sensors]
        return np.vstack(rows) @ self._layout.constraint

    def physical_sensor_row(self, name: str) -> np.ndarray:
        """Row ``s`` with ``s @ p̈`` the acceleration of sensor ``name``, shape (n_physical,)."""
        kind, axle = SENSOR_PATTERN.match(self.check_sensors((name,))[0]).groups()
        index = int(axle) - 1
        chosen = self.axles[index]
        if kind == "body":  # Eq. (5), on the body that carries the axle
            return self._physical_point(self._axle_body(chosen), self._axle_local(chosen))
        if chosen.in_group:
            return self._group_point(chosen.group, chosen.offset)
        row = np.zeros(len(self._layout.physical_names))
        row[self._layout.hop[index]] = 1.0
        return row
