"""Kalman filter and Rauch–Tung–Striebel smoother form of the identification (paper §2.3–2.4).

Eq. (11) with ``W = I`` and ``B = λ I`` is the negative log posterior of the linear Gaussian
model

    X̂_{j+1} = T X̂_j + P r_j,   r_j ~ N(0, σ_w² I),   σ_w² = σ² / λ    (random-walk forces)
    d_j = Q X̂_j + e_j,          e_j ~ N(0, σ² I)

with a flat (diffuse) prior on the unknown part of ``X̂_1``, so its posterior mean is the DP
solution for that λ, and the smoother also gives the posterior covariance, the influence
matrix of the fit (generalised cross-validation) and the marginal likelihood of the data
(from the innovations). Everything is computed with ``σ² = 1``: means do not depend on σ²,
covariances scale with it.

Algorithm (Durbin & Koopman 2012, *Time Series Analysis by State Space Methods*, §4.3–4.7,
whose notation is kept), on the observable part ``z`` of the state only (see
:class:`~vbi.identification.statespace.ObservableSplit`; the rigid-body part ``u`` has no data
and its covariance would grow without bound):

* filter, predicted form: ``v_j = d_j − Q a_j``, ``F_j = Q P_j Qᵀ + I``,
  ``K_j = T P_j Qᵀ F_j⁻¹``, ``L_j = T − K_j Q``, ``a_{j+1} = T a_j + K_j v_j``,
  ``P_{j+1} = L_j P_j L_jᵀ + K_j K_jᵀ + P Pᵀ / λ`` (Joseph form, symmetric and positive
  semi-definite by construction);
* smoother, backward: ``r_{j−1} = Qᵀ F_j⁻¹ v_j + L_jᵀ r_j``,
  ``N_{j−1} = Qᵀ F_j⁻¹ Q + L_jᵀ N_j L_j``; ``ẑ_j = a_j + P_j r_{j−1}``,
  ``V_j = P_j − P_j N_{j−1} P_j`` (no inverse of ``P_j``, which is singular at the start);
* diffuse initial state, exactly (de Jong 1991, Ann. Stat. 19): the filter starts from
  ``P_1 = 0`` with the unknown part ``δ`` of ``z_1`` set to zero, and ``n_δ`` further
  right-hand sides (zero data, ``z_1`` = a unit vector of ``δ``) carry how the innovations and
  estimates depend on ``δ``. With ``S_δ = Σ E_jᵀ F_j⁻¹ E_j`` and ``s_δ = Σ E_jᵀ F_j⁻¹ v_j``
  (``E_j`` the innovations of those columns), ``δ̂ = −S_δ⁻¹ s_δ``, ``δ | d ~ N(δ̂, σ² S_δ⁻¹)``
  and the posterior covariance gains ``M_j S_δ⁻¹ M_jᵀ`` (``M_j`` the smoothed columns). The
  diffuse log likelihood is ``−½ [(N m − n_δ) log 2πσ² + Σ log det F_j + log det S_δ
  + (Σ v_jᵀ F_j⁻¹ v_j − s_δᵀ S_δ⁻¹ s_δ) / σ²]``; its quadratic form equals the minimum of
  Eq. (11).
* rigid-body part: ``u_{j+1} = T_uz z_j + T_u u_j`` is deterministic given ``z``; its posterior
  covariance follows from the lag covariances ``Cov(z_i, z_k) = P_i L_iᵀ⋯L_{k−1}ᵀ (I − N_{k−1}
  P_k)`` (D&K §4.7) through ``G_{j+1} = (T_u G_j + T_uz P_j) L_jᵀ``, ``Cov(u_j, z_j) = G_j
  (I − N_{j−1} P_j)``. It is conditional on the rigid-body start ``u_1`` (exact for a record
  that starts at rest; with an unknown initial state the rigid-body offset and drift are not
  determined by the data at all and are not counted).

Noise variance, when not given: ``σ̂² = ‖d − Q X̂‖² / (N m − tr H)`` with ``tr H = Σ_j tr(Q V_j
Qᵀ)`` (σ² = 1), the trace of the influence matrix ``H = ∂(Q X̂)/∂d``, computed exactly (its
diagonal blocks are the posterior covariances of the fit over σ²); unbiased under the model.

The model is time invariant, so ``P_j``, ``F_j``, ``K_j`` converge to the stationary Riccati
solution: once every entry of ``P_j`` has stopped changing to ``steady_tol`` relative to
``√(P_aa P_bb)``, the stationary gains are used for all later steps, and the stationary mean
recursions run as modal scalar recursions in compiled code
(:func:`vbi._lti.stationary_recursion`, as in :mod:`dp`). On a grid of λ the gains, ``N_j``
and ``tr H`` given δ are computed for all λ at once (their size is set by how fast the
recursions converge), the means a few λ at a time
(:func:`vbi.identification.batching.lam_batches`, bounded memory per sample). With the compiled
kernels (:mod:`._kernels`) the grid's arrays hold the λ axis last and the grid's passes keep the
innovations only (``Q a_j = d_j − v_j``), from which the residuals follow.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vbi import _checks, _lti
from vbi.errors import ParameterError, ParameterTypeError, SolverError
from vbi.identification import _kernels, batching
from vbi.identification.registry import Estimate, Problem
from vbi.identification.statespace import (
    AugmentedStateSpace,
    ObservableSplit,
    observable_split,
    rigid_body_motion,
)
from vbi.vehicle import Vehicle

__all__ = [
    "GridStatistics",
    "SmootherSolution",
    "estimate",
    "grid_statistics",
    "output_rows",
    "smooth",
]

#: Relative tolerance on ``P_j`` for switching to the stationary filter gains.
STEADY_TOL = 1e-11


@dataclass(frozen=True)
class SmootherSolution:
    """Posterior of the augmented state for one λ.

    Attributes
    ----------
    lam : float [(m/s²)² / N²]
        ``λ = σ² / σ_w²`` (``B = λ I`` in Eq. 11).
    states : ndarray, shape (n_samples, n_state)
        Posterior mean ``X̂_j = {y, ẏ, g}``, the DP solution of Eq. (11) for this λ.
    state_std : ndarray, shape (n_samples, n_state)
        Posterior standard deviation of every entry of ``X̂_j`` (rigid-body part conditional
        on its start, see the module docstring).
    output_std : ndarray, shape (n_samples, n_outputs) or None
        Posterior standard deviation of ``outputs @ X̂_j`` (None without ``outputs``).
    noise_variance : float [(m/s²)²]
        ``σ²``: given, or estimated as ``‖d − Q X̂‖² / (N m − tr H)`` (``tr H`` the effective
        number of parameters; unbiased under the model).
    noise_variance_estimated : bool
        Whether ``noise_variance`` was estimated.
    log_likelihood : float
        Diffuse log marginal likelihood ``log p(d | λ, σ²)`` at ``noise_variance``.
    effective_dof : float
        ``tr H``, the trace of the influence matrix ``∂(Q X̂)/∂d``.
    residual_norm : float [m/s²]
        ``E_norm = √Σ ‖d_j − Q X̂_j‖²`` (Eq. 12).
    """

    lam: float
    states: np.ndarray
    state_std: np.ndarray
    output_std: np.ndarray | None
    noise_variance: float
    noise_variance_estimated: bool
    log_likelihood: float
    effective_dof: float
    residual_norm: float


@dataclass(frozen=True)
class GridStatistics:
    """What the λ rules need, for every λ of a grid (all with ``σ² = 1``).

    Attributes
    ----------
    lam : ndarray, shape (n_lam,)
    residual_sq : ndarray, shape (n_lam,) [(m/s²)²]
        ``‖d − Q X̂_λ‖²``.
    trace_influence : ndarray, shape (n_lam,) or None
        ``tr H_λ`` (None if not asked for).
    quadratic : ndarray, shape (n_lam,) [(m/s²)²]
        ``Σ v_jᵀ F_j⁻¹ v_j − s_δᵀ S_δ⁻¹ s_δ``, equal to the minimum of Eq. (11).
    log_det : ndarray, shape (n_lam,)
        ``Σ log det F_j + log det S_δ``.
    n_data : int
        ``N m``.
    n_diffuse : int
        ``n_δ``, the number of diffuse initial-state entries.
    """

    lam: np.ndarray
    residual_sq: np.ndarray
    trace_influence: np.ndarray | None
    quadratic: np.ndarray
    log_det: np.ndarray
    n_data: int
    n_diffuse: int

    def log_likelihood(self, noise_variance: np.ndarray | float | None = None) -> np.ndarray:
        """Diffuse log marginal likelihood per λ; σ² profiled out (maximised) if None.

        ``log p = −½ [n (log 2π + log σ²) + log det + quadratic / σ²]``, ``n = N m − n_δ``;
        profiled, ``σ̂² = quadratic / n`` (de Jong 1991).
        """
        n = self.n_data - self.n_diffuse
        if noise_variance is None:
            noise_variance = self.quadratic / n
        return -0.5 * (
            n * (np.log(2.0 * np.pi) + np.log(noise_variance))
            + self.log_det
            + self.quadratic / noise_variance
        )


@dataclass(frozen=True)
class _Prior:
    """``z_1 = mean + diffuse δ`` (δ flat) and the rigid-body start ``u_1``."""

    mean: np.ndarray  # (n_z,)
    diffuse: np.ndarray  # (n_z, n_δ)
    rigid_start: np.ndarray  # (n_u,)


@dataclass(frozen=True)
class _Gains:
    """Data-independent filter quantities for steps ``j = 0 .. first`` (``first``: stationary).

    On the compiled path the arrays are views of ``lam_last``: ``(P_j, F_j⁻¹, K_j, L_j, Q P_j)``
    for the whole grid with the λ axis last and contiguous, as the kernels run λ innermost
    (``Q P_j``, formed for ``F_j``, is what the smoother's grid passes use of ``P_j``); this
    object's λ are those from ``offset`` on.
    """

    predicted: np.ndarray  # P_j, (n_steps, n_lam, n_z, n_z); compiled, without
    # keep_predicted (_filter_gains): the stationary P_j only, (1, n_lam, n_z, n_z)
    innovation_inverse: np.ndarray  # F_j⁻¹, (n_steps, n_lam, m, m)
    gain: np.ndarray  # K_j, (n_steps, n_lam, n_z, m)
    closed: np.ndarray  # L_j, (n_steps, n_lam, n_z, n_z)
    log_det: np.ndarray  # log det F_j, (n_steps, n_lam)
    first: int
    lam_last: tuple[np.ndarray, ...] | None = None  # (n_steps, ..., n_lam_grid) each
    offset: int = 0
    stationary_rows: np.ndarray | None = None  # compiled: per λ of the grid, the row whose
    # quantities are its stationary ones (the later rows repeat it)

    def index(self, n_samples: int) -> np.ndarray:
        """Stored step used at each sample."""
        return np.minimum(np.arange(n_samples), self.first)

    def select(self, batch: slice) -> _Gains:
        """The quantities of the λ in ``batch`` (same ``first``)."""
        return _Gains(self.predicted[:, batch], self.innovation_inverse[:, batch],
                      self.gain[:, batch], self.closed[:, batch], self.log_det[:, batch],
                      first=self.first, lam_last=self.lam_last,
                      offset=self.offset + batch.indices(self.predicted.shape[1])[0],
                      stationary_rows=self.stationary_rows)


def _prior(
    split: ObservableSplit,
    n_forces: int,
    initial_state: np.ndarray | None,
    initial_force_known: bool,
) -> _Prior:
    """Known and diffuse parts of ``z_1``, as ``dp.solve`` reads ``initial_state``."""
    n_z, n_u = split.transition.shape[0], split.rigid_basis.shape[1]
    if initial_state is None:
        return _Prior(np.zeros(n_z), np.eye(n_z), np.zeros(n_u))
    mean = split.observable_basis.T @ initial_state  # z_1 = Vᵀ X̂_1
    rigid_start = split.rigid_basis.T @ initial_state  # u_1 = Uᵀ X̂_1
    if initial_force_known:
        return _Prior(mean, np.zeros((n_z, 0)), rigid_start)
    mean[-n_forces:] = 0.0  # g_1 unknown (the last n_f entries of z are g)
    return _Prior(mean, np.eye(n_z)[:, -n_forces:], rigid_start)


def _filter_gains(
    split: ObservableSplit, lam: np.ndarray, n_samples: int, steady_tol: float | None,
    keep_predicted: bool = True,
) -> _Gains:
    """Covariance recursion of the filter from ``P_1 = 0``, all λ at once (σ² = 1).

    A λ whose ``P_j`` has converged is held from the next step on: its quantities of that step
    are stationary, and it leaves the batch (the others are not slowed down by it). The step
    at which the last λ converges is ``first``. ``keep_predicted=False``: on the compiled path
    ``predicted`` holds the stationary ``P_j`` only (one row; the grid's passes use ``Q P_j``
    of ``lam_last``), the numpy path keeps every step.
    """
    T, Q, P_in = split.transition, split.observation, split.input_matrix
    n_z, m = T.shape[0], Q.shape[0]
    n_lam = lam.size
    process = (P_in @ P_in.T)[None] / lam[:, None, None]  # P σ_w² Pᵀ, σ_w² = 1 / λ
    if _kernels.enabled():
        return _compiled_filter_gains(T, Q, process, n_samples, steady_tol, keep_predicted)
    identity = np.eye(m)
    active = np.arange(n_lam)  # λ still iterated
    P = np.zeros((n_lam, n_z, n_z))  # P_1 = 0: known part exact, diffuse part apart
    hold = np.zeros(n_lam, dtype=bool)  # converged at the previous step: stationary now
    history: list[tuple[np.ndarray, ...]] = []  # per step: (active λ, P, F⁻¹, K, L, F)
    stationary = [np.empty((n_lam, *shape)) for shape in
                  ((n_z, n_z), (m, m), (n_z, m), (n_z, n_z), (m, m))]
    first = n_samples - 1
    for j in range(n_samples):
        F = Q @ P @ Q.T + identity  # F_j = Q P_j Qᵀ + σ² I
        F_inv = np.linalg.inv(F)
        F_inv = 0.5 * (F_inv + np.swapaxes(F_inv, 1, 2))
        K = T @ P @ Q.T @ F_inv  # K_j = T P_j Qᵀ F_j⁻¹
        L = T - K @ Q  # L_j = T − K_j Q
        quantities = (P, F_inv, K, L, F)
        history.append((active, *quantities))
        if hold.any():  # held from this step on: these λ are stationary and leave the batch
            for target, value in zip(stationary, quantities, strict=True):
                target[active[hold]] = value[hold]
            keep = ~hold
            active = active[keep]
            quantities = tuple(value[keep] for value in quantities)
            P, _, K, L, _ = quantities
        if j == n_samples - 1:
            break
        P_next = L @ P @ np.swapaxes(L, 1, 2) + K @ np.swapaxes(K, 1, 2) + process[active]
        P_next = 0.5 * (P_next + np.swapaxes(P_next, 1, 2))  # Joseph form, symmetrised
        if steady_tol is not None:
            hold = _lti.converged(P_next, P, steady_tol)
            if hold.all():  # the last λ: stationary from this step on
                for target, value in zip(stationary, quantities, strict=True):
                    target[active] = value
                first = j  # steps j, j+1, ... use the (stationary) quantities of step j
                break
        P = P_next
    n_stored = first + 1
    arrays = [np.broadcast_to(value, (n_stored, *value.shape)).copy() for value in stationary]
    for j, (indices, *quantities) in enumerate(history[:n_stored]):
        for target, value in zip(arrays, quantities, strict=True):
            target[j, indices] = value
    predicted, inverse, gain, closed, innovation = arrays
    log_det = np.linalg.slogdet(innovation)[1]  # log det F_j, all steps at once
    return _Gains(predicted, inverse, gain, closed, log_det, first=first)


def _compiled_filter_gains(T: np.ndarray, Q: np.ndarray, process: np.ndarray, n_samples: int,
                           steady_tol: float | None, keep_predicted: bool) -> _Gains:
    """:func:`_filter_gains` by the compiled kernel :func:`._kernels.filter_gains`.

    Each λ runs until its ``P_j`` converges at step ``c`` (and one step more); the stationary
    quantities are then those of step ``c + 1``, or of step ``c`` for the λ that converge last
    (which end the numpy loop), as in :func:`_filter_gains`. The arrays are stored λ last;
    without ``keep_predicted``, ``P_j`` in two rows (the kernel's ring), the stationary one kept.
    """
    tol = -1.0 if steady_tol is None else float(steady_tol)
    kernel = _kernels.kernel("filter_gains")
    n_lam, n_z, m = process.shape[0], T.shape[0], Q.shape[0]
    capacity = min(n_samples, 1024)
    while True:
        # one buffer for the five arrays, one allocation: separate ones of 1 to 12 MB were
        # mapped afresh at each call (measured on the default grid: 1 500 page faults and 7 ms
        # of system time per grid_statistics, against 60 and none with one buffer)
        rows = capacity if keep_predicted else 2
        shapes = ((n_z, n_z), (m, m), (n_z, m), (n_z, n_z), ())
        sizes = [(rows if index == 0 else capacity) * int(np.prod(shape, dtype=np.int64))
                 * n_lam for index, shape in enumerate(shapes)]
        buffer = np.empty(sum(sizes))
        offsets = np.cumsum([0, *sizes])
        arrays = [buffer[start:stop].reshape(-1, *shape, n_lam)
                  for start, stop, shape in zip(offsets[:-1], offsets[1:], shapes, strict=True)]
        # Q P_j apart: in the buffer it would take it past 32 MB on the default grid (34 MB),
        # above which glibc maps every allocation afresh (measured: 5 ms more per call)
        arrays.insert(4, np.empty((capacity, m, n_z, n_lam)))
        first, last = kernel(np.ascontiguousarray(T), np.ascontiguousarray(Q),
                             np.ascontiguousarray(process), tol, n_samples, *arrays)
        if first >= 0:
            break
        capacity = min(n_samples, 4 * capacity)
    predicted, inverse, gain, closed, observed, log_det = (array[: first + 1]
                                                           for array in arrays)
    if not keep_predicted:
        predicted = arrays[0][first % 2][None]  # the stationary P_j
    views = [np.moveaxis(array, -1, 1) for array in (predicted, inverse, gain, closed)]
    return _Gains(*views, log_det, first=first,
                  lam_last=(predicted, inverse, gain, closed, observed), stationary_rows=last)


def _filter_means(
    gains: _Gains, split: ObservableSplit, data: np.ndarray, prior: _Prior
) -> tuple[np.ndarray, np.ndarray]:
    """Predicted means ``a_j`` and innovations ``v_j`` for the data and the diffuse columns.

    Right-hand side 0 is the data with ``z_1 = prior.mean``; right-hand side ``1 + k`` has zero
    data and ``z_1 = prior.diffuse[:, k]``. Shapes (n_samples, n_lam, 1 + n_δ, n_z | m).
    """
    T, Q = split.transition, split.observation
    n_samples = data.shape[0]
    n_lam = gains.predicted.shape[1]
    n_rhs = 1 + prior.diffuse.shape[1]
    n_z = T.shape[0]
    first = gains.first
    if gains.lam_last is not None:  # compiled, λ innermost: stored λ last, returned as views
        a = np.empty((n_samples, n_rhs, n_z, n_lam))
        innovations = np.empty((n_samples, n_rhs, Q.shape[0], n_lam))
        _, _, gain, closed, _ = gains.lam_last
        _kernels.kernel("filter_means")(
            gain, closed, first, gains.offset, np.ascontiguousarray(T), np.ascontiguousarray(Q),
            np.ascontiguousarray(data),
            np.concatenate([prior.mean[None], prior.diffuse.T]), a, innovations)
        return np.moveaxis(a, -1, 1), np.moveaxis(innovations, -1, 1)
    rhs_data = np.zeros((n_samples, n_rhs, data.shape[1]))
    rhs_data[:, 0] = data
    a = np.empty((n_samples, n_lam, n_rhs, n_z))
    a[0] = np.concatenate([prior.mean[None], prior.diffuse.T])[None]
    for j in range(first):  # time-varying gains: a_{j+1} = T a_j + K_j (d_j − Q a_j)
        v = rhs_data[j] - a[j] @ Q.T
        a[j + 1] = a[j] @ T.T + np.einsum("lzm,lrm->lrz", gains.gain[j], v)
    if first < n_samples - 1:  # stationary: a_{j+1} = L a_j + K d_j, an LTI recursion
        forcing = np.einsum("lzm,jrm->jlrz", gains.gain[first], rhs_data[first:-1])
        a[first + 1 :] = _lti.stationary_recursion(gains.closed[first], forcing, a[first])
    innovations = rhs_data[:, None] - a @ Q.T  # v_j = d_j − Q a_j
    return a, innovations


def _smoothed_means(
    gains: _Gains, split: ObservableSplit, a: np.ndarray, innovations: np.ndarray
) -> np.ndarray:
    """``ẑ_j = a_j + P_j r_{j−1}`` with ``r_{j−1} = Qᵀ F_j⁻¹ v_j + L_jᵀ r_j``, ``r_N = 0``."""
    Q = split.observation
    n_samples = a.shape[0]
    first = gains.first
    if gains.lam_last is not None:  # compiled, λ innermost (λ-last storage, as a and v)
        a_last = np.ascontiguousarray(np.moveaxis(a, 1, -1))
        smoothed = np.empty(a_last.shape)
        predicted, inverse, _, closed, _ = gains.lam_last
        _kernels.kernel("smoothed_means")(
            inverse, closed, predicted, first, gains.offset, np.ascontiguousarray(Q), a_last,
            np.ascontiguousarray(np.moveaxis(innovations, 1, -1)), smoothed)
        return np.moveaxis(smoothed, -1, 1)
    index = gains.index(n_samples)
    weighted = np.einsum(
        "jlmn,jlrn->jlrm", gains.innovation_inverse[index], innovations
    ) @ Q  # (Qᵀ F_j⁻¹ v_j)ᵀ
    r = np.empty(a.shape)  # r[j] is D&K's r_{j−1}
    start = np.zeros(a.shape[1:])
    if first < n_samples - 1:  # stationary part, run backward: r_{j−1} = Lᵀ r_j + Qᵀ F⁻¹ v_j
        closed_t = np.swapaxes(gains.closed[first], 1, 2)
        tail = _lti.stationary_recursion(closed_t, weighted[first:][::-1], start)
        r[first:] = tail[::-1]
        later = r[first]
        stop = first
    else:
        later, stop = start, n_samples
    for j in range(stop - 1, -1, -1):
        later = weighted[j] + np.einsum("lzy,lrz->lry", gains.closed[j], later)  # L_jᵀ r_j
        r[j] = later
    smoothed = np.empty(a.shape)  # ẑ_j = a_j + P_j r_{j−1}; P_j is stationary from `first`
    smoothed[:first] = a[:first] + np.einsum("jlzy,jlry->jlrz", gains.predicted[:first],
                                             r[:first])
    smoothed[first:] = a[first:] + np.einsum("lzy,jlry->jlrz", gains.predicted[first], r[first:])
    return smoothed


@dataclass(frozen=True)
class _Information:
    """``N_{j−1}`` of every step, compactly: explicit at both ends, one stationary value between.

    Steps ``0 .. first−1`` are ``head``, ``first .. stop−1`` all equal ``steady``, and
    ``stop .. n_samples−1`` are ``tail`` (shapes (n, n_lam, n_z, n_z)); entry ``j`` is the
    ``N`` that enters ``V_j = P_j − P_j N P_j``.
    """

    head: np.ndarray
    steady: np.ndarray
    tail: np.ndarray
    first: int
    stop: int

    def full(self) -> np.ndarray:
        """All steps, shape (n_samples, n_lam, n_z, n_z)."""
        middle = np.broadcast_to(self.steady, (self.stop - self.first, *self.steady.shape))
        return np.concatenate([self.head, middle, self.tail])


def _smoother_information(
    gains: _Gains, split: ObservableSplit, n_samples: int, steady_tol: float | None
) -> _Information:
    """``N_{j−1} = Qᵀ F_j⁻¹ Q + L_jᵀ N_j L_j`` backward from ``N_N = 0``, all λ at once.

    In the stationary range of the filter (``j >= first``) ``N`` converges backward too; once
    every entry has stopped changing to ``steady_tol`` relative to ``√(N_aa N_bb)`` (as for
    ``P_j``), it is held down to ``first``.
    """
    Q = split.observation
    first = gains.first
    n_lam, n_z = gains.predicted.shape[1:3]
    if gains.lam_last is not None:  # compiled, λ innermost; the grid's λ (no batch here)
        head, tail, rows, stop, _ = _compiled_information(gains, split, n_samples, steady_tol,
                                                          keep=True)
        tail = tail[:rows]  # steps n_samples − 1 downward, λ last
        steady = tail[-1] if stop > first else np.zeros((n_z, n_z, n_lam))
        return _Information(head=np.moveaxis(head, -1, 1), steady=np.moveaxis(steady, -1, 0),
                            tail=np.moveaxis(tail[::-1], -1, 1), first=first, stop=stop)
    N = np.zeros((n_lam, n_z, n_z))
    tail: list[np.ndarray] = []
    head: list[np.ndarray] = []
    stop = first
    information = Q.T @ gains.innovation_inverse @ Q  # Qᵀ F_j⁻¹ Q of every stored step
    closed_t = np.swapaxes(gains.closed, 2, 3)
    j = n_samples - 1
    while j >= 0:
        i = min(j, first)
        N_new = information[i] + closed_t[i] @ N @ gains.closed[i]
        N_new = 0.5 * (N_new + np.swapaxes(N_new, 1, 2))
        (tail if j >= first else head).append(N_new)
        if j > first and steady_tol is not None:
            if _lti.converged(N_new, N, steady_tol).all():
                stop = j  # steps first .. j−1 hold the stationary N_new
                j = first
        N = N_new
        j -= 1
    steady = tail[-1] if stop > first else np.zeros((n_lam, n_z, n_z))
    shape = (0, n_lam, n_z, n_z)
    return _Information(
        head=np.stack(head[::-1]) if head else np.zeros(shape),
        steady=steady,
        tail=np.stack(tail[::-1]) if tail else np.zeros(shape),
        first=first,
        stop=stop,
    )


def _compiled_information(gains: _Gains, split: ObservableSplit, n_samples: int,
                          steady_tol: float | None, keep: bool) -> tuple:
    """:func:`._kernels.smoother_information`: ``N_{j−1}`` (with ``keep``) and ``tr H`` given
    δ for all λ of the grid, λ innermost (λ-last storage)."""
    tol = -1.0 if steady_tol is None else float(steady_tol)
    predicted, inverse, _, closed, observed = gains.lam_last
    Q = np.ascontiguousarray(split.observation)
    return _kernels.kernel("smoother_information")(
        inverse, closed, predicted[-1], observed, np.ascontiguousarray(split.transition), Q,
        Q.T @ Q, gains.first, gains.stationary_rows, n_samples, tol, keep)


def _influence_trace(gains: _Gains, split: ObservableSplit, n_samples: int,
                     steady_tol: float | None) -> np.ndarray:
    """``Σ_j tr(Q V_j Qᵀ)`` given δ, ``V_j = P_j − P_j N_{j−1} P_j``, per λ (σ² = 1).

    The compiled path sums it inside the information recursion, without storing ``N_j``.
    """
    if gains.lam_last is not None:
        return _compiled_information(gains, split, n_samples, steady_tol, keep=False)[-1]
    information = _smoother_information(gains, split, n_samples, steady_tol)
    Q = split.observation
    QtQ = Q.T @ Q
    first, stop = information.first, information.stop
    P_head, P_steady = gains.predicted[:first], gains.predicted[first]
    signal = np.einsum("zy,jlyz->l", QtQ, P_head) + (n_samples - first) * np.einsum(
        "zy,lyz->l", QtQ, P_steady
    )  # Σ tr(QᵀQ P_j)
    head = np.einsum("jlzy,jlyx,jlxz->l", P_head @ QtQ, P_head, information.head)
    steady_product = P_steady @ QtQ @ P_steady  # P QᵀQ P
    middle = (stop - first) * np.einsum("lzy,lyz->l", steady_product, information.steady)
    tail = np.einsum("lzy,jlyz->l", steady_product, information.tail)
    return signal - head - middle - tail  # Σ tr(QᵀQ P) − tr(P QᵀQ P N)


def _diffuse_solution(
    gains: _Gains, innovations: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``δ̂``, ``S_δ⁻¹``, the minimum quadratic form and ``log det S_δ`` per λ."""
    index = gains.index(innovations.shape[0])
    F_inv = gains.innovation_inverse[index]
    weighted = np.einsum("jlmn,jlrn->jlrm", F_inv, innovations)  # F_j⁻¹ v_j per rhs
    return _diffuse_from_gram(np.einsum("jlrm,jlqm->lrq", innovations, weighted))


def _diffuse_from_gram(
    gram: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_diffuse_solution` from ``Σ_j v_rᵀ F_j⁻¹ v_q`` (n_lam, 1 + n_δ, 1 + n_δ)."""
    quadratic = gram[:, 0, 0]
    n_diffuse = gram.shape[1] - 1
    if not n_diffuse:
        empty = np.zeros((gram.shape[0], 0))
        return empty, np.zeros((gram.shape[0], 0, 0)), quadratic, np.zeros(gram.shape[0])
    S = gram[:, 1:, 1:]  # S_δ = Σ E_jᵀ F_j⁻¹ E_j
    s = gram[:, 1:, 0]  # s_δ = Σ E_jᵀ F_j⁻¹ v_j
    sign, log_det = np.linalg.slogdet(S)
    if np.any(sign <= 0):
        raise SolverError(
            "the record does not determine the unknown initial state (S_δ is singular); use a "
            "longer record or give initial_state"
        )
    S_inv = np.linalg.inv(S)
    S_inv = 0.5 * (S_inv + np.swapaxes(S_inv, 1, 2))
    delta = -np.einsum("lpq,lq->lp", S_inv, s)  # δ̂ = −S_δ⁻¹ s_δ
    quadratic = quadratic + np.einsum("lp,lp->l", s, delta)  # Σ vᵀF⁻¹v − s_δᵀ S_δ⁻¹ s_δ
    return delta, S_inv, quadratic, log_det


def _check_common(
    system: AugmentedStateSpace,
    data: np.ndarray,
    initial_state: np.ndarray | None,
    initial_force_known: bool,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Validate the arguments that :func:`smooth` and the λ rules share."""
    if not isinstance(system, AugmentedStateSpace):
        raise ParameterTypeError(
            f"system must be an AugmentedStateSpace, got {type(system).__name__}"
        )
    data = _checks.finite_array("data", data, ndim=2)
    if data.shape[1] != system.n_sensors:
        raise ParameterError(
            f"data has {data.shape[1]} channels but the system has {system.n_sensors} sensors"
        )
    if data.shape[0] < 3:
        raise ParameterError(f"data must have at least 3 samples, got {data.shape[0]}")
    if not isinstance(initial_force_known, (bool, np.bool_)):
        raise ParameterTypeError(f"initial_force_known must be a bool, got {initial_force_known!r}")
    if initial_state is not None:
        initial_state = _checks.finite_array("initial_state", initial_state, ndim=1)
        if initial_state.size != system.n_state:
            raise ParameterError(
                f"initial_state must have {system.n_state} entries (y, ẏ, g), got "
                f"{initial_state.size}"
            )
    elif initial_force_known:
        raise ParameterError("initial_force_known=True needs an initial_state")
    return data, initial_state


def _check_grid(lam_grid: object) -> np.ndarray:
    """A 1-D, positive, strictly increasing λ grid."""
    grid = _checks.finite_array("lam_grid", lam_grid, ndim=1)
    if grid.size < 1 or np.any(grid <= 0.0):
        raise ParameterError(f"lam_grid must be a non-empty array of λ > 0, got {grid!r}")
    if np.any(np.diff(grid) <= 0.0):
        raise ParameterError("lam_grid must be strictly increasing")
    return grid


def grid_statistics(
    system: AugmentedStateSpace,
    data: np.ndarray,
    lam_grid: np.ndarray,
    *,
    initial_state: np.ndarray | None,
    initial_force_known: bool = False,
    influence: bool = True,
    steady_tol: float | None = STEADY_TOL,
    chunk: int | None = None,
) -> GridStatistics:
    """Residuals, ``tr H``, likelihood terms for every λ of ``lam_grid`` (σ² = 1).

    Parameters
    ----------
    system, data, initial_state, initial_force_known
        As for :func:`smooth`.
    lam_grid : array_like, shape (n_lam,) [(m/s²)² / N²]
        Strictly increasing λ > 0.
    influence : bool
        Compute ``tr H`` exactly (``Σ_j tr(Q V_j Qᵀ)``, σ² = 1: the diagonal blocks of the
        influence matrix are the posterior covariances of the fitted signal over σ²) and the
        residuals; False computes only the likelihood terms (filter pass alone).
    steady_tol : float or None
        See :data:`STEADY_TOL`.
    chunk : int, optional
        λ values whose means are computed together; default:
        :func:`vbi.identification.batching.lam_batches` (bounded memory per sample).

    Returns
    -------
    GridStatistics
    """
    data, initial_state = _check_common(system, data, initial_state, initial_force_known)
    grid = _check_grid(lam_grid)
    split = observable_split(system)
    prior = _prior(split, system.n_forces, initial_state, initial_force_known)
    Q = split.observation
    n_samples = data.shape[0]
    n_rhs, n_z, m = 1 + prior.diffuse.shape[1], split.transition.shape[0], Q.shape[0]
    # the gains, N_j and tr H given δ for all λ at once (their size is set by how fast the
    # recursions converge, not by the record); the means a few λ at a time
    # the compiled grid passes use Q P_j of the steps, not P_j
    gains = _filter_gains(split, grid, n_samples, steady_tol, keep_predicted=False)
    first = gains.first
    log_det_f = gains.log_det[:first].sum(axis=0) + (n_samples - first) * gains.log_det[first]
    trace = np.full(grid.size, np.nan)
    if influence:  # Σ_j tr(Q V_j Qᵀ) given δ
        trace = _influence_trace(gains, split, n_samples, steady_tol)
    if chunk is None:
        held = sum(array.nbytes for array in (gains.predicted, gains.innovation_inverse,
                                              gains.gain, gains.closed))
        # work arrays per λ and sample: the numpy path's means, innovations and products;
        # the compiled path keeps the innovations only
        per_lam_sample = (8 * n_rhs * m if gains.lam_last is not None
                          else 8 * (n_rhs * (6 * n_z + 3 * m) + m * m))
        batches = batching.lam_batches(grid.size, n_samples, per_lam_sample, held)
    else:
        size = _checks.positive_int("chunk", chunk)
        batches = [slice(start, start + size) for start in range(0, grid.size, size)]
    pieces = []
    for batch in batches:
        part = gains.select(batch)
        if part.lam_last is not None:  # compiled: the fused passes, λ innermost
            pieces.append(_compiled_batch(part, split, data, prior, influence, trace, batch,
                                          log_det_f[batch]))
            continue
        a, innovations = _filter_means(part, split, data, prior)
        delta, S_inv, quadratic, log_det_s = _diffuse_solution(part, innovations)
        residual_sq = np.full(delta.shape[0], np.nan)
        if influence:
            smoothed = _smoothed_means(part, split, a, innovations)
            del a, innovations
            mean = smoothed[:, :, 0] + np.einsum("jlpz,lp->jlz", smoothed[:, :, 1:], delta)
            residual = data[:, None, :] - mean @ Q.T
            residual_sq = np.einsum("jlm,jlm->l", residual, residual)
            del mean, residual
            QM = smoothed[:, :, 1:] @ Q.T  # Q M_j, (n_samples, n_lam, n_δ, m)
            gram = np.einsum("jlpm,jlqm->lpq", QM, QM)  # Σ_j (Q M_j)ᵀ (Q M_j)
            trace[batch] += np.einsum("lpq,lpq->l", S_inv, gram)  # + Σ_j tr(Q M_j S_δ⁻¹ M_jᵀ Qᵀ)
        pieces.append((residual_sq, quadratic, log_det_f[batch] + log_det_s))
    residual_sq, quadratic, log_det = (np.concatenate(p) for p in zip(*pieces, strict=True))
    return GridStatistics(
        lam=grid,
        residual_sq=residual_sq,
        trace_influence=trace if influence else None,
        quadratic=quadratic,
        log_det=log_det,
        n_data=data.size,
        n_diffuse=prior.diffuse.shape[1],
    )


def _compiled_batch(
    gains: _Gains,
    split: ObservableSplit,
    data: np.ndarray,
    prior: _Prior,
    influence: bool,
    trace: np.ndarray,
    batch: slice,
    log_det_f: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One batch of :func:`grid_statistics` by :func:`._kernels.grid_filter` and
    :func:`._kernels.grid_smoother`: the filter pass, the initial-state solve, then the
    smoother pass giving the residuals and the diffuse part of ``tr H`` (added to ``trace``).

    The same equations as the numpy batch (means, then residuals from them), with the fit
    formed from the innovations instead of the stored means (kernels' docstrings).
    """
    T, Q = split.transition, split.observation
    n_lam = gains.predicted.shape[1]
    n_rhs = 1 + prior.diffuse.shape[1]
    _, inverse, gain, closed, observed = gains.lam_last
    first, m = gains.first, Q.shape[0]
    innovations = np.empty((data.shape[0], n_rhs, m, n_lam))  # λ last
    gram = np.empty((n_rhs, n_rhs, n_lam))
    observation = np.ascontiguousarray(Q)
    _kernels.kernel("grid_filter")(
        gain, closed, inverse, first, gains.offset, np.ascontiguousarray(T), observation,
        np.ascontiguousarray(data), np.concatenate([prior.mean[None], prior.diffuse.T]),
        innovations, gram)
    delta, S_inv, quadratic, log_det_s = _diffuse_from_gram(np.moveaxis(gram, -1, 0))
    residual_sq = np.full(n_lam, np.nan)
    if influence:
        residual_sq, fit_gram = _kernels.kernel("grid_smoother")(
            inverse, closed, observed, first, gains.offset, observation, innovations,
            np.ascontiguousarray(delta.T))
        # + Σ_j tr(Q M_j S_δ⁻¹ M_jᵀ Qᵀ)
        trace[batch] += np.einsum("lpq,pql->l", S_inv, fit_gram)
    return residual_sq, quadratic, log_det_f + log_det_s


def _joint_covariance(gains: _Gains, split: ObservableSplit, information: np.ndarray,
                      time_step: float, n_samples: int) -> np.ndarray:
    """``Cov((z_j, u_j))`` given δ and ``u_1`` (σ² = 1), one λ, shape (n_samples, n_z + n_u,
    n_z + n_u): ``V_j = P_j − P_j N_{j−1} P_j`` (symmetrised), the rigid-body blocks of
    :func:`_rigid_covariance` (``information``: ``N_{j−1}`` per sample, (n_samples, n_z,
    n_z)). Compiled: :func:`._kernels.posterior_covariance`, sample by sample."""
    n_z, n_u = split.transition.shape[0], split.rigid_basis.shape[1]
    if gains.lam_last is not None:
        G = np.zeros((n_samples, 0, n_z))
        if n_u:
            G = _kernels.kernel("rigid_gain")(
                np.ascontiguousarray(split.rigid_transition), np.ascontiguousarray(split.coupling),
                np.ascontiguousarray(gains.predicted[:, 0]),
                np.ascontiguousarray(gains.closed[:, 0]), gains.first, n_samples)
        return _kernels.kernel("posterior_covariance")(
            np.ascontiguousarray(gains.predicted[:, 0]), gains.first,
            np.ascontiguousarray(information), G,
            np.ascontiguousarray(split.rigid_transition), np.ascontiguousarray(split.coupling),
            time_step)
    P = gains.predicted[gains.index(n_samples), 0]
    covariance = P - P @ information @ P  # V_j = P_j − P_j N_{j−1} P_j, given δ
    covariance = 0.5 * (covariance + np.swapaxes(covariance, 1, 2))
    joint = np.zeros((n_samples, n_z + n_u, n_z + n_u))  # Cov((z_j, u_j)) given δ, σ² = 1
    joint[:, :n_z, :n_z] = covariance
    if n_u:
        rigid, cross = _rigid_covariance(gains, split, information, covariance, time_step)
        joint[:, n_z:, n_z:] = rigid
        joint[:, n_z:, :n_z] = cross
        joint[:, :n_z, n_z:] = np.swapaxes(cross, 1, 2)
    return joint


def _rigid_covariance(
    gains: _Gains,
    split: ObservableSplit,
    information: np.ndarray,
    covariance: np.ndarray,
    time_step: float,
) -> tuple[np.ndarray, np.ndarray]:
    """``Cov(u_j)`` and ``Cov(u_j, z_j)`` given ``u_1`` and δ, for one λ (see module docstring).

    ``T_u = [[I, h I], [0, I]]`` (checked by ``statespace.rigid_body_motion``): the recursion of
    ``Cov(u_j)`` is three nested cumulative sums, and that of ``G_j`` an LTI recursion in the
    stationary range.
    """
    T_u, T_uz = split.rigid_transition, split.coupling
    n_samples = covariance.shape[0]
    n_rigid = T_u.shape[0] // 2
    first = gains.first
    index = gains.index(n_samples)
    P = gains.predicted[index, 0]
    driven = T_uz @ P  # T_uz P_j, shape (n_samples, n_u, n_z)
    G = np.zeros(driven.shape)  # G_1 = 0 (u_1 known)
    stop = min(first, n_samples - 1)
    for j in range(stop):  # G_{j+1} = (T_u G_j + T_uz P_j) L_jᵀ, time-varying gains
        G[j + 1] = (T_u @ G[j] + driven[j]) @ gains.closed[j, 0].T
    if stop < n_samples - 1:  # stationary L: rows of G follow x_{j+1} = L x_j + L f_j
        L = gains.closed[first, 0]
        steps = n_samples - 1 - first
        velocity = np.broadcast_to(driven[first, n_rigid:] @ L.T, (steps, 1, n_rigid, L.shape[0]))
        G[first + 1 :, n_rigid:] = _lti.stationary_recursion(
            L[None], velocity, G[first, n_rigid:][None]
        )[:, 0]
        displacement = (time_step * G[first:-1, n_rigid:] + driven[first, :n_rigid]) @ L.T
        G[first + 1 :, :n_rigid] = _lti.stationary_recursion(
            L[None], displacement[:, None], G[first, :n_rigid][None]
        )[:, 0]
    return _rigid_from_gain(split, information, covariance, time_step, P, G)


def _rigid_from_gain(
    split: ObservableSplit,
    information: np.ndarray,
    covariance: np.ndarray,
    time_step: float,
    P: np.ndarray,
    G: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``Cov(u_j)`` and ``Cov(u_j, z_j)`` from ``G_j`` (:func:`_rigid_covariance`)."""
    T_u, T_uz = split.rigid_transition, split.coupling
    n_rigid = T_u.shape[0] // 2
    cross = G - G @ information @ P  # Cov(u_j, z_j) = G_j (I − N_{j−1} P_j)
    mixed = T_u @ cross @ T_uz.T
    # Cov(u_{j+1}) = T_u Cov(u_j) T_uᵀ + W_j, W_j = T_uz V_j T_uzᵀ + T_u C_j T_uzᵀ + (…)ᵀ
    W = T_uz @ covariance @ T_uz.T + mixed + np.swapaxes(mixed, 1, 2)
    p, v = slice(0, n_rigid), slice(n_rigid, 2 * n_rigid)
    rigid = np.zeros(W.shape)  # Cov(u_1) = 0
    vv = np.cumsum(W[:-1, v, v], axis=0)  # Σ_vv' = Σ_vv + W_vv
    rigid[1:, v, v] = vv
    previous_vv = rigid[:-1, v, v]
    pv = np.cumsum(W[:-1, p, v] + time_step * previous_vv, axis=0)  # Σ_pv' = Σ_pv + hΣ_vv + W_pv
    rigid[1:, p, v] = pv
    rigid[1:, v, p] = np.swapaxes(pv, 1, 2)
    previous_pv = rigid[:-1, p, v]
    # Σ_pp' = Σ_pp + h (Σ_pv + Σ_vp) + h² Σ_vv + W_pp
    rigid[1:, p, p] = np.cumsum(
        W[:-1, p, p]
        + time_step * (previous_pv + np.swapaxes(previous_pv, 1, 2))
        + time_step**2 * previous_vv,
        axis=0,
    )
    return rigid, cross


def smooth(
    system: AugmentedStateSpace,
    data: np.ndarray,
    lam: float,
    *,
    initial_state: np.ndarray | None,
    initial_force_known: bool = False,
    noise_variance: float | None = None,
    outputs: np.ndarray | None = None,
    steady_tol: float | None = STEADY_TOL,
) -> SmootherSolution:
    """Posterior mean and standard deviation of the augmented state for one λ.

    Parameters
    ----------
    system : AugmentedStateSpace
        ``T, P, Q`` of Eq. (9).
    data : ndarray, shape (n_samples, n_sensors) [m/s²]
        Measurements ``d_j`` (at least 3 samples).
    lam : float [(m/s²)² / N²]
        ``λ = σ² / σ_w²`` > 0.
    initial_state : ndarray, shape (n_state,) or None
        As in :func:`vbi.identification.dp.solve`: its observable ``{y, ẏ}`` part is known
        exactly, ``g_1`` is diffuse unless ``initial_force_known``; None: the whole observable
        part of ``X̂_1`` is diffuse and the rigid-body part starts at zero.
    initial_force_known : bool
        ``g_1`` is known too.
    noise_variance : float or None [(m/s²)²]
        ``σ²``; None estimates it as ``‖d − Q X̂‖² / (N m − tr H)``.
    outputs : ndarray, shape (n_outputs, n_state), optional
        Linear maps of ``X̂_j`` whose posterior std is wanted (e.g. ``w_v = y_u − F / K_t``).
    steady_tol : float or None
        Switch to the stationary gains (module docstring); None runs the full recursion.

    Returns
    -------
    SmootherSolution

    Raises
    ------
    ParameterError
        On malformed data, λ, initial state, noise variance or output maps.
    SolverError
        If the data do not determine the diffuse initial state.
    """
    data, initial_state = _check_common(system, data, initial_state, initial_force_known)
    lam_value = _checks.positive("lam", lam)
    if noise_variance is not None:
        noise_variance = _checks.positive("noise_variance", noise_variance)
    if outputs is not None:
        outputs = _checks.finite_array("outputs", outputs, ndim=2)
        if outputs.shape[1] != system.n_state:
            raise ParameterError(
                f"outputs must have {system.n_state} columns (maps of X̂), got shape "
                f"{outputs.shape}"
            )
    split = observable_split(system)
    prior = _prior(split, system.n_forces, initial_state, initial_force_known)
    Q, V, U = split.observation, split.observable_basis, split.rigid_basis
    n_samples = data.shape[0]

    gains = _filter_gains(split, np.array([lam_value]), n_samples, steady_tol)
    a, innovations = _filter_means(gains, split, data, prior)
    delta, S_inv, quadratic, log_det_s = _diffuse_solution(gains, innovations)
    smoothed = _smoothed_means(gains, split, a, innovations)[:, 0]  # (n_samples, rhs, n_z)
    columns = smoothed[:, 1:]  # M_j: smoothed response to each diffuse entry
    z = smoothed[:, 0] + np.einsum("jpz,p->jz", columns, delta[0])  # ẑ = ẑ⁰ + M δ̂

    index = gains.index(n_samples)
    information = _smoother_information(gains, split, n_samples, steady_tol).full()[:, 0]

    n_u = U.shape[1]
    n_z = z.shape[1]
    states = z @ V.T  # X̂ = V z + U u
    joint = _joint_covariance(gains, split, information, system.time_step, n_samples)
    if n_u:
        u = rigid_body_motion(split, z[:, None], prior.rigid_start, system.time_step)[:, 0]
        states = states + u @ U.T
        # response of u to each diffuse entry (u_1 fixed), shape (n_samples, n_δ, n_u)
        rigid_columns = rigid_body_motion(split, columns, np.zeros(n_u), system.time_step)
        columns = np.concatenate([columns, rigid_columns], axis=2)
    if columns.shape[1]:  # + M S_δ⁻¹ Mᵀ for the diffuse entries (δ | d ~ N(δ̂, S_δ⁻¹))
        joint += np.swapaxes(columns, 1, 2) @ S_inv[0] @ columns

    residual = data - z @ Q.T
    residual_sq = float(np.einsum("jm,jm->", residual, residual))
    # tr H = Σ_j tr(Q V_j Qᵀ) = Σ_ab (QᵀQ)_ab (Σ_j V_j)_ba
    effective_dof = float(np.sum(joint[:, :n_z, :n_z].sum(axis=0).T * (Q.T @ Q)))
    estimated = noise_variance is None
    if estimated:
        noise_variance = residual_sq / (data.size - effective_dof)
    statistics = GridStatistics(
        lam=np.array([lam_value]),
        residual_sq=np.array([residual_sq]),
        trace_influence=np.array([effective_dof]),
        quadratic=quadratic,
        log_det=gains.log_det[index, 0].sum() + log_det_s,
        n_data=data.size,
        n_diffuse=prior.diffuse.shape[1],
    )
    log_likelihood = float(statistics.log_likelihood(noise_variance)[0])

    basis = np.hstack([V, U])  # X̂ = [V U] (z, u)
    maps = np.eye(system.n_state) if outputs is None else np.vstack([np.eye(system.n_state),
                                                                     outputs])
    mapped = maps @ basis
    # diag(E Σ_j Eᵀ) = Σ_ab E_ra E_rb (Σ_j)_ab, all samples in one matrix product
    weights = (mapped[:, :, None] * mapped[:, None, :]).reshape(mapped.shape[0], -1)
    variance = noise_variance * (joint.reshape(n_samples, -1) @ weights.T)
    std = np.sqrt(np.maximum(variance, 0.0))
    return SmootherSolution(
        lam=lam_value,
        states=states,
        state_std=std[:, : system.n_state],
        output_std=None if outputs is None else std[:, system.n_state :],
        noise_variance=float(noise_variance),
        noise_variance_estimated=estimated,
        log_likelihood=log_likelihood,
        effective_dof=effective_dof,
        residual_norm=float(np.sqrt(residual_sq)),
    )


def output_rows(system: AugmentedStateSpace, vehicle: Vehicle) -> tuple[np.ndarray, bool]:
    """Rows mapping ``X̂`` to the forces, then (undamped contacts) to ``w_v``.

    ``F = −g`` and, for an undamped contact element, ``w_v = Lᵀy − F / k_c = Lᵀy + g / k_c``
    (Eq. 3). A damped one makes ``w_v`` a filter of the history (contact module), not a linear
    map of one state, so its standard deviation is not available and only forces are returned.
    The rows use the step force ``g_j``; the reported ``w_v`` uses the sample-time force of
    :func:`vbi.identification.orchestrator.sample_forces`, which differs from it by O(h).
    """
    n_dof, n_axles = system.n_dof, vehicle.n_axles
    rows = np.zeros((n_axles, system.n_state))
    rows[:, system.force_slice] = -np.eye(n_axles)  # F = −g
    has_displacement = bool(np.all(vehicle.contact_damping == 0.0))
    if has_displacement:
        displacement = np.zeros((n_axles, system.n_state))
        displacement[:, :n_dof] = vehicle.contact_matrix.T  # Lᵀ y
        displacement[:, system.force_slice] = np.diag(1.0 / vehicle.contact_stiffness)  # + g/k
        rows = np.vstack([rows, displacement])
    return rows, has_displacement


def estimate(problem: Problem, lam: float) -> Estimate:
    """Method ``"smoother"`` of :data:`vbi.identification.registry.METHODS` (its contract).

    :func:`smooth` at one λ [(m/s²)² / N²]: the states, the standard deviations of the step
    forces and (undamped contacts) of the displacement under each wheel, from the rows of
    :func:`output_rows`, and ``info["noise_variance"]``, ``info["log_likelihood"]``.
    """
    outputs, has_displacement = output_rows(problem.system, problem.vehicle)
    solution = smooth(
        problem.system, problem.data, lam, initial_state=problem.initial_state,
        initial_force_known=problem.initial_force_known,
        noise_variance=problem.noise_variance, outputs=outputs,
    )
    std = np.asarray(solution.output_std)
    n_axles = problem.vehicle.n_axles
    return Estimate(
        states=np.asarray(solution.states),
        force_std=std[:, :n_axles],
        contact_displacement_std=std[:, n_axles:] if has_displacement else None,
        info={
            "noise_variance": float(solution.noise_variance),
            "log_likelihood": float(solution.log_likelihood),
        },
    )
