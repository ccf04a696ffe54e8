"""Finite-element model of an Euler–Bernoulli bridge deck on any supports (paper §2.1.2).

The deck is a beam from ``x = 0`` to ``x = span`` (its whole length, overhangs included) on any
number of supports, each with a vertical and a rotational stiffness between 0 (free) and
``inf`` (rigid): a simply supported span, a continuous multi-span deck, a cantilever, a beam on
elastic bearings. Its flexural rigidity ``EJ`` and mass per length ``µ`` may vary piecewise
along ``x`` (:class:`Section`, e.g. a haunched girder) and can be reduced by :class:`Damage`.

Mesh
----
Two-node Hermite cubic elements with a deflection ``w`` and a rotation ``θ = dw/dx`` per node,
consistent mass, Rayleigh damping with the same damping ratio on the first two modes (paper
§2.1.2, after Yang et al. 2004). The mesh has a node at both ends, at every support and at the
limits of every section and damage zone ("key points"); the ``n_elements`` elements are shared
out over the segments between key points so that the longest element is as short as possible,
every segment having equal elements. The default (pinned supports at both ends, one section)
is the paper's mesh of ``n_elements`` equal elements.

DOF ordering
------------
Nodes are numbered ``0 .. n_elements`` from ``x = 0``. The full DOF vector is
``(w_0, θ_0, w_1, θ_1, ..., w_n, θ_n)``. A rigid vertical support removes the ``w`` of its node,
a rigid rotational support its ``θ``; finite support stiffnesses are springs added to the
stiffness matrix. The remaining (free) DOFs keep the full order; :attr:`Bridge.dof_labels` spells
them out. For the simply supported beam they are ``(θ_0, w_1, θ_1, ..., w_{n-1}, θ_{n-1}, θ_n)``.

Signs
-----
``w`` is positive up (y up, docs/architecture.md), ``θ`` counter-clockwise (= dw/dx). The matrices
do not depend on the sign convention, but loads do: a downward wheel load ``P > 0`` at ``x``
enters the equations of motion as the nodal load vector ``−N(x) P``
(see :meth:`Bridge.location_vector`), and the static deflection under it is negative.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np
import scipy.linalg

from vbi import _checks
from vbi.errors import ParameterError

__all__ = [
    "DAMAGE_KINDS", "Bridge", "Damage", "Section", "Support", "beam_element_mass",
    "beam_element_stiffness",
]

#: Accepted values of :attr:`Damage.kind`.
DAMAGE_KINDS = ("element", "zone", "global", "support")

#: Gauss–Legendre points and weights on [0, 1] (4 points: exact to polynomial degree 7, enough
#: for the mass of a linearly varying µ times products of cubics, degree 7).
_GAUSS_POINTS, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(4)
_GAUSS_POINTS = 0.5 * (_GAUSS_POINTS + 1.0)
_GAUSS_WEIGHTS = 0.5 * _GAUSS_WEIGHTS

#: Relative distance below which two key points of the mesh are one [-] (of the span).
_MERGE = 1e-9

#: Smallest accepted eigenvalue of the diagonally scaled stiffness matrix; below it the beam
#: has a zero-energy (rigid-body) mode. A sound 400-element beam is near 1e-10, round-off 1e-16.
_MECHANISM = 1e-13


def beam_element_stiffness(flexural_rigidity: float, length: float) -> np.ndarray:
    """Stiffness matrix of a prismatic Hermite cubic Euler–Bernoulli element.

    Parameters
    ----------
    flexural_rigidity : float [N m²]
        ``E J``.
    length : float [m]
        Element length ``h``.

    Returns
    -------
    ndarray, shape (4, 4)
        Element stiffness for the DOFs ``(w_a, θ_a, w_b, θ_b)`` [N/m, N, N m].
    """
    h = length
    return (flexural_rigidity / h**3) * np.array(
        [
            [12.0, 6.0 * h, -12.0, 6.0 * h],
            [6.0 * h, 4.0 * h**2, -6.0 * h, 2.0 * h**2],
            [-12.0, -6.0 * h, 12.0, -6.0 * h],
            [6.0 * h, 2.0 * h**2, -6.0 * h, 4.0 * h**2],
        ]
    )


def beam_element_mass(mass_per_length: float, length: float) -> np.ndarray:
    """Consistent mass matrix of a prismatic Hermite cubic Euler–Bernoulli element.

    Parameters
    ----------
    mass_per_length : float [kg/m]
        ``µ``.
    length : float [m]
        Element length ``h``.

    Returns
    -------
    ndarray, shape (4, 4)
        Element mass for the DOFs ``(w_a, θ_a, w_b, θ_b)`` [kg, kg m, kg m²].
    """
    h = length
    return (mass_per_length * h / 420.0) * np.array(
        [
            [156.0, 22.0 * h, 54.0, -13.0 * h],
            [22.0 * h, 4.0 * h**2, 13.0 * h, -3.0 * h**2],
            [54.0, 13.0 * h, 156.0, -22.0 * h],
            [-13.0 * h, -3.0 * h**2, -22.0 * h, 4.0 * h**2],
        ]
    )


def hermite_shape_functions(s: np.ndarray, length: float | np.ndarray) -> np.ndarray:
    """Hermite cubics ``N(s)`` for ``(w_a, θ_a, w_b, θ_b)`` at local ``s = (x − x_a) / h``.

    Parameters
    ----------
    s : ndarray, shape (m,) [-]
        Local coordinates in [0, 1].
    length : float or ndarray, shape (m,) [m]
        Element length(s) ``h``.

    Returns
    -------
    ndarray, shape (m, 4) [1, m, 1, m]
    """
    h = length
    return np.stack(
        [
            1.0 - 3.0 * s**2 + 2.0 * s**3,
            h * (s - 2.0 * s**2 + s**3),
            3.0 * s**2 - 2.0 * s**3,
            h * (-(s**2) + s**3),
        ],
        axis=-1,
    )


def _hermite_slopes(s: np.ndarray, h: np.ndarray) -> np.ndarray:
    """``dN/dx`` of the Hermite cubics, shape (m, 4) [1/m, 1, 1/m, 1]."""
    return np.stack(
        [
            (-6.0 * s + 6.0 * s**2) / h,
            1.0 - 4.0 * s + 3.0 * s**2,
            (6.0 * s - 6.0 * s**2) / h,
            -2.0 * s + 3.0 * s**2,
        ],
        axis=-1,
    )


def _hermite_curvatures(s: np.ndarray, h: float) -> np.ndarray:
    """``d²N/dx²`` of the Hermite cubics, shape (m, 4) [1/m², 1/m, 1/m², 1/m]."""
    return np.stack(
        [(-6.0 + 12.0 * s) / h**2, (-4.0 + 6.0 * s) / h, (6.0 - 12.0 * s) / h**2,
         (-2.0 + 6.0 * s) / h],
        axis=-1,
    )


def tapered_element_matrices(
    flexural_rigidity: tuple[float, float], mass_per_length: tuple[float, float], length: float
) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and consistent mass of a Hermite element whose EJ and µ vary linearly.

    ``K_e = ∫ EJ(x) N''ᵀ N'' dx`` and ``M_e = ∫ µ(x) Nᵀ N dx`` over the element, by 4-point
    Gauss–Legendre quadrature, exact for linear ``EJ`` (degree 3) and ``µ`` (degree 7). A
    prismatic element (equal end values) uses the closed forms above.

    Parameters
    ----------
    flexural_rigidity : (float, float) [N m²]
        ``EJ`` at the element's start and end.
    mass_per_length : (float, float) [kg/m]
        ``µ`` at the start and end.
    length : float [m]

    Returns
    -------
    stiffness, mass : ndarray, shape (4, 4)
    """
    (ej_a, ej_b), (mu_a, mu_b), h = flexural_rigidity, mass_per_length, length
    s, weights = _GAUSS_POINTS, _GAUSS_WEIGHTS
    if ej_a == ej_b:
        stiffness = beam_element_stiffness(ej_a, h)
    else:
        b = _hermite_curvatures(s, h)
        ej = ej_a + (ej_b - ej_a) * s
        stiffness = h * np.einsum("g,gi,gj->ij", weights * ej, b, b)
    if mu_a == mu_b:
        mass = beam_element_mass(mu_a, h)
    else:
        n = hermite_shape_functions(s, h)
        mu = mu_a + (mu_b - mu_a) * s
        mass = h * np.einsum("g,gi,gj->ij", weights * mu, n, n)
    return stiffness, mass


