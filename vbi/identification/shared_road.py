"""The Matérn-3/2 force prior with the wheels on one road: the rear wheels meet the front's road.

The latent-force priors (:mod:`vbi.identification.latent`) take the tyre force of each axle
as an independent process, so the contact displacement ``w_k = Lᵀ_k y − F_k / k_t`` under each
wheel (Eq. 3–4) is estimated as if every wheel ran on a road of its own. At a constant speed
``v`` wheel ``k`` runs where the leading wheel ran ``τ_k = s_k / v`` earlier (``s_k`` its
distance behind the leading axle):

    w_k(t) = w_1(t − τ_k) + Δ_k(t),

with ``Δ_k`` the difference of the bridge's deflection at the same point at the two times (zero
off the bridge). This module conditions the Matérn-3/2 model of one corner frequency and λ on
that relation. The state is the Matérn model's ``x = {y, ẏ, g, s}`` (``n_x = 2 n_dof + 2
n_axles``), a delay line of the leading wheel's road ``w_1`` at nodes ``s`` samples apart
(the stride, :data:`NODE_SPACING`: the most whole samples within 0.1 m of road, 4 at 22 m/s
and 1 kHz; ``s = 1`` is a node a sample, ``ζ_i = w_1(t_j − i h)``), and per following axle the
two states of a Matérn-3/2 process ``Δ_k`` (standard deviation :data:`DISCREPANCY_STD`,
corner :data:`DISCREPANCY_CORNER`). The line takes ``w_1(j)`` and shifts at the steps from
the samples ``j ≡ 0 (mod s)`` (``ζ_1(j + 1) = w_1(j)``, ``ζ_{i+1}(j + 1) = ζ_i(j)``: no noise)
and holds at the others, so that its node ``i`` holds ``w_1`` of sample ``p_j − (i − 1) s``,
``p_j = s ⌊(j − 1) / s⌋``. The relation is a further observation of zero,

    0 = Lᵀ_k y − F_k / k_t − Σ_i c_i ζ_i − Δ_k + ε_k,

with the leading wheel's road at time ``t_j − τ_k`` interpolated on the nodes around it
(:func:`_relation_table`, :func:`_taps`): for ``s = 1`` linearly, ``(1 − α) ζ_D + α ζ_{D+1}``
with ``τ_k / h = D + α`` (nodes 22 mm apart at 22 m/s and 1 kHz); for ``s > 1`` by the cubic
through the two nodes either side (88 mm apart at 22 m/s and 1 kHz: a linear interpolation
there smooths the road the rear wheel is tied to and lowered the IRI, :data:`NODE_SPACING`);
``ε_k`` of standard deviation :func:`_interpolation_std` takes up the interpolation (the
model's own interpolation error for ``s > 1``, :data:`INTERPOLATION_STD` for a node a
sample). For the half-car at 22 m/s and 1 kHz that is 70 states (12 + 56 + 2; 230 with a
node a sample, whose filter steps, ``O(n²)``, cost 11 times as much; at 10 m/s 64 against
490). At a speed that
varies (braking, a GPS-tracked record) the delay of each sample follows the axle positions of
the record (:attr:`vbi.Measurement.axle_positions`): ``τ_k(t_j)`` is the time the leading axle
took to the place where axle ``k`` is at ``t_j``, so ``D_k`` and ``α_k``, and the relation's
row, change from sample to sample (:meth:`SharedRoadModel.observation_at`); the delay line
is as long as the largest delay.

Start. The record is a window of a longer drive: the Matérn model's observable part (forces
and suspension states) starts as the independent prior starts it, from ``σ² P_∞`` of its
stationary filter (the state known as well as a long-running filter of the accelerations
knows it; its stationary prior instead, measured in session 12, made the rear wheel's first
10 m of profile 6× worse), the rigid-body positions and
velocities of the free vehicle, which the relation makes observable (a pitch of the vehicle
moves its wheels apart on the road), start unknown (standard deviations
:data:`START_POSITION_STD`, :data:`START_VELOCITY_STD`), but for the motions that keep all
wheels on one straight road (a common height and grade), which the relations do not see and
which are the reference of ``w_v`` (0 at the first sample, as in the independent prior). A
relation is observed only once its wheel runs on road that the leading wheel crossed within
the record (from sample ``⌊τ_k / h⌋ + 1``): the road between the wheels at the start, which
no relation reads, needs no prior.
The filter is therefore time-varying: a Kalman filter over the full state whose covariance
prediction uses the structure of the transition (the delay line is a shift, or held),
``O(n² m)`` a step, whose gain, once converged, is held with the model's period (``s``
samples: the line's schedule and the relations' rows repeat; at a constant speed only: a
varying delay changes the observation at every sample), then the smoother of Durbin &
Koopman (2012, §4.4: ``r_{j−1}``, the fast state smoother) for the means and the backward
recursion of ``N_j`` for the variances of the forces (over the samples of a held stationary
filter, ``s = 1``, at once). The loops are compiled
when numba is installed (:mod:`vbi.identification._shared_road_kernels`).

Hyperparameters. At a λ, the corner frequency and σ² are those the independent Matérn method
takes at that λ (:func:`vbi.identification.latent.most_likely_model`). λ is chosen by the
likelihood of the accelerations under the conditioned prior, ``log p(d | λ) = log p(d, 0) −
log p(0)`` (the relations' zeros under the unconditioned prior taken out by a filter of the
relations alone), on ``λ_0 2^{−u}`` around the independent rule's ``λ_0`` (:func:`choose`):
conditioning two independent force priors on one road halves the prior variance of what the
wheels share, and the likelihood's maximum lies near ``u = 1`` (``studies/shared_road.py``).
The bridge term, the interpolation and the start standard deviations are stated constants.

Channels. Each accelerometer's noise is its own (a noise at a given SNR is a share of each
channel's power): the record and the sensors' observation rows are scaled by the inverse of
each channel's noise standard deviation, estimated from its second differences
(:func:`channel_noise_std`), before the Matérn rule and this model see them, so that one σ²
fits the scaled channels (:func:`_weighted`; not with a noise variance the caller states).

Damped contact elements (the laboratory vehicles' suspensions, Eq. 3 ``k_c e + c_c ė = F``,
session 16): ``w_k = Lᵀ_k y − e_k`` with the deflection ``e_k`` a filtered force, so each
one's deflection is a state of the model (:func:`with_deflection_states`, stepped by the map
that gives the identified profile its deflection, started quasi-static, ``e_1 = F_1 / k_c``),
and the relation reads ``Lᵀ_k y − e_k``.

Units SI: ``w`` [m], forces [N], accelerations [m/s²]. Force sign as in
:mod:`vbi.identification.latent` (``F`` positive in extension, ``g = −F``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import weakref
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg

from vbi import _checks, _lti
from vbi.errors import ParameterError, SolverError
from vbi.identification import _kernels, _parallel, _shared_road_kernels, latent, road
from vbi.identification.contact import deflection_step
from vbi.identification.registry import Estimate, LamChoice, Problem
from vbi.seeds import derived_seed
from vbi.vehicle import Vehicle

__all__ = [
    "CONSTANT_DELAY_TOLERANCE",
    "DISCREPANCY_CORNER",
    "DISCREPANCY_STD",
    "INTERPOLATION_STD",
    "NODE_SPACING",
    "NODE_SPACING_SHARE",
    "START_POSITION_STD",
    "START_VELOCITY_STD",
    "WEIGH_CHANNELS",
    "SharedRoadModel",
    "SharedRoadPosterior",
    "channel_noise_std",
    "choose",
    "estimate",
    "log_likelihood",
    "posterior_draws",
    "relations_log_likelihood",
    "shared_road_model",
    "smooth",
    "with_deflection_states",
]

#: Standard deviation of the bridge's deflection difference ``Δ_k`` [m]: off the bridge it is
#: 0; on the study's bridges under the half-car ``w_2(t) − w_1(t − τ)`` measured 0.17–0.76 mm
#: rms (span 15 class A to span 35 class E, session 12); 1 mm instead changed no result by
#: more than 0.02 points of force RMSE on two span-35 crossings.
DISCREPANCY_STD = 5e-4
#: Corner frequency of ``Δ_k`` [Hz]: a vehicle crosses a span in about a second.
DISCREPANCY_CORNER = 1.0
#: Standard deviation of the linear interpolation of the road between samples [m] (measured on
#: the approach: 0.9 µm rms for class A, 15 µm for class E; 15 µm instead of 2 µm changed
#: nothing measurable on two span-35 crossings).
INTERPOLATION_STD = 2e-6
#: Standard deviations of the rigid-body positions [m or rad] and velocities [m/s or rad/s]
#: of the vehicle at the first sample, on the motions
#: the relations see (the straight-road motions are the reference: :func:`_rigid_start`):
#: broad against what a road holds within a wheelbase, not diffuse. Measured (session 12, with
#: the earlier starts of the docs' account): 5 cm on the positions and on the road between the
#: wheels gave a class E record a log p 94 lower and an IRI 2.1 % high (0.5 m: 0.35 %); 1 m/s
#: on the velocities let the covariance filter lose precision (on
#: 6 of 10 span-15 class A records the likelihood grew as λ fell, and the rule took the end of
#: its range), 5 m and 1 m/s broke it on a class C record.
START_POSITION_STD = 0.5
START_VELOCITY_STD = 0.1


@dataclass(frozen=True)
class SharedRoadModel:
    """The Matérn-3/2 model of one corner and λ conditioned on one road (module docstring).

    Attributes
    ----------
    base : LatentForceModel
        The independent Matérn-3/2 model (state ``x``, ``n_x`` entries).
    transition, process : ndarray, shape (n, n)
        ``T`` and the process covariance [state units²] of the full state
        ``{x, ζ_1 … ζ_{D+1}, Δ}``.
    observation : ndarray, shape (m, n)
        Sensors (rows ``0 … n_sensors − 1``) and the relation of each following axle, but
        for the relations' entries on the delay line, which depend on the delay: the rows of
        sample ``j`` are :meth:`observation_at`.
    noise : ndarray, shape (m,)
        Variances of the observation noise: σ² [(m/s²)²] and ``ε²`` [m²].
    start : ndarray, shape (n, n)
        Covariance of the state at the first sample.
    delays : ndarray, shape (1, n_axles) or (n_samples, n_axles) [samples]
        ``τ_k / h`` of each axle behind the leading one (0 for it): one row at a constant
        speed, one per sample of the record at a varying one (NaN where the axle is behind
        the leading axle's first position).
    leading : int
        Index of the leading axle.
    stride : int
        Samples between the delay line's nodes (module docstring): the line takes ``w_1``
        and shifts at the steps from the samples ``j ≡ 0 (mod stride)`` on, and holds at the
        others; ``transition`` is the shifting step's (:meth:`transition_at`).
    """

    base: latent.LatentForceModel
    transition: np.ndarray
    process: np.ndarray
    observation: np.ndarray
    noise: np.ndarray
    start: np.ndarray
    delays: np.ndarray
    leading: int
    stride: int = 1

    @cached_property
    def n_x(self) -> int:
        """Length of the Matérn model's state ``x``."""
        return self.base.n_state

    @cached_property
    def following(self) -> list[int]:
        """The axles behind the leading one, in the order of the relations."""
        return [k for k in range(self.delays.shape[1]) if k != self.leading]

    @cached_property
    def _table(self) -> _RelationTable:
        return _relation_table(self.delays, self.following, self.stride)

    @cached_property
    def starts(self) -> np.ndarray:
        """First sample at which each observation row is made, shape (m,): 0 for the sensors;
        for the relation of axle ``k`` the first sample at which both nodes it reads hold road
        the leading wheel crossed within the record (for one node a sample, ``stride = 1``:
        ``j ≥ ⌊τ_k / h⌋ + 1``; so they stay as the vehicle moves on)."""
        n_sensors = self.base.observation.shape[0]
        return np.concatenate([np.zeros(n_sensors, dtype=np.int64), self._table.starts])

    @cached_property
    def n_delay(self) -> int:
        """Length of the delay line: the oldest node a relation reads."""
        return self._table.n_delay

    @property
    def constant(self) -> bool:
        """Whether the observation rows are the same at every sample (a constant speed and a
        node a sample): only then may a filter hold its gain."""
        return self._table.first.shape[0] == 1

    @property
    def varying(self) -> bool:
        """Whether the delays are the record's, sample by sample (a speed that varies)."""
        return self.delays.shape[0] > 1

    @property
    def period(self) -> int:
        """The period [samples] of the model's transitions and observation rows: 1 at a
        constant speed with a node a sample, ``stride`` at a constant speed, 0 (none) at a
        varying one. A filter may hold a gain of this period once it has converged."""
        return 0 if self.varying else self.stride

    @cached_property
    def relation_columns(self) -> tuple[np.ndarray, np.ndarray]:
        """Per row of the relation table and relation: the column of the first node a relation
        reads (it reads that and the next, older ones) and its interpolation's weights on them
        (:func:`_relation_table`); shapes (n_c, n_relations) int and (n_c, n_relations,
        n_taps). Sample ``j`` takes row ``j mod n_c``: one row at a constant speed with a node
        a sample, ``stride`` rows (the phases of ``j``) at a constant speed, one per sample at
        a varying one (before a relation's start: ``ζ_1`` and 0, never read)."""
        table = self._table
        return self.n_x + table.first, table.weights

    def observation_at(self, j: int) -> np.ndarray:
        """The observation rows at sample ``j``, shape (m, n): :attr:`observation` with each
        relation's delay-line entries, minus its interpolation's weights (for a node a sample
        ``−(1 − α)`` on ``ζ_D`` and ``−α`` on ``ζ_{D+1}``)."""
        return self._constant_rows if self.constant else self._rows(
            j % self._table.first.shape[0])

    def _rows(self, c: int) -> np.ndarray:
        columns, weights = self.relation_columns
        out = self.observation.copy()
        rows = self.base.observation.shape[0] + np.arange(len(self.following))
        for t in range(weights.shape[2]):
            out[rows, columns[c] + t] -= weights[c, :, t]
        return out

    @cached_property
    def _constant_rows(self) -> np.ndarray:
        return self._rows(0)

    @cached_property
    def _all(self) -> _Rows:
        return _Rows(self, np.arange(self.observation.shape[0]))

    @cached_property
    def _relations(self) -> _Rows:
        return _Rows(self, np.arange(self.base.observation.shape[0], self.observation.shape[0]))

    @cached_property
    def blocks(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int]:
        """The transition as the compiled kernels take it: ``T[:n_x, :n_x]``, the row
        ``T[n_x, :n_x]`` (``ζ_1 = w_1``), the bridge terms' block, the line's length and the
        stride (:mod:`vbi.identification._shared_road_kernels`)."""
        n_x, rest = self.n_x, self.n_x + self.n_delay
        T = self.transition
        return (np.ascontiguousarray(T[:n_x, :n_x]), np.ascontiguousarray(T[n_x, :n_x]),
                np.ascontiguousarray(T[rest:, rest:]), self.n_delay, self.stride)

    def shifts(self, j: int) -> bool:
        """Whether the delay line takes ``w_1`` and shifts at the step from sample ``j``."""
        return j % self.stride == 0

    def transition_at(self, j: int) -> np.ndarray:
        """``T_j``, the transition from sample ``j`` to ``j + 1``, shape (n, n): between the
        nodes the delay line holds (identity)."""
        if self.shifts(j):
            return self.transition
        n_x, n_delay = self.n_x, self.n_delay
        T = self.transition.copy()
        line = slice(n_x, n_x + n_delay)
        T[line] = 0.0
        T[line, line] = np.eye(n_delay)
        return T

    def predict(self, matrix: np.ndarray, j: int) -> np.ndarray:
        """``T_j @ matrix`` (rows are states), the delay line applied as a shift or held."""
        n_x, n_delay = self.n_x, self.n_delay
        out = np.empty_like(matrix)
        T = self.transition
        out[:n_x] = T[:n_x, :n_x] @ matrix[:n_x]
        if self.shifts(j):
            out[n_x] = T[n_x, :n_x] @ matrix[:n_x]
            out[n_x + 1 : n_x + n_delay] = matrix[n_x : n_x + n_delay - 1]
        else:
            out[n_x : n_x + n_delay] = matrix[n_x : n_x + n_delay]
        rest = slice(n_x + n_delay, None)
        out[rest] = T[rest, rest] @ matrix[rest]
        return out

    def predict_transposed(self, vector: np.ndarray, j: int) -> np.ndarray:
        """``T_jᵀ @ vector`` (rows are states)."""
        n_x, n_delay = self.n_x, self.n_delay
        T = self.transition
        out = np.empty_like(vector)
        if self.shifts(j):
            out[:n_x] = T[:n_x, :n_x].T @ vector[:n_x] + np.multiply.outer(
                T[n_x, :n_x], vector[n_x])
            out[n_x : n_x + n_delay - 1] = vector[n_x + 1 : n_x + n_delay]
            out[n_x + n_delay - 1] = 0.0
        else:
            out[:n_x] = T[:n_x, :n_x].T @ vector[:n_x]
            out[n_x : n_x + n_delay] = vector[n_x : n_x + n_delay]
        rest = slice(n_x + n_delay, None)
        out[rest] = T[rest, rest].T @ vector[rest]
        return out


def _matern_pair(std: float, corner: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation over ``h`` [s] of a Matérn-3/2 process of standard deviation
    ``std`` [m] and corner ``corner`` [Hz]: ``(T, Q)`` of the state ``{Δ [m], Δ̇ [m/s]}``
    (``Δ̈ = −ω² Δ − 2ω Δ̇ + √(4 ω³ std²) ξ``, ``ω = 2π corner``)."""
    omega = 2.0 * math.pi * corner
    generator = np.array([[0.0, 1.0], [-omega**2, -2.0 * omega]])
    spread = np.array([[0.0, 0.0], [0.0, 4.0 * omega**3 * std**2]])
    return _lti.white_noise_response(generator, spread, h)


def _rigid_start(U: np.ndarray, w_rows: np.ndarray, n_dof: int, behind: np.ndarray,
                 speed: float) -> np.ndarray:
    """Start covariance of the rigid-body coefficients ``u`` (``x = U u``; positions, then
    velocities): :data:`START_POSITION_STD` and :data:`START_VELOCITY_STD` on every
    combination but those that put all wheels on one straight road, ``w_a = a + g (x_a)``
    (a common height ``a`` and grade ``g``: a vehicle rising at ``g v`` with the pitch of the
    grade), which the relations do not see (they hold on any straight road); these are the
    reference of ``w_v`` and start at zero, as the rigid modes of the independent prior do.
    Variance on them would stay on every delay-line entry, and the relations' differences
    would cancel it only to rounding.

    ``behind`` (n_axles,) [m]: each axle's distance behind the leading one.
    """
    k = U.shape[1] // 2
    at_wheels = w_rows[:, :n_dof]  # Lᵀ on y (positions) and, on ẏ, on the velocities
    W_p = at_wheels @ U[:n_dof, :k]
    W_v = at_wheels @ U[n_dof : 2 * n_dof, k:]
    n_axles = w_rows.shape[0]
    ones = np.ones((n_axles, 1))
    # (c_p, c_v, a, g): W_p c_p = a − g behind, W_v c_v = g v at every wheel
    system = np.block([[W_p, np.zeros((n_axles, k)), -ones, behind[:, None]],
                       [np.zeros((n_axles, k)), W_v, np.zeros((n_axles, 1)), -speed * ones]])
    unseen = scipy.linalg.orth(scipy.linalg.null_space(system)[: 2 * k])
    keep = np.eye(2 * k) - unseen @ unseen.T
    scale = np.diag(np.concatenate([np.full(k, START_POSITION_STD),
                                    np.full(k, START_VELOCITY_STD)]))
    return keep @ scale @ scale @ keep


def _per_sample_delays(positions: np.ndarray, leading: int, h: float) -> np.ndarray:
    """Each axle's delay behind the leading one at every sample [samples]: ``j − t'/h`` with
    ``t'`` the time at which the leading axle was where the axle is at sample ``j`` (its
    travel interpolated linearly between samples); NaN while the axle is behind the leading
    axle's first position."""
    lead = positions[:, leading]
    direction = 1.0 if lead[-1] >= lead[0] else -1.0
    travel = direction * (positions - lead[0])
    if np.any(np.diff(travel[:, leading]) <= 0.0):
        raise ParameterError(
            "the shared-road prior needs axle positions that advance at every sample (a vehicle "
            "that moves on, never stopping or reversing); use method='matern'")
    index = np.arange(positions.shape[0], dtype=float)
    delays = np.zeros(positions.shape)
    for k in range(positions.shape[1]):
        if k != leading:
            delays[:, k] = index - np.interp(travel[:, k], travel[:, leading], index,
                                             left=np.nan, right=np.nan)
    return delays


@dataclass(frozen=True)
class _RelationTable:
    """Where each relation reads the delay line, per row of the table (a sample, or a phase
    of the samples): ``first`` (n_c, n_relations), the 0-based line index of its first tap,
    ``weights`` (n_c, n_relations, n_taps) its taps' interpolation weights, ``starts``
    (n_relations,) the first sample each is made at, ``n_delay`` the line's length."""

    first: np.ndarray
    weights: np.ndarray
    starts: np.ndarray
    n_delay: int


def _taps(alpha: np.ndarray, n_taps: int) -> tuple[int, np.ndarray]:
    """The interpolation at ``α`` (node spacings behind node ``a``, towards node ``a + 1``):
    the first tap's offset from ``a`` and the weights, shape (*alpha.shape, n_taps). Two taps:
    linear, ``(1 − α, α)`` on nodes ``a, a + 1``; four: cubic Lagrange on ``a − 1 … a + 2``
    (exact for a cubic: a wave of ``n_w`` node spacings keeps its amplitude to ``O(n_w⁻⁴)``,
    where the linear one loses ``O(n_w⁻²)``)."""
    if n_taps == 2:
        return 0, np.stack([1.0 - alpha, alpha], axis=-1)
    return -1, np.stack([-alpha * (alpha - 1.0) * (alpha - 2.0) / 6.0,
                         (alpha + 1.0) * (alpha - 1.0) * (alpha - 2.0) / 2.0,
                         -(alpha + 1.0) * alpha * (alpha - 2.0) / 2.0,
                         (alpha + 1.0) * alpha * (alpha - 1.0) / 6.0], axis=-1)


def _n_taps(stride: int) -> int:
    """The taps of the relations' interpolation: linear for a node a sample (22 mm at 22 m/s
    and 1 kHz), cubic for nodes a stride apart (:data:`NODE_SPACING`)."""
    return 2 if stride == 1 else 4


def _relation_table(delays: np.ndarray, following: list[int], stride: int) -> _RelationTable:
    """The relations' reading of the delay line.

    The line's nodes hold ``w_1`` at the samples ``0, s, 2s, …`` (``s = stride``): at sample
    ``j ≥ 1`` its newest node is of sample ``p_j = s ⌊(j − 1) / s⌋`` and node ``i`` (0-based)
    of ``p_j − i s``. Axle ``k`` at sample ``j`` runs on the road of the leading wheel's time
    ``j − δ`` (``δ = τ_k / h``), which lies ``u = (p_j − j + δ) / s`` node spacings behind the
    newest node: between nodes ``a = ⌊u⌋`` and ``a + 1``, at ``α = u − a`` from the newer (for
    ``s = 1``: ``ζ_D`` and ``ζ_{D+1}``, ``D = ⌊δ⌋``, ``α = δ − D``), interpolated on the taps
    of :func:`_taps`. The relation is made once its oldest tap is of the record,
    ``p_j − (oldest) s ≥ 0``, and stays made (the road time ``j − δ`` grows). One table row at
    a constant speed with ``s = 1``; ``s`` rows, the phases ``j mod s``, at a constant speed;
    one per sample at a varying one.
    """
    n_taps = _n_taps(stride)
    varying = delays.shape[0] > 1
    n_rows = delays.shape[0] if varying else stride
    j = np.arange(n_rows)[:, None]
    delay = delays[:, following] if varying else np.repeat(delays[:, following], n_rows, 0)
    lag = (j - 1) % stride + 1  # j − p_j
    finite = np.isfinite(delay)
    u = np.where(finite, (delay - lag) / stride, 0.0)
    whole = np.floor(u)
    offset, weights = _taps(u - whole, n_taps)
    oldest = whole + offset + n_taps - 1
    if varying:
        older = finite & (j - lag - oldest * stride >= 0.0)
        starts = np.array([int(np.flatnonzero(older[:, r])[0]) if np.any(older[:, r])
                           else n_rows for r in range(len(following))], dtype=np.int64)
        made = finite & (j >= starts[None, :])
    else:
        starts = np.empty(len(following), dtype=np.int64)
        for r in range(len(following)):
            first = 1
            while True:  # the first sample whose oldest tap is of the record
                c = first % n_rows
                if first - lag[c, 0] - oldest[c, r] * stride >= 0.0:
                    break
                first += 1
            starts[r] = first
        made = np.ones_like(finite)
    n_delay = int(max(2.0, float(np.where(made, oldest + 1.0, 1.0).max()))) if made.size else 2
    first_tap = np.where(made, whole + offset, 0.0).astype(np.int64)
    if np.any(first_tap < 0):
        raise ParameterError(f"the shared road's interpolation needs every delay at least "
                             f"{2 * stride} samples (twice its stride {stride}), got "
                             f"{float(np.nanmin(delay))}")
    weights = np.where(made[..., None], weights, 0.0)
    return _RelationTable(first=first_tap, weights=weights, starts=starts, n_delay=n_delay)


#: Largest road distance between the delay line's nodes [m] (:func:`shared_road_model`).
#: Measured on 33 crossings of the uncertainty study (``studies/road_nodes.py``, session 14),
#: with the cubic interpolation: at 0.1 m (4 samples at 22 m/s) force RMSE 3.712 % against
#: 3.710 % with a node a sample, IRI error −0.25 % (−0.24 %), 90 % IRI intervals holding the
#: truth in 94 % (94 %), force bands 97.0 % (96.7 %), profile bands 91.2 % (93.2 %); at 0.05,
#: 0.07 and 0.15 m the force RMSE within 0.01 points and the IRI error within 0.04. With a
#: linear interpolation at 0.1 m: 3.717 %, −0.34 % and 88 % (it smooths the road the rear
#: wheel is tied to: half-metre waves by about 15 % midway between nodes).
NODE_SPACING = 0.1
#: The default node spacing is also at most this share of the shortest distance between the
#: leading axle and a following one: a delay line at least 40 nodes long. The half-car (4.75 m)
#: keeps 0.1 m; the laboratory vehicles (0.4 m, on a road scaled by 0.4 / 4.75) get 10 mm
#: (a node a sample above 0.5 m/s at 100 Hz, 2 samples apart at 0.46 m/s), where 0.1 m, a
#: quarter of their axle spacing, left their force RMSE 0.1–0.9 points higher per cell of the
#: laboratory study, 3.06 % against 2.66 % over its 60 runs, the profile the same (``python
#: studies/lab_uncertainty.py [--node-spacing 0.1]``, session 16).
NODE_SPACING_SHARE = 1.0 / 40.0


def _interpolation_std(stride: int, h: float, force_std: float, omega: float,
                       contact_stiffness: float) -> float:
    """Standard deviation [m] of the relations' ``ε`` with nodes ``stride`` samples apart.

    A node a sample: :data:`INTERPOLATION_STD`. Nodes ``Δ = stride h`` [s] apart: with it,
    the model's own error of the (cubic, :func:`_taps`) interpolation of the leading wheel's
    road between nodes, from its tyre force ``−F / k_t`` (the rougher part of
    ``w = Lᵀ y − F / k_t``), a Matérn-3/2 process of standard deviation ``force_std`` [N] and
    ``ω = 2π f_c`` [rad/s], ``k(t) = σ_F² (1 + ω|t|) e^{−ω|t|}``: at ``α`` node spacings
    behind a node, with taps ``w_i`` on the nodes ``p_i`` spacings behind it,

        Var e_α = k(0) − 2 Σ_i w_i k((α − p_i) Δ) + Σ_ik w_i w_k k((p_i − p_k) Δ),

    averaged over the midpoints of 16 equal parts of ``α ∈ [0, 1)`` (the phases of a record),
    over ``k_t²``. It grows with ``Δ`` and with the force prior's scale (a rougher road, a
    smaller λ).
    """
    if stride == 1:
        return INTERPOLATION_STD
    delta = stride * h
    alpha = (np.arange(16) + 0.5) / 16.0
    offset, weights = _taps(alpha, _n_taps(stride))
    nodes = offset + np.arange(weights.shape[1])

    def k(t: np.ndarray) -> np.ndarray:
        t = np.abs(t)
        return force_std**2 * (1.0 + omega * t) * np.exp(-omega * t)

    cross = k((alpha[:, None] - nodes[None, :]) * delta)  # (n_alpha, n_taps)
    among = k((nodes[:, None] - nodes[None, :]) * delta)  # (n_taps, n_taps)
    variance = (force_std**2 - 2.0 * np.sum(weights * cross, axis=1)
                + np.einsum("ai,ik,ak->a", weights, among, weights))
    return math.sqrt(INTERPOLATION_STD**2 + float(np.mean(variance)) / contact_stiffness**2)


#: Largest difference [samples] between the delays of an axle's positions and those of the
#: constant speed for which the record counts as at a constant speed (positions made from one
#: speed differ from it by rounding, 1e-10 of a sample).
CONSTANT_DELAY_TOLERANCE = 1e-6


def with_deflection_states(base: latent.LatentForceModel,
                           vehicle: Vehicle) -> latent.LatentForceModel:
    """``base`` with the deflection ``e_k`` of each damped contact element as a state.

    A damped contact element (the laboratory vehicles' suspensions, Eq. 3
    ``k_c e + c_c ė = F``) makes ``w_v = Lᵀy − e`` a filtered force, no combination of the
    latent-force model's states ``{y, ẏ, g, s}`` (its ``displacement_rows`` are None). The
    state ``{y, ẏ, g, s, e}`` steps ``e`` by the map that gives the identified profile its
    deflection (:func:`vbi.identification.contact.contact_deflection`: the force linear between
    samples), ``e_{j+1} = a e_j + (1 − a − b) F_j / k_c + b F_{j+1} / k_c``
    (:func:`vbi.identification.contact.deflection_step`), ``F_{j+1} = f (Φ x_j + η_j)``: no
    noise of its own. ``e`` enters the observable part (no sensor sees it, and it is
    stable; :func:`shared_road_model` starts it quasi-static, :func:`_deflected_start`); the
    rigid-body basis is unchanged (``f U = 0``). Without damped contact elements, or with
    their deflections already states, ``base`` itself is returned.

    Parameters
    ----------
    base : LatentForceModel
        A latent-force model of ``vehicle``.
    vehicle : Vehicle
        Its contact elements: ``L``, ``k_c`` [N/m], ``c_c`` [N s/m].

    Raises
    ------
    ParameterError
        If ``base`` is not a model of ``vehicle`` (its DOFs or axles differ).
    """
    if (base.n_dof, base.force_rows.shape[0]) != (vehicle.n_dof, vehicle.n_axles):
        raise ParameterError(
            f"the model ({base.n_dof} DOFs, {base.force_rows.shape[0]} axles) is not of vehicle "
            f"{vehicle.name!r} ({vehicle.n_dof} DOFs, {vehicle.n_axles} axles)")
    stiffness, damping = vehicle.contact_stiffness, vehicle.contact_damping
    damped = np.flatnonzero(damping != 0.0)
    if not damped.size or base.deflection_axles:  # nothing to add, or added already
        return base
    h, n_x, n_e = base.time_step, base.n_state, damped.size
    k = stiffness[damped]
    a, b = deflection_step(k, damping[damped], h)
    f = base.force_rows[damped]
    size = n_x + n_e
    transition = np.zeros((size, size))
    transition[:n_x, :n_x] = base.transition
    transition[n_x:, :n_x] = ((1.0 - a - b) / k)[:, None] * f + (b / k)[:, None] * (
        f @ base.transition)
    transition[n_x:, n_x:] = np.diag(a)
    noise_map = np.vstack([np.eye(n_x), (b / k)[:, None] * f])  # η_j -> (η_j, b f η_j / k)
    process = noise_map @ base.process @ noise_map.T

    def padded(rows: np.ndarray) -> np.ndarray:
        return np.hstack([rows, np.zeros((rows.shape[0], n_e))])

    displacement_rows = padded(base.force_rows / -stiffness[:, None])  # −F / k_c ...
    displacement_rows[:, : base.n_dof] = vehicle.contact_matrix.T  # ... + Lᵀ y
    for i, axle in enumerate(damped):  # ... or − e for a damped element
        displacement_rows[axle, base.n_dof : n_x] = 0.0
        displacement_rows[axle, n_x + i] = -1.0
    observable = np.zeros((size, base.observable_basis.shape[1] + n_e))
    observable[:n_x, : base.observable_basis.shape[1]] = base.observable_basis
    observable[n_x:, base.observable_basis.shape[1]:] = np.eye(n_e)
    return dataclasses.replace(
        base, transition=transition, process=process, observation=padded(base.observation),
        force_rows=padded(base.force_rows), displacement_rows=displacement_rows,
        observable_basis=observable,
        rigid_basis=np.vstack([base.rigid_basis, np.zeros((n_e, base.rigid_basis.shape[1]))]),
        deflection_axles=tuple(int(axle) for axle in damped))


def _deflected_start(base: latent.LatentForceModel, lam: float, noise_variance: float,
                     rigid: np.ndarray) -> np.ndarray:
    """Start covariance of ``{y, ẏ, g, s, e}`` (a model of :func:`with_deflection_states`):
    ``{y, ẏ, g, s}`` as without the deflections (``σ² P_∞`` of that model's stationary filter,
    the rigid part's covariance ``rigid``), and ``e_1 = F_1 / k_c``, the quasi-static start of
    :func:`vbi.identification.contact.contact_deflection`. The Riccati equation is solved
    without the deflections, which no sensor sees."""
    axles = list(base.deflection_axles)
    n_b = base.n_state - len(axles)
    n_z = base.observable_basis.shape[1] - len(axles)
    V, U = base.observable_basis[:n_b, :n_z], base.rigid_basis[:n_b]
    plain = dataclasses.replace(
        base, transition=base.transition[:n_b, :n_b], process=base.process[:n_b, :n_b],
        observation=base.observation[:, :n_b], force_rows=base.force_rows[:, :n_b],
        displacement_rows=None, observable_basis=V, rigid_basis=U, deflection_axles=())
    prior = road.stationary_covariance(plain, lam) * noise_variance
    quasi_static = np.vstack([np.eye(n_b), base.force_rows[axles, :n_b]
                              / base.contact_stiffness[axles, None]])
    return quasi_static @ (V @ prior @ V.T + U @ rigid @ U.T) @ quasi_static.T


def shared_road_model(base: latent.LatentForceModel, axle_offsets: np.ndarray, speed: float,
                      lam: float, noise_variance: float,
                      positions: np.ndarray | None = None,
                      node_spacing: float | None = None) -> SharedRoadModel:
    """The model of the module docstring around ``base`` at λ and σ².

    Parameters
    ----------
    base : LatentForceModel
        A Matérn-3/2 model (``low_corner == corner_frequency``) with ``displacement_rows``
        (for damped contact elements: :func:`with_deflection_states`).
    axle_offsets : ndarray, shape (n_axles,) [m]
        Longitudinal position of each axle, positive forward (:attr:`vbi.vehicle.Vehicle.
        axle_offsets`).
    speed : float [m/s]
        The record's speed (:attr:`vbi.Measurement.speed`); with ``positions`` of a speed
        that varies, the first step's speed of the leading axle is taken instead.
    lam : float [(m/s²)² / N²]
    noise_variance : float [(m/s²)²]
    positions : ndarray, shape (n_samples, n_axles) [m], optional
        Road coordinate of each axle at each sample (:attr:`vbi.Measurement.axle_positions`):
        at a speed that varies, the delays follow the motion, sample by sample (then no
        filter holds its gain); positions of the constant ``speed`` give the constant delays.
    node_spacing : float, optional [m]
        Largest road distance between the delay line's nodes (default :data:`NODE_SPACING`,
        and at most :data:`NODE_SPACING_SHARE` of the shortest axle distance): the stride is
        the most whole samples the fastest step of the leading axle covers within it (at
        least 1, at most half the shortest delay: the cubic interpolation reads a node either
        side), 0 for a node at every sample.
    """
    if base.displacement_rows is None:
        raise ParameterError("the shared-road prior needs w_v = Lᵀy − e as a combination of "
                             "the states: for damped contact elements, the model with their "
                             "deflections as states (with_deflection_states)")
    offsets = np.asarray(axle_offsets, dtype=float)
    if offsets.size < 2:
        raise ParameterError(f"the shared-road prior needs at least two axles, got "
                             f"{offsets.size}")
    if not (math.isfinite(speed) and speed > 0.0):
        raise ParameterError(f"speed must be a positive number [m/s], got {speed!r}")
    h = base.time_step
    leading = int(np.argmax(offsets))
    delays = ((offsets[leading] - offsets) / (speed * h))[None, :]
    following = [k for k in range(offsets.size) if k != leading]
    if positions is not None:
        positions = np.asarray(positions, dtype=float)
        if (positions.ndim != 2 or positions.shape[1] != offsets.size
                or not np.all(np.isfinite(positions))):
            raise ParameterError(f"positions must be a finite (n_samples, {offsets.size}) "
                                 f"array [m], got shape {positions.shape}")
        varying = _per_sample_delays(positions, leading, h)
        if np.nanmax(np.abs(varying - delays)) > CONSTANT_DELAY_TOLERANCE:
            delays = varying
            if positions.shape[0] > 1:  # the straight-road motions of the start: its speed
                speed = abs(positions[1, leading] - positions[0, leading]) / h
    fastest = speed
    if delays.shape[0] > 1:
        fastest = float(np.max(np.abs(np.diff(positions[:, leading])))) / h
    shortest = float(np.nanmin(delays[:, following]))
    if shortest < 1.0:
        raise ParameterError(
            f"the shared-road prior needs every axle at least one sample behind the leading "
            f"one; axle offsets {offsets.tolist()} m at {speed} m/s and {1.0 / h:g} Hz")
    if node_spacing is None:
        spacing = min(NODE_SPACING, NODE_SPACING_SHARE * float(np.min(
            np.abs(offsets[leading] - offsets[following]))))
    else:
        spacing = _checks.non_negative("node_spacing", node_spacing)
    stride = int(max(1, min(math.floor(spacing / (fastest * h)), math.floor(shortest / 2.0))))
    table = _relation_table(delays, following, stride)
    n_x = base.n_state
    n_sensors = base.observation.shape[0]
    n_delay = table.n_delay
    n = n_x + n_delay + 2 * len(following)
    scale = float(base.process_scale(lam)) * noise_variance  # q [N²/s³]
    omega = 2.0 * math.pi * base.corner_frequency
    T = np.zeros((n, n))
    Q = np.zeros((n, n))
    start = np.zeros((n, n))
    T[:n_x, :n_x] = base.transition
    Q[:n_x, :n_x] = base.process * scale
    w_rows = base.displacement_rows
    T[n_x, :n_x] = w_rows[leading]  # ζ_1(j + 1) = w_1(j)
    g = 2 * base.n_dof + leading
    if w_rows[leading, g] != 0.0:  # F = −g, w ∋ −F / k_t: k_t from the model's rows
        contact_stiffness = float(-base.force_rows[leading, g] / w_rows[leading, g])
    else:  # a damped contact element, w ∋ −e (with_deflection_states)
        contact_stiffness = float(base.contact_stiffness[leading])
    eps = _interpolation_std(stride, h, math.sqrt(scale / (4.0 * omega**3)), omega,
                             contact_stiffness)
    T[n_x + 1 : n_x + n_delay, n_x : n_x + n_delay - 1] = np.eye(n_delay - 1)
    # start: the observable part of x as the independent prior starts it (σ² P_∞ of its
    # stationary filter), the rigid modes unknown but for the straight-road motions
    V, U = base.observable_basis, base.rigid_basis
    rigid = _rigid_start(U, w_rows, base.n_dof, offsets[leading] - offsets, speed)
    if base.deflection_axles:
        start[:n_x, :n_x] = _deflected_start(base, lam, noise_variance, rigid)
    else:
        prior = road.stationary_covariance(base, lam) * noise_variance
        start[:n_x, :n_x] = V @ prior @ V.T + U @ rigid @ U.T
    C = np.zeros((n_sensors + len(following), n))
    C[:n_sensors, :n_x] = base.observation
    pair_T, pair_Q = _matern_pair(DISCREPANCY_STD, DISCREPANCY_CORNER, h)
    pair_start = scipy.linalg.solve_discrete_lyapunov(pair_T, pair_Q)
    for i, axle in enumerate(following):
        pair = slice(n_x + n_delay + 2 * i, n_x + n_delay + 2 * i + 2)
        T[pair, pair], Q[pair, pair], start[pair, pair] = pair_T, pair_Q, pair_start
        row = C[n_sensors + i]  # the delay-line entries: SharedRoadModel.observation_at
        row[:n_x] = w_rows[axle]
        row[pair.start] = -1.0
    noise = np.concatenate([np.full(n_sensors, float(noise_variance)),
                            np.full(len(following), eps**2)])
    return SharedRoadModel(base=base, transition=T, process=Q, observation=C, noise=noise,
                           start=start, delays=delays, leading=leading, stride=stride)


#: The filter's gain counts as converged, and is held from then on, once its largest change in
#: a step is below this share of its largest entry for :data:`STEADY_STEPS` steps in a row
#: (the same test holds ``N_j`` of the backward pass); the recursion's own rounding keeps
#: the change at 1e-9 to 1e-8 (measured on the half-car's crossings, session 12).
STEADY_TOLERANCE = 1e-8
STEADY_STEPS = 20
#: The relations' filter counts as steady once the mean of ``log det F_j`` over a window of
#: :data:`LOG_DET_WINDOW` steps moves by less than this from the previous window's; what the
#: rest of its drift adds to ``log p(0)`` then is about 0.1 (half-car, 22 m/s, session 12).
STEADY_LOG_DET = 1e-5
LOG_DET_WINDOW = 100
#: Steps between the symmetrisations of the filter's covariance (against rounding drift).
SYMMETRISE_EVERY = 50


@dataclass(frozen=True)
class _Filtered:
    """A time-varying filter run, held periodic from step ``steady`` on.

    ``gains[j]`` (``K_j = T_j P_j C_jᵀ F_j⁻¹``), ``filtered[j]`` (``P_j C_jᵀ F_j⁻¹``),
    ``innovation_inverse[j]`` and ``maps[j]`` (``P_j Aᵀ`` of the rows ``A`` asked for) for
    ``j ≤ steady``; a later sample takes those of the step ``period`` (or a multiple) before
    it among the last ``period`` (:meth:`at`; ``period`` 1: the values at ``steady``, a
    stationary filter). ``log_det[j]`` likewise.
    """

    gains: np.ndarray
    filtered: np.ndarray
    innovation_inverse: np.ndarray
    maps: np.ndarray
    log_det: np.ndarray
    steady: int
    count: int  # observations made (rows times the samples at which they are observed)
    period: int = 1

    def at(self, j: int) -> int:
        """The index of sample ``j``'s gains."""
        return j if j <= self.steady else self.steady - (self.steady - j) % self.period

    def indices(self, n_samples: int) -> np.ndarray:
        """:meth:`at` of every sample, shape (n_samples,)."""
        j = np.arange(n_samples)
        return np.where(j <= self.steady, j, self.steady - (self.steady - j) % self.period)


def _lost_definiteness(j: int) -> SolverError:
    return SolverError(
        f"the shared-road filter lost the positive definiteness of its innovation covariance at "
        f"sample {j} (its covariance recursion is not accurate for this record and these "
        f"hyperparameters); use method='matern'")


@dataclass(frozen=True)
class _Rows:
    """Rows ``which`` of a model's observation (all, or the relations alone): their matrix at
    each sample, noise and starts, and the form the compiled kernels take them in."""

    model: SharedRoadModel
    which: np.ndarray

    @cached_property
    def _periodic(self) -> list[tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]] | None:
        """At a constant speed the rows of each phase ``j mod n_c`` of the relation table and
        their support, built once (None at a varying speed)."""
        if self.model.varying:
            return None
        n_c = self.model.relation_columns[0].shape[0]
        phases = [self.model.observation_at(c)[self.which] for c in range(n_c)]
        return [(rows, _support_of(rows)) for rows in phases]

    def at(self, j: int) -> np.ndarray:
        """``C_j`` of these rows, shape (m, n)."""
        kept = self._periodic
        if kept is None:
            return self.model.observation_at(j)[self.which]
        return kept[j % len(kept)][0]

    def support_at(self, j: int) -> tuple[np.ndarray, np.ndarray]:
        """The columns of ``C_j`` with a nonzero entry and ``C_j`` on them (built once per
        phase at a constant speed)."""
        kept = self._periodic
        if kept is None:
            return _support_of(self.at(j))
        return kept[j % len(kept)][1]

    @cached_property
    def noise(self) -> np.ndarray:
        return np.diag(self.model.noise[self.which])

    @cached_property
    def starts(self) -> np.ndarray:
        return self.model.starts[self.which]

    @cached_property
    def kernel_arguments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``C`` without the relations' delay-line entries, the rows of the relations among
        these, and their first taps' columns and weights at each row of the relation table
        (:attr:`SharedRoadModel.relation_columns`)."""
        n_sensors = self.model.base.observation.shape[0]
        local = np.flatnonzero(self.which >= n_sensors)
        relation = self.which[local] - n_sensors
        columns, weights = self.model.relation_columns
        return (np.ascontiguousarray(self.model.observation[self.which]), local.astype(np.int64),
                np.ascontiguousarray(columns[:, relation]),
                np.ascontiguousarray(weights[:, relation]))


def _support_of(C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    support = np.flatnonzero(np.any(C != 0.0, axis=0))
    return support, C[:, support]


def _run_filter(model: SharedRoadModel, C: _Rows, n_samples: int, rows: np.ndarray, *,
                log_det_only: bool = False) -> _Filtered:
    """The covariance recursion of the filter for observation rows ``C``, from
    ``P_1 = model.start``, until its gain is steady (:data:`STEADY_TOLERANCE`, against the
    gain of :attr:`SharedRoadModel.period` steps before) once every row is observed (row ``i``
    from sample ``starts[i]`` on: before it, its entries of ``F_j⁻¹`` and of the gains are 0,
    as for a missing observation) and only at a constant speed (the model periodic); ``rows``
    (k, n): the maps ``P_j rowsᵀ`` kept for variances. ``log_det_only``: only
    ``log det F_j`` is wanted (the relations' filter, whose gain converges slowly while
    ``log det F_j`` settles): steady once its mean over :data:`LOG_DET_WINDOW` steps (rounded
    up to whole periods) moves by less than :data:`STEADY_LOG_DET` from the previous
    window's. Compiled when
    :func:`vbi.identification._kernels.enabled`
    (:func:`vbi.identification._shared_road_kernels.covariance_filter`)."""
    starts = C.starts
    count = int(np.maximum(n_samples - starts, 0).sum())  # observations made
    period = model.period
    window = period * -(-LOG_DET_WINDOW // period) if period else LOG_DET_WINDOW
    if _kernels.enabled():
        *arrays, failed = _shared_road_kernels.kernel("covariance_filter")(
            *model.blocks, *C.kernel_arguments, C.noise, starts, model.process, model.start,
            np.ascontiguousarray(rows), n_samples, log_det_only, period, STEADY_TOLERANCE,
            STEADY_STEPS, STEADY_LOG_DET, window, SYMMETRISE_EVERY)
        if failed >= 0:
            raise _lost_definiteness(failed)
        return _Filtered(*arrays, arrays[-1].size - 1, count, max(period, 1))
    return _run_filters([model], [C], n_samples, rows, log_det_only=log_det_only)[0]


def _same_rows(first: _Rows, other: _Rows) -> bool:
    """Whether two models' rows are the same at every sample (a constant speed's phases)."""
    return (first._periodic is not None and other._periodic is not None
            and np.array_equal(first.which, other.which)
            and np.array_equal(first.starts, other.starts)
            and len(first._periodic) == len(other._periodic)
            and all(np.array_equal(a[0], b[0])
                    for a, b in zip(first._periodic, other._periodic, strict=True)))


def _batchable(models: list[SharedRoadModel]) -> bool:
    """Whether the numpy filters of ``models`` can run as batches (:func:`_batched_evaluations`,
    :func:`_run_filters`): one structure (sizes, delay line and its schedule, period), the same
    observation rows at every sample (a constant speed), for the record's filter and for the
    relations', and the same force rows (the rule's models at its λ)."""
    first = models[0]
    return all(model.transition.shape == first.transition.shape
               and (model.n_x, model.n_delay, model.stride, model.period)
               == (first.n_x, first.n_delay, first.stride, first.period)
               and _same_rows(first._all, model._all)
               and _same_rows(first._relations, model._relations)
               and np.array_equal(_force_rows(model), _force_rows(first))
               for model in models)


def _predict_batch(first: SharedRoadModel, T: np.ndarray, matrix: np.ndarray,
                   j: int) -> np.ndarray:
    """``T[b]_j @ matrix[b]`` for each model ``b`` of a batch of ``first``'s structure
    (:func:`_batchable`) and transitions ``T`` (n_batch, n, n) (:meth:`SharedRoadModel.
    predict`; ``matrix`` (n_batch, n, k))."""
    n_x, n_delay = first.n_x, first.n_delay
    out = np.empty_like(matrix)
    out[:, :n_x] = T[:, :n_x, :n_x] @ matrix[:, :n_x]
    if first.shifts(j):
        out[:, n_x : n_x + 1] = T[:, n_x : n_x + 1, :n_x] @ matrix[:, :n_x]
        out[:, n_x + 1 : n_x + n_delay] = matrix[:, n_x : n_x + n_delay - 1]
    else:
        out[:, n_x : n_x + n_delay] = matrix[:, n_x : n_x + n_delay]
    rest = slice(n_x + n_delay, None)
    out[:, rest] = T[:, rest, rest] @ matrix[:, rest]
    return out


def _run_filters(models: list[SharedRoadModel], Cs: list[_Rows], n_samples: int,
                 rows: np.ndarray, *, log_det_only: bool = False) -> list[_Filtered]:
    """:func:`_run_filter` on the numpy path for a batch of models of one structure
    (one structure: :func:`_batchable`; or one model at any speed), each filter stopping where
    it would alone.

    The batch shares the steps' Python overhead, most of the numpy path's time; a filter
    that is steady holds its covariance, unrecorded, until the batch ends."""
    first, C = models[0], Cs[0]
    n_batch = len(models)
    starts = C.starts
    count = int(np.maximum(n_samples - starts, 0).sum())  # observations made
    period = first.period
    window = period * -(-LOG_DET_WINDOW // period) if period else LOG_DET_WINDOW
    R = np.stack([each.noise for each in Cs])
    T = np.stack([model.transition for model in models])
    driven = np.flatnonzero(np.any(np.stack([model.process for model in models]) != 0.0,
                                   axis=(0, 1)))
    driven_block = np.ix_(driven, driven)
    Q_driven = np.stack([model.process[driven_block] for model in models])
    history: dict[str, list[np.ndarray]] = {"gains": [], "filtered": [], "inverse": [],
                                            "maps": [], "log_det": []}  # per step, batched
    P = np.stack([model.start for model in models])
    quiet = np.zeros(n_batch, dtype=int)
    last = np.zeros(n_batch, dtype=int)  # each filter's last step
    done = np.zeros(n_batch, dtype=bool)
    m = starts.size
    for j in range(n_samples):
        support, C_s = C.support_at(j)
        active = np.flatnonzero(starts <= j)
        every = active.size == m  # every row observed (after the relations' starts)
        value = np.zeros(n_batch)
        if every:  # the same as below without the scatter into the full rows
            PC = P[:, :, support] @ C_s.T
            F = C_s @ PC[:, support] + R
        else:
            PC = np.zeros((n_batch, P.shape[1], m))
            F_inv = np.zeros((n_batch, m, m))
        if active.size:
            if not every:
                C_a = C_s[active]
                PC[:, :, active] = P[:, :, support] @ C_a.T
                F = C_a @ PC[:, support][:, :, active] + R[:, active][:, :, active]
            try:  # positive definite, or the recursion lost precision
                root_inverse = np.linalg.inv(np.linalg.cholesky(
                    0.5 * (F + np.swapaxes(F, 1, 2))))
            except np.linalg.LinAlgError:
                raise _lost_definiteness(j) from None
            inverse = np.swapaxes(root_inverse, 1, 2) @ root_inverse
            if every:
                F_inv = inverse
            else:
                F_inv[:, active[:, None], active[None, :]] = inverse
            value = -2.0 * np.sum(np.log(np.diagonal(root_inverse, axis1=1, axis2=2)),
                                  axis=1)  # log det F
            if not np.all(np.isfinite(value[~done])):
                raise _lost_definiteness(j)
        gain_filtered = PC @ F_inv
        history["log_det"].append(value)
        if log_det_only:
            w = window
            steady = np.zeros(n_batch, dtype=bool)
            if period > 0 and active.size == m and j + 1 >= 2 * w and (j + 1) % w == 0:
                recent = np.array(history["log_det"][-2 * w:])
                steady = (np.abs(recent[w:].mean(axis=0) - recent[:w].mean(axis=0))
                          <= STEADY_LOG_DET)
        else:
            K = _predict_batch(first, T, gain_filtered, j)
            if period and len(history["gains"]) >= period and active.size == m:
                change = np.max(np.abs(K - history["gains"][-period]), axis=(1, 2))
                quiet = np.where(change <= STEADY_TOLERANCE * np.max(np.abs(K), axis=(1, 2)),
                                 quiet + 1, 0)
            steady = quiet >= STEADY_STEPS
            history["gains"].append(K)
            history["filtered"].append(gain_filtered)
            history["inverse"].append(F_inv)
            history["maps"].append(P @ rows.T)
        ending = ~done & (steady | (j == n_samples - 1))
        last[ending] = j
        done |= ending
        if done.all():
            break
        updated = P - gain_filtered @ np.swapaxes(PC, 1, 2)
        updated = _predict_batch(first, T, np.swapaxes(_predict_batch(first, T, updated, j),
                                                       1, 2), j)
        updated[:, driven[:, None], driven[None, :]] += Q_driven
        if j % SYMMETRISE_EVERY == 0:
            updated = 0.5 * (updated + np.swapaxes(updated, 1, 2))
        if done.any():  # a steady filter's P is held
            updated[done] = P[done]
        P = updated
    stacked = {name: np.array(values) for name, values in history.items() if values}
    runs = []
    for b in range(n_batch):
        steps = slice(0, last[b] + 1)
        log_det = stacked["log_det"][steps, b].copy()
        if log_det_only:
            runs.append(_Filtered(np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0), log_det,
                                  log_det.size - 1, count, max(period, 1)))
        else:
            runs.append(_Filtered(*(stacked[name][steps, b].copy()
                                    for name in ("gains", "filtered", "inverse", "maps")),
                                  log_det, int(last[b]), count, max(period, 1)))
    return runs


def _innovations(model: SharedRoadModel, run: _Filtered, C: _Rows,
                 observed: np.ndarray) -> np.ndarray:
    """Innovations ``v_j = o_j − C_j a_j`` of ``observed`` (n_samples, m[, k]), from
    ``a_1 = 0`` (compiled: :func:`vbi.identification._shared_road_kernels.innovations`)."""
    if _kernels.enabled():
        batch = observed if observed.ndim == 3 else observed[:, :, None]
        out = _shared_road_kernels.kernel("innovations")(
            *model.blocks, *C.kernel_arguments, run.filtered, run.steady, run.period,
            np.ascontiguousarray(batch, dtype=float))
        return out if observed.ndim == 3 else out[:, :, 0]
    a = np.zeros((model.process.shape[0], *observed.shape[2:]))
    innovations = np.empty_like(observed)
    for j in range(observed.shape[0]):
        v = observed[j] - C.at(j) @ a
        innovations[j] = v
        a = model.predict(a + run.filtered[run.at(j)] @ v, j)
    return innovations


def _smoothed_states(model: SharedRoadModel, run: _Filtered, C: _Rows,
                     innovations: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Smoothed means of ``rows @ x`` (``rows`` (k, n_x) on the Matérn model's states), shape
    (N, k[, n_draws]), from the innovations (N, m[, n_draws]) of a filter run from ``a_1 = 0``.

    Backward ``r_{j−1} = C_jᵀ F_j⁻¹ v_j + L_jᵀ r_j`` from ``r_N = 0`` (``L_j = T − K_j C_j``),
    keeping ``r_j`` only on the states that ``Q`` touches; then the fast state smoother
    (D&K 2012, §4.6.2) ``x̂_1 = P_1 r_0``, ``x̂_{j+1} = T x̂_j + Q r_j`` (compiled:
    :func:`vbi.identification._shared_road_kernels.smoothed`).
    """
    if _kernels.enabled():
        n_x = model.n_x
        batch = innovations if innovations.ndim == 3 else innovations[:, :, None]
        out = _shared_road_kernels.kernel("smoothed")(
            *model.blocks, *C.kernel_arguments, run.gains, run.innovation_inverse,
            run.steady, run.period, np.ascontiguousarray(batch), np.ascontiguousarray(
                model.process[:n_x, :n_x]), np.ascontiguousarray(model.start[:n_x, :n_x]),
            np.ascontiguousarray(rows, dtype=float))
        return out if innovations.ndim == 3 else out[:, :, 0]
    n = model.process.shape[0]
    n_samples = innovations.shape[0]
    keep = np.flatnonzero(np.any(model.process != 0.0, axis=0))
    r = np.zeros((n, *innovations.shape[2:]))
    kept = np.empty((n_samples + 1, keep.size, *innovations.shape[2:]))
    kept[n_samples] = 0.0
    for j in range(n_samples - 1, -1, -1):
        i = run.at(j)
        r = model.predict_transposed(r, j) + C.at(j).T @ (
            run.innovation_inverse[i] @ innovations[j] - run.gains[i].T @ r)
        kept[j] = r[keep]
    Q = model.process[:, keep]
    x = model.start @ r
    states = np.empty((n_samples, rows.shape[0], *innovations.shape[2:]))
    for j in range(n_samples):
        states[j] = rows @ x[: model.n_x]
        x = model.predict(x, j) + Q @ kept[j + 1]
    return states