def _read_only(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


def _stiffness(name: str, value: Any) -> float:
    """A support stiffness: a real number >= 0 or ``inf`` (rigid)."""
    if isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool) \
            and value == math.inf:
        return math.inf
    try:
        return _checks.non_negative(name, value)
    except ParameterError as exc:
        raise ParameterError(f"{exc} (use inf for a rigid support, 0 for none)") from None


def _fraction(name: str, value: Any) -> float:
    """A loss fraction in [0, 1): 1 would remove the element or the support."""
    value = _checks.real(name, value)
    if not 0.0 <= value < 1.0:
        raise ParameterError(
            f"{name} must be a fraction in [0, 1) (0.2 = 20 % loss; 1 would remove the part), "
            f"got {value!r}"
        )
    return value


@dataclass(frozen=True)
class Support:
    """A bearing of the deck at ``position``.

    Parameters
    ----------
    position : float [m]
        Bridge coordinate, ``0 <= position <= span``.
    vertical_stiffness : float [N/m]
        ``inf`` (default): rigid; a finite value: a vertical spring; 0: no vertical restraint.
    rotational_stiffness : float [N m/rad]
        0 (default): free to rotate (pinned); ``inf``: clamped; a finite value: a rotational
        spring (e.g. an integral abutment).
    """

    position: float
    vertical_stiffness: float = math.inf
    rotational_stiffness: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _checks.real("support position", self.position))
        vertical = _stiffness("vertical_stiffness", self.vertical_stiffness)
        rotational = _stiffness("rotational_stiffness", self.rotational_stiffness)
        if vertical == 0.0 and rotational == 0.0:
            raise ParameterError(
                f"the support at x = {self.position:g} m has vertical_stiffness = 0 and "
                "rotational_stiffness = 0: it restrains nothing; give one of them a value > 0 "
                "or leave the support out"
            )
        object.__setattr__(self, "vertical_stiffness", vertical)
        object.__setattr__(self, "rotational_stiffness", rotational)

    @classmethod
    def pinned(cls, position: float) -> Support:
        """Rigid vertically, free to rotate."""
        return cls(position)

    @classmethod
    def fixed(cls, position: float) -> Support:
        """Clamped: rigid vertically and in rotation."""
        return cls(position, math.inf, math.inf)