def _geometric_information(L: np.ndarray, H: np.ndarray, count: int) -> np.ndarray:
    """``Σ_{l < count} (Lᵀ)^l H L^l`` by doubling (``S(a + b) = S(a) + (L^a)ᵀ S(b) L^a``):
    ``O(n³ log count)``, the backward information recursion of a held filter over ``count``
    steps at once."""
    total = np.zeros_like(H)
    offset = np.eye(L.shape[0])  # L^a of the steps summed so far
    block, power = H, L  # S(b), L^b for b = 1, 2, 4, ...
    while count:
        if count & 1:
            total = total + offset.T @ block @ offset
            total = 0.5 * (total + total.T)
            offset = offset @ power
        count >>= 1
        if count:
            block = block + power.T @ block @ power
            block = 0.5 * (block + block.T)
            power = power @ power
    return total


def _held_variances(model: SharedRoadModel, run: _Filtered, rows_of_C: _Rows,
                    rows: np.ndarray, n_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """The samples of the held filter, ``j ≥ steady``, whose ``L_j = T_j − K_j C_j``,
    ``H_j = C_jᵀ F_j⁻¹ C_j`` and ``m_j = P_j Aᵀ`` repeat with the run's period ``p``:
    ``N_{j−1} = Σ_{l ≥ j} Π_{j,l}ᵀ H_l Π_{j,l}`` (``Π_{j,l} = L_{l−1} ⋯ L_j``), so
    ``m_jᵀ N_{j−1} m_j = Σ_l |F_l^{−1/2} C_l Π_{j,l} m_j|²``: per phase one forward recursion of
    the ``k`` columns of ``m`` from the phase's first held sample, whose partial sums give every
    later sample of that phase (``O(p n k)`` a step, where the matrix recursion is
    ``O(n² m)``; compiled: :func:`vbi.identification._shared_road_kernels.held_quadratics`);
    and ``N_{steady−1}`` by :func:`_geometric_information` over whole periods (``Λ`` the
    product of a period's ``L``, ``Ψ`` its information) plus the last part period. Returns the
    variances of those samples (n_samples − steady, k) and ``N_{steady−1}`` (a filter holds
    only at a constant speed)."""
    held, period = run.steady, run.period
    count = n_samples - held
    k = rows.shape[0]
    n_phases = min(period, count)
    if _kernels.enabled():
        quadratics = _shared_road_kernels.kernel("held_quadratics")(
            *model.blocks, *rows_of_C.kernel_arguments, run.gains, run.innovation_inverse,
            run.maps, held, period, n_samples)
    else:
        quadratics = np.zeros((n_phases, count, k))
        for phase in range(n_phases):
            first = held + phase
            u = run.maps[run.at(first)].copy()
            for step in range(n_samples - first):
                sample = first + step
                i = run.at(sample)
                Cu = rows_of_C.at(sample) @ u
                quadratics[phase, step] = np.einsum("mk,mp,pk->k", Cu,
                                                    run.innovation_inverse[i], Cu)
                u = model.predict(u, sample) - run.gains[i] @ Cu
    variances = np.empty((count, k))
    for phase in range(n_phases):
        maps = run.maps[run.at(held + phase)]
        prior = np.einsum("nk,kn->k", maps, rows)
        tail = np.cumsum(quadratics[phase, : count - phase], axis=0)[::-1]
        variances[phase::period] = prior - tail[::period]
    # N_{steady−1}: whole periods by doubling, then the part period
    n = model.process.shape[0]
    Lambda, Psi, Pi = np.eye(n), np.zeros((n, n)), np.eye(n)
    parts = []
    for step in range(min(period, count)):
        sample = held + step
        i = run.at(sample)
        C = rows_of_C.at(sample)
        H = C.T @ run.innovation_inverse[i] @ C
        Psi = Psi + Pi.T @ H @ Pi
        parts.append(Psi)
        Pi = (model.transition_at(sample) - run.gains[i] @ C) @ Pi
    Lambda = Pi
    whole, rest = divmod(count, period)
    N = _geometric_information(Lambda, Psi, whole) if whole else np.zeros((n, n))
    if rest:
        power = np.linalg.matrix_power(Lambda, whole)
        N = N + power.T @ parts[rest - 1] @ power
        N = 0.5 * (N + N.T)
    return variances, N


def _force_variances(model: SharedRoadModel, run: _Filtered, C: _Rows, rows: np.ndarray,
                     n_samples: int) -> np.ndarray:
    """``Var A x_j = A P_j Aᵀ − (P_j Aᵀ)ᵀ N_{j−1} (P_j Aᵀ)``, with
    ``N_{j−1} = C_jᵀ F_j⁻¹ C_j + L_jᵀ N_j L_j`` from ``N_N = 0``: over the held filter's
    samples at once (:func:`_held_variances`), then step by step back from ``N_{steady−1}``
    (compiled: :func:`vbi.identification._shared_road_kernels.force_variances`); shape
    (N, k)."""
    out = np.empty((n_samples, rows.shape[0]))
    first = run.steady
    out[first:], N = _held_variances(model, run, C, rows, n_samples)
    if _kernels.enabled():
        out[:first] = _shared_road_kernels.kernel("force_variances")(
            *model.blocks, *C.kernel_arguments, run.gains, run.innovation_inverse, run.maps,
            run.steady, run.period, first, np.ascontiguousarray(rows), N)
        return out
    for j in range(first - 1, -1, -1):
        support, C_s = C.support_at(j)
        block = np.ix_(support, support)
        i = run.at(j)
        K = run.gains[i]
        NK = N @ K
        W = model.predict_transposed(NK, j) @ C_s  # Tᵀ N K C on the support's columns
        inner = run.innovation_inverse[i] + K.T @ NK  # F⁻¹ + Kᵀ N K
        N = model.predict_transposed(model.predict_transposed(N, j).T, j)  # Tᵀ N T
        N[:, support] -= W
        N[support, :] -= W.T
        N[block] += C_s.T @ inner @ C_s
        N = 0.5 * (N + N.T)
        maps = run.maps[i]
        out[j] = np.einsum("nk,kn->k", maps, rows) - np.einsum("nk,nk->k", maps, N @ maps)
    return out


def _log_likelihood(run: _Filtered, innovations: np.ndarray) -> float:
    """Prediction-error decomposition of ``log p`` of the observations behind ``innovations``."""
    index = run.indices(innovations.shape[0])
    quadratic = np.einsum("jm,jmn,jn->", innovations, run.innovation_inverse[index],
                          innovations)
    return float(-0.5 * (run.log_det[index].sum() + quadratic
                         + run.count * math.log(2.0 * math.pi)))


@dataclass(frozen=True)
class SharedRoadPosterior:
    """Posterior of the shared-road model for one record.

    Attributes
    ----------
    states : ndarray, shape (n_samples, n_x)
        Smoothed means of the Matérn model's state ``x = {y, ẏ, g, s}``.
    force_variances : ndarray, shape (n_samples, n_axles) [N²]
    log_likelihood : float
        ``log p(d | model) = log p(d, 0) − log p(0)``: the accelerations' likelihood under
        the prior conditioned on the relations (their zero observations' likelihood under
        the unconditioned prior taken out).
    steady : int
        The step from which the filter's gain was held (its covariance recursion converged).
    run : optional
        The filter's gains, for :func:`posterior_draws` of the same record.
    """

    states: np.ndarray
    force_variances: np.ndarray
    log_likelihood: float
    steady: int
    run: _Filtered | None = field(default=None, repr=False, compare=False)


def _observed(model: SharedRoadModel, data: np.ndarray) -> np.ndarray:
    data = np.asarray(data, dtype=float)
    n_sensors = model.base.observation.shape[0]
    if data.ndim != 2 or data.shape[1] != n_sensors or not np.all(np.isfinite(data)):
        raise ParameterError(f"data must be a finite (n_samples, {n_sensors}) array, got "
                             f"shape {data.shape}")
    if model.varying and data.shape[0] != model.delays.shape[0]:
        raise ParameterError(f"data has {data.shape[0]} samples but the model's delays (its "
                             f"axle positions) {model.delays.shape[0]}")
    observed = np.zeros((data.shape[0], model.observation.shape[0]))
    observed[:, :n_sensors] = data
    return observed


def _force_rows(model: SharedRoadModel) -> np.ndarray:
    rows = np.zeros((model.base.force_rows.shape[0], model.process.shape[0]))
    rows[:, : model.n_x] = model.base.force_rows
    return rows


def relations_log_likelihood(model: SharedRoadModel, n_samples: int) -> float:
    """``log p(0)``: the relations' zero observations under the unconditioned prior (the
    filter of the relations alone; all innovations are then 0 − its prediction, 0)."""
    relations = model._relations
    run = _run_filter(model, relations, n_samples, np.zeros((0, model.process.shape[0])),
                      log_det_only=True)
    return _zeros_log_likelihood(run, n_samples)


def _zeros_log_likelihood(run: _Filtered, n_samples: int) -> float:
    """``log p(0)`` from the relations' filter run (:func:`relations_log_likelihood`)."""
    index = run.indices(n_samples)
    return float(-0.5 * (run.log_det[index].sum() + run.count * math.log(2.0 * math.pi)))


@dataclass(frozen=True)
class _Evaluation:
    """The filter run of a model on a record (with the maps of the force rows), its
    innovations and ``log p(d | model)``."""

    run: _Filtered
    innovations: np.ndarray
    log_likelihood: float


def _evaluate(model: SharedRoadModel, data: np.ndarray) -> _Evaluation:
    """The filter and the likelihood of ``model`` on ``data``; the ones a λ rule computed for
    a model of its search (:class:`_Search`) are taken from it."""
    return _evaluations([model], data)[0]


def _evaluations(models: list[SharedRoadModel], data: np.ndarray) -> list[_Evaluation]:
    """:func:`_evaluate` of each model: the filters of the record and those of the relations
    (:func:`relations_log_likelihood`) of the models not found in the search, in threads when
    compiled (:mod:`vbi.identification._parallel`; the record's first, the longer), in two
    batches on the numpy path (:func:`_batched_evaluations`)."""
    found = [_SEARCH.evaluation(model, data) if _SEARCH is not None else None
             for model in models]
    missing = [i for i, kept in enumerate(found) if kept is None]
    n_samples = data.shape[0]
    chosen = [models[i] for i in missing]
    if not _kernels.enabled() and len(chosen) > 1 and _batchable(chosen):
        results = _batched_evaluations(chosen, data)
    else:
        tasks = ([functools.partial(_filtered, model, data) for model in chosen]
                 + [functools.partial(relations_log_likelihood, model, n_samples)
                    for model in chosen])
        results = _parallel.ordered_map(lambda task: task(), tasks,
                                        threaded=_kernels.enabled())
    for i, (run, innovations, value), relations in zip(
            missing, results[: len(missing)], results[len(missing):], strict=True):
        found[i] = _Evaluation(run, innovations, value - relations)
        if _SEARCH is not None:
            _SEARCH.keep(models[i], data, found[i])
    return found


def _filtered(model: SharedRoadModel, data: np.ndarray, run: _Filtered | None = None
              ) -> tuple[_Filtered, np.ndarray, float]:
    """The filter run of ``model`` on ``data`` (``run``, if it ran already), its innovations
    and the log-likelihood of the observations (data and relations) before the relations'
    own ``log p(0)``."""
    observed = _observed(model, data)
    C = model._all
    if run is None:
        run = _run_filter(model, C, observed.shape[0], _force_rows(model))
    innovations = _innovations(model, run, C, observed)
    return run, innovations, _log_likelihood(run, innovations)


def _batched_evaluations(models: list[SharedRoadModel], data: np.ndarray) -> list:
    """What :func:`_evaluations` computes in threads when compiled, on the numpy path for
    models of one structure (:func:`_batchable`): the record's filters of all in one batch
    (:func:`_run_filters`), then the relations' filters in one; the results of
    :func:`_filtered` for each model, then of :func:`relations_log_likelihood` for each. On
    the default record the shared-road rule and method take 2.20 s on the numpy path against
    2.97 s with each filter alone, 3.61 s against 4.39 s with 200 draws
    (``OPENBLAS_NUM_THREADS=1 VBI_NUMBA=0 python benchmarks/bench_uncertainty.py --repeats
    2``, session 16); a single filter, now a batch of one, runs 3–4 % slower (a given λ
    1.31 s against 1.27 s, the braking record 14.2 s against 13.7 s)."""
    n_samples = data.shape[0]
    runs = _run_filters(models, [model._all for model in models], n_samples,
                        _force_rows(models[0]))
    relations = _run_filters(models, [model._relations for model in models], n_samples,
                             np.zeros((0, models[0].process.shape[0])), log_det_only=True)
    return ([_filtered(model, data, run) for model, run in zip(models, runs, strict=True)]
            + [_zeros_log_likelihood(run, n_samples) for run in relations])


def smooth(model: SharedRoadModel, data: np.ndarray) -> SharedRoadPosterior:
    """The filter and the smoothers of the module docstring.

    Parameters
    ----------
    model : SharedRoadModel
    data : ndarray, shape (n_samples, n_sensors) [m/s²]
    """
    evaluation = _evaluate(model, data)
    run, C = evaluation.run, model._all
    n_samples = data.shape[0]
    # the means and the force variances at once, in threads (vbi.identification._parallel)
    states, force_variances = _parallel.ordered_map(lambda task: task(), [
        lambda: _smoothed_states(model, run, C, evaluation.innovations, np.eye(model.n_x)),
        lambda: _force_variances(model, run, C, _force_rows(model), n_samples)],
        threaded=_kernels.enabled())
    return SharedRoadPosterior(states=states, force_variances=force_variances,
                               log_likelihood=evaluation.log_likelihood, steady=run.steady,
                               run=run)


def log_likelihood(model: SharedRoadModel, data: np.ndarray) -> float:
    """``log p(d | model)`` of :class:`SharedRoadPosterior` without the smoothing."""
    return _evaluate(model, data).log_likelihood


def posterior_draws(model: SharedRoadModel, data: np.ndarray, n_draws: int, seed: int,
                    rows: np.ndarray, *, _run: _Filtered | None = None) -> np.ndarray:
    """Draws of ``rows @ x`` from the posterior, shape (n_draws, n_samples, k).

    The simulation smoother of Durbin & Koopman (2002): a draw ``x⁺`` of the unconditioned
    model with its observations ``o⁺`` (accelerations and relations, with their noise), then
    ``x̃ = x⁺ + E[x | o − o⁺]`` (the smoother's mean of the residual record ``o − o⁺``, whose
    relations' part is ``−o⁺``: the draws satisfy the relations as the mean does). Draws
    run in blocks of at most :data:`DRAW_BLOCK`, fewer on long records (a block holds about
    ``160 n_samples`` bytes a draw; :data:`DRAW_MEMORY`).

    Parameters
    ----------
    model : SharedRoadModel
    data : ndarray, shape (n_samples, n_sensors) [m/s²]
    n_draws : int
    seed : int
        Seed of ``numpy.random.default_rng``.
    rows : ndarray, shape (k, n_x)
        Combinations of the Matérn model's states to return (``displacement_rows``: ``w_v``).
    """
    observed = _observed(model, data)
    C = model._all
    n_samples, (m, n) = observed.shape[0], model.observation.shape
    run = _run if _run is not None else _run_filter(model, C, n_samples, np.zeros((0, n)))
    rng = np.random.default_rng(seed)
    block = int(max(1, min(DRAW_BLOCK, DRAW_MEMORY // (160 * n_samples))))
    start_root = road.covariance_square_root(model.start)
    driven = np.flatnonzero(np.any(model.process != 0.0, axis=0))
    process_root = road.covariance_square_root(model.process[np.ix_(driven, driven)])
    noise_std = np.sqrt(model.noise)[:, None]
    draws = np.empty((n_draws, n_samples, rows.shape[0]))
    compiled = _kernels.enabled()
    for first in range(0, n_draws, block):
        k = min(block, n_draws - first)
        x = start_root @ rng.standard_normal((n, k))
        residual = np.empty((n_samples, m, k))
        plus = np.empty((n_samples, rows.shape[0], k))
        if compiled:  # the same normals, drawn a chunk of samples at a time
            head = 0
            for j in range(0, n_samples, SIMULATION_CHUNK):
                part = slice(j, min(j + SIMULATION_CHUNK, n_samples))
                normals = rng.standard_normal((part.stop - j, m + driven.size, k))
                head = _shared_road_kernels.kernel("simulate")(
                    *model.blocks, *C.kernel_arguments, noise_std[:, 0],
                    np.ascontiguousarray(rows, dtype=float), driven,
                    np.ascontiguousarray(process_root),
                    observed[part], normals, x, head, residual[part], plus[part], j)
        else:
            for j in range(n_samples):
                residual[j] = observed[j][:, None] - (C.at(j) @ x + noise_std
                                                      * rng.standard_normal((m, k)))
                plus[j] = rows @ x[: model.n_x]
                x = model.predict(x, j)
                x[driven] += process_root @ rng.standard_normal((driven.size, k))
        smoothed = _smoothed_states(model, run, C, _innovations(model, run, C, residual), rows)
        draws[first : first + k] = np.moveaxis(plus + smoothed, 2, 0)
    return draws


#: Posterior draws simulated together, at most, and the memory a block may take [bytes].
DRAW_BLOCK = 200
DRAW_MEMORY = 256 * 2**20
#: Samples whose standard normals the compiled simulation of the draws takes at a time.
SIMULATION_CHUNK = 256
#: The λ searched by :func:`choose`, as ``λ_0 2^{−u}`` from the independent Matérn rule's
#: ``λ_0``: ``u`` from :data:`SEARCH_START` in steps of :data:`SEARCH_STEP`, extended while
#: the most likely is at an end, within :data:`SEARCH_RANGE`. The start brackets ``u = 1``:
#: conditioning two independent priors on one road halves the prior variance of what the
#: wheels share (measured: the likelihood's maximum lies at u ≈ 1, session 12).
SEARCH_START = (0.5, 1.0, 1.5)
SEARCH_STEP = 0.5
SEARCH_RANGE = (-1.0, 3.0)


@dataclass
class _Search:
    """What the λ rule built and ran for one problem, kept for the method that follows it in
    the same identification (:func:`vbi.identify` calls the rule, then the method, with one
    :class:`~vbi.identification.registry.Problem`, as :mod:`vbi.identification.latent` does):
    the model at each λ it evaluated and the evaluation of the λ it chose, so the method builds
    no model and runs no filter again for that λ (the same numbers)."""

    problem: weakref.ref  # the Problem (not kept alive by the search)
    data: np.ndarray  # a copy of its data: a record changed in place is not matched
    models: dict[float, SharedRoadModel]
    evaluations: dict[int, tuple[SharedRoadModel, _Evaluation]]  # by id of the model

    def matches(self, problem: Problem) -> bool:
        return self.problem() is problem and np.array_equal(self.data, problem.data)

    def evaluation(self, model: SharedRoadModel, data: np.ndarray) -> _Evaluation | None:
        kept = self.evaluations.get(id(model))
        if kept is None or kept[0] is not model or not np.array_equal(self.data, data):
            return None
        return kept[1]

    def keep(self, model: SharedRoadModel, data: np.ndarray, evaluation: _Evaluation) -> None:
        if any(model is m for m in self.models.values()) and np.array_equal(self.data, data):
            self.evaluations[id(model)] = (model, evaluation)

    def only(self, lam: float) -> None:
        """Drop the evaluations but that of the model at ``lam`` (their filter runs are tens
        of MB each)."""
        chosen = self.models.get(lam)
        self.evaluations = {key: kept for key, kept in self.evaluations.items()
                            if kept[0] is chosen}


#: The latest rule's search (:class:`_Search`).
_SEARCH: _Search | None = None


def channel_noise_std(data: np.ndarray) -> np.ndarray:
    """Each channel's noise standard deviation [m/s²] from its second differences,
    ``Var(Δ²e) = 6 σ²`` for white noise ``e``; shape (n_sensors,).

    The signal adds ``(2 sin(π f / f_s))⁴`` of its power at frequency ``f`` (2.5e-4 at 20 Hz
    and 1 kHz), negligible for a vehicle's accelerations sampled well above their content;
    on the uncertainty study's records it gives the weights of the true noise to three digits
    (``studies/channel_weights.py``: the same identifications).

    Raises
    ------
    ParameterError
        For fewer than three samples or a channel without noise.
    """
    data = np.asarray(data, dtype=float)
    if data.ndim != 2 or data.shape[0] < 3:
        raise ParameterError(f"data must be (n_samples >= 3, n_sensors), got shape {data.shape}")
    std = np.sqrt(np.var(np.diff(data, 2, axis=0), axis=0) / 6.0)
    if not np.all(std > 0.0):
        raise ParameterError(f"every channel must carry noise for its weight, got second-"
                             f"difference standard deviations {std.tolist()} m/s²")
    return std


def _channel_weights(problem: Problem) -> np.ndarray:
    """The scale of each channel: the inverse of its noise (:func:`channel_noise_std`), with a
    geometric mean of 1 (so σ² is the geometric mean of the channels' noise variances)."""
    weights = 1.0 / channel_noise_std(problem.data)
    return weights / math.exp(float(np.mean(np.log(weights))))


@dataclass
class _Weighted:
    """The problem of the latest identification with its channels weighted (:func:`_weighted`),
    kept so that the rule and the method that follows it take the same weighted problem (and
    with it the rule's search)."""

    problem: weakref.ref
    data: np.ndarray
    weighted: Problem
    weights: np.ndarray


_WEIGHTED: _Weighted | None = None
#: Whether the channels are weighted by their noise (:func:`_weighted`); False gives one σ² for
#: all, as until session 13 (``studies/channel_weights.py`` compares them).
WEIGH_CHANNELS = True


def _weighted(problem: Problem) -> tuple[Problem, np.ndarray]:
    """The problem with each channel and its observation row scaled by its weight
    (:func:`_channel_weights`): the accelerometers' noise variances differ (a noise at a given
    SNR is each channel's own), and one σ² for all would weigh them wrongly. Measured on 33
    crossings of the uncertainty study (session 13, ``studies/channel_weights.py``): force
    RMSE 3.71 % against 3.97 % with one σ² (lower in 32 of 33), 90 % IRI intervals holding
    the truth in 94 % against 85 %. A noise variance the caller gives
    (``Problem.noise_variance``) is one for all channels: then no weights. Returns the problem
    and the weights (ones without weighting)."""
    global _WEIGHTED
    if problem.noise_variance is not None or not WEIGH_CHANNELS:
        return problem, np.ones(problem.data.shape[1])
    kept = _WEIGHTED
    if kept is not None and kept.problem() is problem and np.array_equal(kept.data, problem.data):
        return kept.weighted, kept.weights
    weights = _channel_weights(problem)
    system = dataclasses.replace(problem.system,
                                 observation=problem.system.observation * weights[:, None])
    weighted = dataclasses.replace(problem, system=system, data=problem.data * weights)
    _WEIGHTED = _Weighted(weakref.ref(problem), np.array(problem.data), weighted, weights)
    return weighted, weights


def _model_at(problem: Problem, lam: float) -> SharedRoadModel:
    """The model of :func:`estimate` at λ (the one the rule built, if it searched this problem
    at λ)."""
    if problem.speed is None:
        raise ParameterError("the shared-road prior needs the vehicle speed (Problem.speed) "
                             "[m/s]")
    if _SEARCH is not None and _SEARCH.matches(problem) and lam in _SEARCH.models:
        return _SEARCH.models[lam]
    base, sigma2 = latent.most_likely_model(problem, lam, "matern")
    model = shared_road_model(with_deflection_states(base, problem.vehicle),
                              problem.vehicle.axle_offsets, problem.speed, lam, sigma2,
                              positions=problem.axle_positions)
    if _SEARCH is not None and _SEARCH.matches(problem):
        _SEARCH.models[lam] = model
    return model


def choose(problem: Problem, lam_grid: np.ndarray) -> LamChoice:
    """λ rule ``"matern-shared-ml"``: maximum marginal likelihood of λ under the shared-road
    prior.

    ``λ_0`` from the independent Matérn-3/2 rule (:func:`vbi.identification.latent.
    choose_matern` on ``lam_grid``), then ``log p(d | λ)`` (:func:`log_likelihood`, the model
    of :func:`estimate` at each λ) at ``λ_0 2^{−u}`` (:data:`SEARCH_START`, ...); the λ
    returned is the most likely of those evaluated. No scores on the grid.
    """
    global _SEARCH
    problem, _ = _weighted(problem)
    lam_0 = latent.choose_matern(problem, lam_grid).lam
    _SEARCH = _Search(weakref.ref(problem), np.array(problem.data), {}, {})
    values: dict[float, float] = {}

    def value(u: float) -> float:
        if u not in values:
            values[u] = log_likelihood(_model_at(problem, lam_0 * 2.0**-u), problem.data)
        return values[u]

    # the first λ at once: their models, then their filters, in threads (_evaluations)
    models = _parallel.ordered_map(lambda u: _model_at(problem, lam_0 * 2.0**-u),
                                   SEARCH_START, threaded=_kernels.enabled())
    evaluations = _evaluations(models, problem.data)
    values.update((u, evaluation.log_likelihood)
                  for u, evaluation in zip(SEARCH_START, evaluations, strict=True))
    while True:
        best = max(values, key=values.get)
        low, high = min(values), max(values)
        if best == low and low - SEARCH_STEP >= SEARCH_RANGE[0]:
            value(low - SEARCH_STEP)
        elif best == high and high + SEARCH_STEP <= SEARCH_RANGE[1]:
            value(high + SEARCH_STEP)
        else:
            lam = float(lam_0 * 2.0**-best)
            _SEARCH.only(lam)
            return LamChoice(lam=lam)


def estimate(problem: Problem, lam: float) -> Estimate:
    """Method ``"matern-shared"`` of :data:`vbi.identification.registry.METHODS`.

    The channels weighted by their noise (:func:`_weighted`, unless the problem gives its
    noise variance), at λ the corner frequency and σ² that the independent Matérn-3/2 method
    takes at λ on them (:func:`vbi.identification.latent.most_likely_model`), then the
    posterior with the wheels on one road (module docstring): states ``X̂ = {y, ẏ, g}`` at the
    sample times, the force standard deviations, and in ``info``: ``noise_variance`` (σ² of
    the weighted channels: the geometric mean of their noise variances) and
    ``channel_noise_std`` [m/s²] (each channel's, ``σ / weight``), ``corner_frequency``
    [Hz], ``log_likelihood`` (:class:`SharedRoadPosterior`, of the weighted record),
    ``forces_at_samples``, ``zero_frequency`` (``inf``), and with ``problem.draws > 0`` the
    ``contact_displacement_draws`` (n_draws, n_samples, n_axles) [m]
    (:func:`posterior_draws`) with the std of ``w_v`` from them.

    Raises
    ------
    ParameterError
        Without the speed (``Problem.speed``), for a single axle or axles less than a sample
        apart, or a vehicle the latent-force priors refuse.
    """
    problem, weights = _weighted(problem)
    model = _model_at(problem, _checks.positive("lam", lam))
    base, sigma2 = model.base, float(model.noise[0])
    posterior = smooth(model, problem.data)
    n = base.n_dof
    forces = posterior.states @ base.force_rows.T
    states = np.hstack([posterior.states[:, : 2 * n], -forces])
    info = {"noise_variance": sigma2, "channel_noise_std": math.sqrt(sigma2) / weights,
            "corner_frequency": base.corner_frequency,
            "log_likelihood": posterior.log_likelihood, "forces_at_samples": True,
            "zero_frequency": math.inf}
    w_std = None
    if problem.draws:
        w_draws = posterior_draws(model, problem.data, problem.draws,
                                  derived_seed("shared-road draws", *problem.data.shape),
                                  base.displacement_rows, _run=posterior.run)
        w_std = np.std(w_draws, axis=0, ddof=1)
        info["contact_displacement_draws"] = w_draws
    return Estimate(states=states,
                    force_std=np.sqrt(np.maximum(posterior.force_variances, 0.0)),
                    contact_displacement_std=w_std, info=info)