def _end_values(name: str, value: Any) -> tuple[float, float]:
    """A section property: one value (constant) or a (start, end) pair (linear), each > 0."""
    if isinstance(value, (list, tuple, np.ndarray)):
        if len(value) != 2:
            raise ParameterError(
                f"{name} must be one value or a (start, end) pair, got {len(value)} values"
            )
        return (_checks.positive(f"{name}[0]", value[0]), _checks.positive(f"{name}[1]", value[1]))
    value = _checks.positive(name, value)
    return (value, value)


@dataclass(frozen=True)
class Section:
    """A stretch ``start <= x <= end`` of the deck with its own second moment and mass.

    A property given as one value is constant over the stretch; given as a ``(start, end)`` pair
    it varies linearly in ``x`` (piecewise-linear sections describe a haunched girder).

    Parameters
    ----------
    start, end : float [m]
        Limits in bridge coordinates, ``0 <= start < end <= span``.
    second_moment : float or (float, float) [m⁴]
        ``J``, > 0.
    mass_per_length : float or (float, float) or None [kg/m]
        ``µ``, > 0; ``None`` keeps the bridge's ``mass_per_length``.
    """

    start: float
    end: float
    second_moment: float | tuple[float, float]
    mass_per_length: float | tuple[float, float] | None = None

    def __post_init__(self) -> None:
        start = _checks.real("section start", self.start)
        end = _checks.real("section end", self.end)
        if not end > start:
            raise ParameterError(f"section end ({end:g} m) must be > its start ({start:g} m)")
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "end", end)
        object.__setattr__(self, "second_moment", _end_values("second_moment", self.second_moment))
        if self.mass_per_length is not None:
            object.__setattr__(
                self, "mass_per_length", _end_values("mass_per_length", self.mass_per_length)
            )

    def _at(self, ends: tuple[float, float], x: float) -> float:
        s = (x - self.start) / (self.end - self.start)
        return ends[0] if ends[0] == ends[1] else ends[0] + (ends[1] - ends[0]) * s


@dataclass(frozen=True)
class Damage:
    """A named loss of stiffness (and optionally mass) of the bridge.

    Parameters
    ----------
    kind : {"element", "zone", "global", "support"}
        ``"element"``: one element (``element``, an index of the mesh, as VBI-2D's single-element
        damage); ``"zone"``: every element in ``start <= x <= end`` (a node is put at both
        limits); ``"global"``: the whole deck; ``"support"``: the springs of support number
        ``support`` (both finite stiffnesses are reduced; a rigid component cannot be).
    stiffness_loss : float [-]
        Fraction of ``EJ`` (or of the support stiffness) lost, in [0, 1).
    mass_loss : float [-]
        Fraction of ``µ`` lost, in [0, 1) (not for ``"support"``).
    element : int, optional
        Element index, ``0 .. n_elements − 1`` (``"element"`` only).
    start, end : float [m], optional
        Zone limits (``"zone"`` only).
    support : int, optional
        Index into :attr:`Bridge.supports`, left to right (``"support"`` only).
    """

    kind: str
    stiffness_loss: float
    mass_loss: float = 0.0
    element: int | None = None
    start: float | None = None
    end: float | None = None
    support: int | None = None

    def __post_init__(self) -> None:
        _checks.choice("damage kind", self.kind, DAMAGE_KINDS)
        object.__setattr__(self, "stiffness_loss", _fraction("stiffness_loss", self.stiffness_loss))
        object.__setattr__(self, "mass_loss", _fraction("mass_loss", self.mass_loss))
        needs = {"element": ("element",), "zone": ("start", "end"), "global": (),
                 "support": ("support",)}[self.kind]
        for name in ("element", "start", "end", "support"):
            given = getattr(self, name) is not None
            if given and name not in needs:
                raise ParameterError(
                    f"{name}={getattr(self, name)!r} does not apply to damage kind "
                    f"{self.kind!r} (it takes {', '.join(needs) or 'no location'}); leave it out"
                )
            if not given and name in needs:
                raise ParameterError(f"damage kind {self.kind!r} needs {name}")
        if self.kind == "element":
            if isinstance(self.element, bool) or not isinstance(self.element, (int, np.integer)):
                raise TypeError(f"damage element must be an integer index, got {self.element!r}")
            if self.element < 0:
                raise ParameterError(f"damage element must be >= 0, got {self.element}")
        if self.kind == "support":
            if isinstance(self.support, bool) or not isinstance(self.support, (int, np.integer)):
                raise TypeError(f"damage support must be an integer index, got {self.support!r}")
            if self.support < 0:
                raise ParameterError(f"damage support must be >= 0, got {self.support}")
            if self.mass_loss != 0.0:
                raise ParameterError("mass_loss does not apply to damage kind 'support'")
        if self.kind == "zone":
            start = _checks.real("damage start", self.start)
            end = _checks.real("damage end", self.end)
            if not end > start:
                raise ParameterError(f"damage end ({end:g} m) must be > its start ({start:g} m)")
            object.__setattr__(self, "start", start)
            object.__setattr__(self, "end", end)


def _default_supports(span: float) -> tuple[Support, ...]:
    return (Support.pinned(0.0), Support.pinned(span))


def _share_elements(lengths: np.ndarray, n_elements: int) -> np.ndarray:
    """Elements per segment: each >= 1, summing to ``n_elements``, longest element minimal."""
    counts = np.ones(lengths.size, dtype=int)
    for _ in range(n_elements - lengths.size):
        counts[np.argmax(lengths / counts)] += 1  # split the segment with the longest elements
    return counts


@dataclass(frozen=True)
class Bridge:
    """FE beam on supports, with sections, damage and Rayleigh damping (paper §2.1.2, Eqs. 6–7).

    Parameters
    ----------
    span : float [m]
        Length of the deck (the beam), from ``x = 0`` to ``x = span``. For the default supports
        (pinned at both ends) it is the span ``L`` between them.
    youngs_modulus : float [N/m²]
        ``E``.
    second_moment : float [m⁴]
        Second moment of area ``J`` wherever no :class:`Section` says otherwise.
    mass_per_length : float [kg/m]
        ``µ`` wherever no :class:`Section` says otherwise.
    damping_ratio : float [-]
        ``ξ`` in ``[0, 1)``, applied to modes 1 and 2 of the FE model.
    n_elements : int, default 20
        Number of elements (the paper uses 20), shared out over the segments between key points
        (module docstring).
    name : str or None
        Label, e.g. the parameter-set name.
    supports : tuple of Support, optional
        Default: pinned at ``x = 0`` and ``x = span`` (simply supported). Any number, at distinct
        positions on the deck; they must prevent rigid-body motion.
    sections : tuple of Section, optional
        Non-overlapping stretches with their own ``J`` (and ``µ``).
    damage : tuple of Damage, optional
        Losses; several on one element multiply (two 20 % losses leave 64 %).

    Notes
    -----
    The DOF ordering and the sign convention are described in the module docstring. Matrices
    are computed once and returned as read-only arrays. Rayleigh damping ``C = αM + βK`` uses
    the whole ``K``, support springs included.

    Raises
    ------
    ParameterError
        A value out of range, a support, section or damage off the deck, overlapping sections,
        an element or support index that does not exist, or supports that leave a mechanism (the
        message names the DOF that nothing restrains).
    """

    span: float
    youngs_modulus: float
    second_moment: float
    mass_per_length: float
    damping_ratio: float
    n_elements: int = 20
    name: str | None = None
    supports: tuple[Support, ...] | None = None
    sections: tuple[Section, ...] = field(default=())
    damage: tuple[Damage, ...] = field(default=())

    def __post_init__(self) -> None:
        object.__setattr__(self, "span", _checks.positive("span", self.span))
        object.__setattr__(
            self, "youngs_modulus", _checks.positive("youngs_modulus", self.youngs_modulus)
        )
        object.__setattr__(
            self, "second_moment", _checks.positive("second_moment", self.second_moment)
        )
        object.__setattr__(
            self, "mass_per_length", _checks.positive("mass_per_length", self.mass_per_length)
        )
        object.__setattr__(
            self, "damping_ratio", _checks.in_range("damping_ratio", self.damping_ratio, 0.0, 1.0)
        )
        n_elements = _checks.positive_int("n_elements", self.n_elements)
        if n_elements < 2:
            raise ParameterError(
                f"n_elements must be >= 2 (two modes are needed for Rayleigh damping), "
                f"got {n_elements}"
            )
        object.__setattr__(self, "n_elements", n_elements)
        if self.name is not None and not isinstance(self.name, str):
            raise TypeError(f"name must be a str or None, got {self.name!r}")
        supports = _default_supports(self.span) if self.supports is None else self.supports
        object.__setattr__(self, "supports", self._check_supports(supports))
        object.__setattr__(self, "sections", self._check_sections(self.sections))
        object.__setattr__(self, "damage", self._check_damage(self.damage))
        self._check_mechanism()

    # ----------------------------------------------------------------- input checks
    def _on_deck(self, what: str, x: float) -> None:
        if not -_MERGE * self.span <= x <= self.span * (1.0 + _MERGE):
            raise ParameterError(
                f"{what} x = {x:g} m is off the deck; positions must lie in [0, span = "
                f"{self.span:g}] m"
            )

    def _check_supports(self, supports: Any) -> tuple[Support, ...]:
        if isinstance(supports, Support) or not isinstance(supports, Sequence):
            raise TypeError(f"supports must be a sequence of Support, got {supports!r}")
        for support in supports:
            if not isinstance(support, Support):
                raise TypeError(f"supports must hold vbi.bridge.Support items, got {support!r}")
            self._on_deck("support", support.position)
        ordered = tuple(sorted(supports, key=lambda s: s.position))
        if not ordered:
            raise ParameterError("supports must not be empty: the deck would be a mechanism")
        gaps = np.diff([s.position for s in ordered])
        if gaps.size and gaps.min() <= _MERGE * self.span:
            at = ordered[int(np.argmin(gaps))].position
            raise ParameterError(
                f"two supports at x = {at:g} m; give one support per position (add the "
                "stiffnesses of bearings that act together)"
            )
        return ordered

    def _check_sections(self, sections: Any) -> tuple[Section, ...]:
        if isinstance(sections, Section) or not isinstance(sections, Sequence):
            raise TypeError(f"sections must be a sequence of Section, got {sections!r}")
        for section in sections:
            if not isinstance(section, Section):
                raise TypeError(f"sections must hold vbi.bridge.Section items, got {section!r}")
            self._on_deck("section start", section.start)
            self._on_deck("section end", section.end)
        ordered = tuple(sorted(sections, key=lambda s: s.start))
        for left, right in zip(ordered, ordered[1:], strict=False):
            if right.start < left.end - _MERGE * self.span:
                raise ParameterError(
                    f"sections [{left.start:g}, {left.end:g}] m and [{right.start:g}, "
                    f"{right.end:g}] m overlap; each x may belong to one section only"
                )
        return ordered

    def _check_damage(self, damage: Any) -> tuple[Damage, ...]:
        if isinstance(damage, Damage) or not isinstance(damage, Sequence):
            raise TypeError(f"damage must be a sequence of Damage, got {damage!r}")
        for item in damage:
            if not isinstance(item, Damage):
                raise TypeError(f"damage must hold vbi.bridge.Damage items, got {item!r}")
            if item.kind == "zone":
                self._on_deck("damage zone start", item.start)
                self._on_deck("damage zone end", item.end)
            elif item.kind == "element" and item.element >= self.n_elements:
                raise ParameterError(
                    f"damage element {item.element} does not exist: the mesh has elements "
                    f"0 .. {self.n_elements - 1}"
                )
            elif item.kind == "support":
                if item.support >= len(self.supports):
                    raise ParameterError(
                        f"damage support {item.support} does not exist: the bridge has supports "
                        f"0 .. {len(self.supports) - 1} (left to right)"
                    )
                support = self.supports[item.support]
                if math.inf in (support.vertical_stiffness, support.rotational_stiffness):
                    raise ParameterError(
                        f"damage of support {item.support} (x = {support.position:g} m): a rigid "
                        "(inf) stiffness cannot lose a fraction; give that support finite "
                        "vertical_stiffness and rotational_stiffness"
                    )
        return tuple(damage)

    def _check_mechanism(self) -> None:
        """Refuse supports that leave a zero-energy mode of the stiffness matrix.

        The diagonally scaled stiffness ``D^-½ K D^-½`` (unit diagonal) of a restrained beam has
        eigenvalues well above round-off; a rigid-body motion that no support resists makes the
        smallest one vanish. Its eigenvector, fitted on the nodal deflections as ``w = a + b x``,
        says whether the beam translates or rotates, and about which point.
        """
        stiffness = self.stiffness_matrix
        scale = 1.0 / np.sqrt(np.diag(stiffness))
        scaled = stiffness * scale[:, None] * scale[None, :]
        values, vectors = scipy.linalg.eigh(scaled, subset_by_index=[0, 0])
        if values[0] > _MECHANISM:
            return
        mode = vectors[:, 0] * scale
        labels = self.dof_labels
        w_dofs = [i for i, label in enumerate(labels) if label.startswith("w_")]
        x_w = self.node_positions[[int(labels[i][2:]) for i in w_dofs]]
        theta = [i for i, label in enumerate(labels) if label.startswith("theta_")]
        rotation = float(np.median(mode[theta])) if theta else 0.0
        scale_w = np.abs(mode[w_dofs]).max() if w_dofs else 0.0
        if abs(rotation) * self.span <= 1e-6 * scale_w:
            free = labels[w_dofs[0]]
            motion = "translate vertically as a rigid body"
        else:
            centre = x_w[0] - mode[w_dofs[0]] / rotation if w_dofs else 0.0
            node = int(np.argmin(np.abs(self.node_positions - centre)))
            free = f"theta_{node}" if f"theta_{node}" in labels else labels[theta[0]]
            motion = f"rotate as a rigid body about x = {centre:.6g} m"
        raise ParameterError(
            f"the supports {self._describe_supports()} leave a mechanism: the stiffness matrix "
            f"is singular (smallest scaled eigenvalue {values[0]:.2g}) and the beam can "
            f"{motion}; DOF {free} is free. Add a support or give one a vertical or rotational "
            "stiffness"
        )

    def _describe_supports(self) -> str:
        def stiffness(k: float, unit: str) -> str:
            return "rigid" if k == math.inf else f"{k:g} {unit}"

        return "; ".join(
            f"x = {s.position:g} m (vertical {stiffness(s.vertical_stiffness, 'N/m')}, "
            f"rotational {stiffness(s.rotational_stiffness, 'N m/rad')})" for s in self.supports
        )

    # ----------------------------------------------------------------- construction
    @classmethod
    def from_first_frequency(
        cls,
        span: float,
        first_frequency: float,
        mass_per_length: float,
        youngs_modulus: float,
        damping_ratio: float,
        n_elements: int = 20,
        name: str | None = None,
    ) -> Bridge:
        """Build a simply supported bridge whose ``J`` reproduces a measured first frequency.

        ``J`` follows from the Euler–Bernoulli closed form ``f1 = (π / 2L²) √(EJ/µ)``, i.e.
        ``J = µ (2 L² f1 / π)² / E``. The FE model's first frequency then agrees with
        ``first_frequency`` to the FE discretisation error (about 1e-7 relative for 20 elements).

        Parameters
        ----------
        span : float [m]
        first_frequency : float [Hz]
            Measured ``f1``.
        mass_per_length : float [kg/m]
        youngs_modulus : float [N/m²]
        damping_ratio : float [-]
        n_elements : int, default 20
        name : str or None

        Returns
        -------
        Bridge
        """
        span = _checks.positive("span", span)
        first_frequency = _checks.positive("first_frequency", first_frequency)
        mass_per_length = _checks.positive("mass_per_length", mass_per_length)
        youngs_modulus = _checks.positive("youngs_modulus", youngs_modulus)
        flexural_rigidity = mass_per_length * (2.0 * span**2 * first_frequency / math.pi) ** 2
        return cls(
            span=span,
            youngs_modulus=youngs_modulus,
            second_moment=flexural_rigidity / youngs_modulus,
            mass_per_length=mass_per_length,
            damping_ratio=damping_ratio,
            n_elements=n_elements,
            name=name,
        )

    @classmethod
    def continuous(
        cls,
        span_lengths: Sequence[float],
        youngs_modulus: float,
        second_moment: float,
        mass_per_length: float,
        damping_ratio: float,
        *,
        n_elements: int | None = None,
        **kwargs: Any,
    ) -> Bridge:
        """A continuous deck over pinned supports at the ends of consecutive spans.

        Parameters
        ----------
        span_lengths : sequence of float [m]
            Lengths of the spans, left to right (e.g. ``(20, 30, 20)``).
        youngs_modulus, second_moment, mass_per_length, damping_ratio
            As for :class:`Bridge`.
        n_elements : int, optional
            Total number of elements; default 20 per span.
        **kwargs
            ``name``, ``sections``, ``damage`` as for :class:`Bridge`.
        """
        lengths = _checks.finite_array("span_lengths", span_lengths, ndim=1)
        if lengths.size == 0 or np.any(lengths <= 0.0):
            raise ParameterError(f"span_lengths must be one or more lengths > 0, got {lengths}")
        positions = np.concatenate([[0.0], np.cumsum(lengths)])
        return cls(
            span=float(positions[-1]), youngs_modulus=youngs_modulus,
            second_moment=second_moment, mass_per_length=mass_per_length,
            damping_ratio=damping_ratio,
            n_elements=20 * lengths.size if n_elements is None else n_elements,
            supports=tuple(Support.pinned(float(x)) for x in positions), **kwargs,
        )

    def with_damage(self, *damage: Damage) -> Bridge:
        """This bridge with ``damage`` added to its own (same mesh, supports and sections)."""
        return replace(self, damage=self.damage + tuple(damage))

    # ----------------------------------------------------------------- geometry and DOFs
    @property
    def flexural_rigidity(self) -> float:
        """``E J`` of the reference section [N m²] (see :attr:`element_flexural_rigidity`)."""
        return self.youngs_modulus * self.second_moment

    @property
    def support_positions(self) -> np.ndarray:
        """Support positions, left to right, shape (n_supports,) [m]."""
        return np.array([s.position for s in self.supports])

    @property
    def span_lengths(self) -> np.ndarray:
        """Distances between consecutive supports, shape (n_supports − 1,) [m]."""
        return np.diff(self.support_positions)

    @cached_property
    def _mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """Node positions (n_elements + 1,) and element lengths (n_elements,) [m]."""
        keys = [0.0, self.span, *(s.position for s in self.supports)]
        keys += [x for section in self.sections for x in (section.start, section.end)]
        keys += [x for d in self.damage if d.kind == "zone" for x in (d.start, d.end)]
        keys = np.unique(np.clip(keys, 0.0, self.span))
        keys = keys[np.concatenate([[True], np.diff(keys) > _MERGE * self.span])]
        keys[-1] = self.span
        lengths = np.diff(keys)
        if lengths.size > self.n_elements:
            raise ParameterError(
                f"n_elements = {self.n_elements} is fewer than the {lengths.size} stretches "
                f"between supports, section and damage limits (at x = "
                f"{', '.join(f'{x:g}' for x in keys)} m); use n_elements >= {lengths.size}"
            )
        counts = _share_elements(lengths, self.n_elements)
        nodes = np.concatenate(
            [np.linspace(a, b, n + 1)[:-1] for a, b, n in zip(keys[:-1], keys[1:], counts,
                                                             strict=True)] + [[self.span]]
        )
        elements = np.repeat(lengths / counts, counts)
        return _read_only(nodes), _read_only(elements)

    @property
    def node_positions(self) -> np.ndarray:
        """Node coordinates, shape (n_elements + 1,) [m], from 0 to ``span``."""
        return self._mesh[0]

    @property
    def element_lengths(self) -> np.ndarray:
        """Element lengths, shape (n_elements,) [m]."""
        return self._mesh[1]

    @property
    def element_length(self) -> float:
        """Longest element length [m] (``span / n_elements`` on a mesh of equal elements)."""
        return float(self.element_lengths.max())

    @property
    def n_free(self) -> int:
        """Number of free DOFs (``2 (n_elements + 1)`` minus one per rigid restraint)."""
        return int(self._free_dofs.size)

    @cached_property
    def support_nodes(self) -> np.ndarray:
        """Node index of each support, shape (n_supports,)."""
        return _read_only(np.array([int(np.argmin(np.abs(self.node_positions - s.position)))
                                    for s in self.supports]))

    @cached_property
    def _free_dofs(self) -> np.ndarray:
        """Indices of the free DOFs in the full DOF vector, shape (n_free,)."""
        n_full = 2 * (self.n_elements + 1)
        removed = []
        for support, node in zip(self.supports, self.support_nodes, strict=True):
            if support.vertical_stiffness == math.inf:
                removed.append(2 * node)
            if support.rotational_stiffness == math.inf:
                removed.append(2 * node + 1)
        return _read_only(np.setdiff1d(np.arange(n_full), removed))

    @cached_property
    def dof_labels(self) -> tuple[str, ...]:
        """Names of the free DOFs in order, e.g. ``("theta_0", "w_1", "theta_1", ...)``."""
        full = [f"{kind}_{node}" for node in range(self.n_elements + 1) for kind in ("w", "theta")]
        return tuple(full[i] for i in self._free_dofs)

    def expand(self, free: np.ndarray) -> np.ndarray:
        """Full DOF vectors from free ones: zeros at rigid restraints.

        Parameters
        ----------
        free : ndarray, shape (..., n_free)

        Returns
        -------
        ndarray, shape (..., 2 (n_elements + 1))
        """
        free = np.asarray(free, dtype=float)
        full = np.zeros(free.shape[:-1] + (2 * (self.n_elements + 1),))
        full[..., self._free_dofs] = free
        return full

    # ----------------------------------------------------------------- sections and damage
    @cached_property
    def _element_properties(self) -> tuple[np.ndarray, np.ndarray]:
        """``EJ`` and ``µ`` at the start and end of every element, shape (n_elements, 2) each."""
        nodes, lengths = self.node_positions, self.element_lengths
        rigidity = np.empty((self.n_elements, 2))
        mass = np.empty((self.n_elements, 2))
        stiffness_factor = np.ones(self.n_elements)
        mass_factor = np.ones(self.n_elements)
        for e in range(self.n_elements):
            middle = nodes[e] + 0.5 * lengths[e]
            inside = [s for s in self.sections if s.start <= middle <= s.end]
            for end, x in enumerate((nodes[e], nodes[e + 1])):
                if inside:  # evaluate the element's own section at its two ends
                    section = inside[0]
                    j = section._at(section.second_moment, x)
                    mu = self.mass_per_length if section.mass_per_length is None else \
                        section._at(section.mass_per_length, x)
                else:
                    j, mu = self.second_moment, self.mass_per_length
                rigidity[e, end] = self.youngs_modulus * j
                mass[e, end] = mu
        for item in self.damage:
            if item.kind == "element":
                hit = np.arange(self.n_elements) == item.element
            elif item.kind == "zone":
                middle = nodes[:-1] + 0.5 * lengths
                hit = (middle >= item.start) & (middle <= item.end)
            elif item.kind == "global":
                hit = np.ones(self.n_elements, dtype=bool)
            else:
                continue
            stiffness_factor[hit] *= 1.0 - item.stiffness_loss
            mass_factor[hit] *= 1.0 - item.mass_loss
        if np.any(stiffness_factor != 1.0):
            rigidity = rigidity * stiffness_factor[:, None]
        if np.any(mass_factor != 1.0):
            mass = mass * mass_factor[:, None]
        return _read_only(rigidity), _read_only(mass)

    @property
    def element_flexural_rigidity(self) -> np.ndarray:
        """``EJ`` at the start and end of each element, damage included, (n_elements, 2) [N m²]."""
        return self._element_properties[0]

    @property
    def element_mass_per_length(self) -> np.ndarray:
        """``µ`` at the start and end of each element, damage included, (n_elements, 2) [kg/m]."""
        return self._element_properties[1]

    @cached_property
    def support_stiffness(self) -> np.ndarray:
        """Finite support springs after damage, shape (n_supports, 2) [N/m, N m/rad].

        Columns: vertical, rotational; ``inf`` marks a rigid restraint (a removed DOF).
        """
        values = np.array([[s.vertical_stiffness, s.rotational_stiffness]
                           for s in self.supports])
        for item in self.damage:
            if item.kind == "support":
                values[item.support] *= 1.0 - item.stiffness_loss
        return _read_only(values)

    # ----------------------------------------------------------------- matrices
    @cached_property
    def _element_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """Element stiffness and mass matrices, shape (n_elements, 4, 4) each."""
        rigidity, mass = self._element_properties
        pairs = [tapered_element_matrices(tuple(rigidity[e]), tuple(mass[e]),
                                          float(self.element_lengths[e]))
                 for e in range(self.n_elements)]
        return (_read_only(np.array([k for k, _ in pairs])),
                _read_only(np.array([m for _, m in pairs])))

    @property
    def element_stiffness_matrices(self) -> np.ndarray:
        """``K_e`` of every element on ``(w_a, θ_a, w_b, θ_b)``, shape (n_elements, 4, 4)."""
        return self._element_matrices[0]

    @property
    def element_mass_matrices(self) -> np.ndarray:
        """``M_e`` of every element on ``(w_a, θ_a, w_b, θ_b)``, shape (n_elements, 4, 4)."""
        return self._element_matrices[1]

    def _assemble(self, elements: np.ndarray, springs: bool) -> np.ndarray:
        n_full = 2 * (self.n_elements + 1)
        full = np.zeros((n_full, n_full))
        for e in range(self.n_elements):
            full[2 * e : 2 * e + 4, 2 * e : 2 * e + 4] += elements[e]
        if springs:
            for node, (vertical, rotational) in zip(self.support_nodes, self.support_stiffness,
                                                    strict=True):
                if vertical != math.inf:
                    full[2 * node, 2 * node] += vertical
                if rotational != math.inf:
                    full[2 * node + 1, 2 * node + 1] += rotational
        free = self._free_dofs
        return _read_only(full[np.ix_(free, free)])

    @cached_property
    def mass_matrix(self) -> np.ndarray:
        """Consistent mass matrix ``M_b``, shape (n_free, n_free) [kg, kg m, kg m²]."""
        return self._assemble(self.element_mass_matrices, springs=False)

    @cached_property
    def stiffness_matrix(self) -> np.ndarray:
        """Stiffness matrix ``K_b``, support springs included, shape (n_free, n_free)."""
        return self._assemble(self.element_stiffness_matrices, springs=True)

    @cached_property
    def _eigenvalues(self) -> np.ndarray:
        """Squared circular frequencies ``ω²`` of the FE model, ascending, shape (n_free,)."""
        return _read_only(
            scipy.linalg.eigh(self.stiffness_matrix, self.mass_matrix, eigvals_only=True)
        )

    @cached_property
    def rayleigh_coefficients(self) -> tuple[float, float]:
        """Rayleigh coefficients ``(α [1/s], β [s])`` of ``C_b = α M_b + β K_b``.

        ``α = 2 ξ ω1 ω2 / (ω1 + ω2)``, ``β = 2 ξ / (ω1 + ω2)`` (paper §2.1.2), with ``ω1``,
        ``ω2`` the first two circular frequencies of the FE model, so modes 1 and 2 have
        damping ratio ``ξ`` exactly.
        """
        omega_1, omega_2 = np.sqrt(self._eigenvalues[:2])
        alpha = 2.0 * self.damping_ratio * omega_1 * omega_2 / (omega_1 + omega_2)
        beta = 2.0 * self.damping_ratio / (omega_1 + omega_2)
        return float(alpha), float(beta)

    @cached_property
    def damping_matrix(self) -> np.ndarray:
        """Rayleigh damping matrix ``C_b = α M_b + β K_b``, shape (n_free, n_free) [N s/m, ...]."""
        alpha, beta = self.rayleigh_coefficients
        return _read_only(alpha * self.mass_matrix + beta * self.stiffness_matrix)

    def natural_frequencies(self, n_modes: int | None = None) -> np.ndarray:
        """Undamped natural frequencies of the FE model.

        Solves the generalised symmetric eigenproblem ``K_b φ = ω² M_b φ``.

        Parameters
        ----------
        n_modes : int or None
            Number of lowest modes to return; all ``n_free`` when None.

        Returns
        -------
        ndarray, shape (n_modes,) [Hz]
            Ascending.
        """
        if n_modes is None:
            n_modes = self.n_free
        n_modes = _checks.positive_int("n_modes", n_modes)
        if n_modes > self.n_free:
            raise ParameterError(
                f"n_modes must be <= n_free = {self.n_free} for {self.n_elements} elements, "
                f"got {n_modes}"
            )
        return np.sqrt(self._eigenvalues[:n_modes]) / (2.0 * math.pi)

    # ----------------------------------------------------------------- location vectors
    def locate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Element and local coordinate of bridge positions.

        Parameters
        ----------
        x : ndarray, shape (m,) [m]

        Returns
        -------
        element : ndarray of int, shape (m,)
            The element holding ``x``: at a node the one to its right (the last element at
            ``span``); clipped to the end elements off the deck.
        s : ndarray, shape (m,) [-]
            ``(x − x_a) / h`` of that element, in [0, 1] on the deck.
        on_deck : ndarray of bool, shape (m,)
            ``0 <= x <= span``.
        """
        x = np.asarray(x, dtype=float)
        nodes = self.node_positions
        element = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, self.n_elements - 1)
        s = (x - nodes[element]) / self.element_lengths[element]
        on_deck = (x >= 0.0) & (x <= self.span)
        return element, np.where(on_deck, s, 0.0), on_deck

    def _shape_functions(self, x: object, derivative: bool) -> np.ndarray:
        positions = _checks.finite_array("x", x)
        scalar = positions.ndim == 0
        if positions.ndim > 1:
            raise ParameterError(
                f"x must be a scalar or 1-dimensional, got shape {positions.shape}"
            )
        positions = np.atleast_1d(positions)
        element, s, on_beam = self.locate(positions)
        h = self.element_lengths[element]
        values = (_hermite_slopes(s, h) if derivative else hermite_shape_functions(s, h))
        values[~on_beam] = 0.0
        full = np.zeros((positions.size, 2 * (self.n_elements + 1)))
        rows = np.arange(positions.size)[:, None]
        full[rows, 2 * element[:, None] + np.arange(4)] = values
        result = full[:, self._free_dofs]
        return result[0] if scalar else result

    def location_vector(self, x: float | np.ndarray) -> np.ndarray:
        """Hermite shape functions ``N(x)`` of the element under ``x`` on the free DOFs.

        The bridge deflection at ``x`` is ``w_b(x) = N(x)ᵀ w`` (paper Eq. 7), and a force ``F``
        at ``x`` (positive up) gives the nodal loads ``N(x) F``; a downward wheel load ``P > 0``
        therefore enters as ``−N(x) P``.

        Parameters
        ----------
        x : float or ndarray, shape (m,) [m]
            Bridge coordinate(s), ``0 <= x <= span`` on the beam.

        Returns
        -------
        ndarray, shape (n_free,) for scalar ``x``, else (m, n_free)
            Zero for positions off the beam. At a node the left element is used for the end
            node and the right element otherwise; both give the same values (C¹ continuity).
        """
        return self._shape_functions(x, derivative=False)

    def location_slope(self, x: float | np.ndarray) -> np.ndarray:
        """Derivatives ``dN/dx`` of the shape functions, so that ``w_b'(x) = N'(x)ᵀ w``.

        Parameters
        ----------
        x : float or ndarray, shape (m,) [m]
            Bridge coordinate(s).

        Returns
        -------
        ndarray, shape (n_free,) for scalar ``x``, else (m, n_free) [1/m for w, 1 for θ]
            Zero for positions off the beam.
        """
        return self._shape_functions(x, derivative=True)

    @cached_property
    def midspan_vector(self) -> np.ndarray:
        """``N(span / 2)``, shape (n_free,): deflection at the middle of the deck ``N_midᵀ w``.

        On a deck with an even number of equal spans the middle is a support (zero deflection).
        """
        return _read_only(self.location_vector(0.5 * self.span))
