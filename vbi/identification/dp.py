"""Dynamic programming solution of the regularised least-squares problem of Eq. (11).

Problem (paper Eq. 9 and 11, ``W = I``, ``B = λ I``)::

    minimise  Σ_{j=1..N} ‖d_j − Q X̂_j‖² + λ Σ_{j=1..N−1} ‖r_j‖²
    subject to X̂_{j+1} = T X̂_j + P r_j

over the increments ``r_j`` and the unknown part of ``X̂_1``. Bellman's principle (Trujillo 1978)
gives a quadratic cost-to-go ``V_j(X̂) = X̂ᵀ R_j X̂ + 2 X̂ᵀ s_j + const`` and the recurrences of
paper §2.3, swept backward once and forward once. Every sweep here runs for a whole grid of λ at
once: arrays carry a leading λ axis, so an L-curve costs about as much as one solution.

The gains ``R_j, K_j, H_j`` do not depend on the data and, the model being time invariant, they
converge backward from ``j = N`` to the stationary solution of the Riccati equation. Once every
entry of ``R_j`` has stopped changing to ``steady_tol`` relative to ``√(R_aa R_bb)`` (a test that
does not depend on the units of the states), the stationary gains are used for all earlier
steps; ``steady_tol=None`` runs the full recursion (the tests compare both). Each λ leaves the
batch as soon as its own gains have converged; the convergence is geometric, slower for larger
λ (for the half-car at 1000 Hz: 34 steps at λ = 10⁻⁶/m_total², 200 at 1/m_total², 860 at
10⁴/m_total², the top of the default grid). Rounding keeps
``R_j`` from settling below about 1e-11 relative, so a tighter ``steady_tol`` means the full
recursion. With stationary gains both sweeps are linear time-invariant recursions, run mode by
mode in compiled code (:func:`vbi._lti.stationary_recursion`), a few λ at a time
(:func:`vbi.identification.batching.lam_batches`: the work arrays stay within a fixed size, or
a fixed number of bytes per sample, whichever allows more λ); only the tail near ``j = N`` is
stepped, for all λ at once. Between the sweeps only ``k_j`` is kept, not the backward states.

The sweeps run on the observable part ``z`` of the state only (see
:class:`~vbi.identification.statespace.ObservableSplit`); the rigid-body part, which the
accelerations cannot see, is propagated afterwards from the initial state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vbi import _lti
from vbi.identification import _kernels, batching
from vbi.identification.registry import Estimate, Problem
from vbi.identification.statespace import (
    AugmentedStateSpace,
    observable_split,
    rigid_body_motion,
)

#: The convergence of the Riccati recursion is tested every this many steps.
_CHECK_EVERY = 4

@dataclass(frozen=True)
class DPSolution:
    """Solutions of Eq. (11) for a grid of λ.

    Attributes
    ----------
    lam : ndarray, shape (n_lam,) [(m/s²)² / N²]
        Regularisation parameters, ``B = λ I``.
    states : ndarray, shape (n_lam, n_samples, n_state) or None
        ``X̂_j = {y, ẏ, g}`` for every λ (None when not kept).
    increments : ndarray, shape (n_lam, n_samples − 1, n_forces) [N] or None
        ``r_j = g_{j+1} − g_j``.
    residual_norm : ndarray, shape (n_lam,) [m/s²]
        ``E_norm = √Σ ‖d_j − Q X̂_j‖²`` (Eq. 12).
    increment_norm : ndarray, shape (n_lam,) [N]
        ``F_norm = √Σ ‖r_j‖²`` (Eq. 13).
    steady_steps : int
        Number of early steps that used the stationary gains (0: full recursion).
    """

    lam: np.ndarray
    states: np.ndarray | None
    increments: np.ndarray | None
    residual_norm: np.ndarray
    increment_norm: np.ndarray
    steady_steps: int


def _gains(
    transition: np.ndarray,
    observation: np.ndarray,
    n_forces: int,
    lam: np.ndarray,
    n_steps: int,
    steady_tol: float | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Backward Riccati sweep for ``j = N−1 .. 1`` (data independent), all λ at once.

    Returns ``gain`` (n_tail, n_lam, n_f, n_z) and ``h_inverse`` (n_tail, n_lam, n_f, n_f) for
    the steps ``j = first .. N−1`` (in that order), ``R_1`` (n_lam, n_z, n_z) and ``first``; the
    steps before ``first`` take the stationary gains ``gain[0], h_inverse[0]``. A λ whose gains
    have converged leaves the batch and keeps its stationary gains for all earlier steps.
    """
    T, Q = transition, observation
    n_f, n_z, n_lam = n_forces, transition.shape[0], lam.size
    QtQ = Q.T @ Q
    active = np.arange(n_lam)  # λ still iterated
    R = np.broadcast_to(QtQ, (n_lam, n_z, n_z)).copy()  # R_N = QᵀWQ
    lam_identity = lam[:, None, None] * np.eye(n_f)  # B = λ I
    active_identity = lam_identity
    stationary_gain = np.empty((n_lam, n_f, n_z))
    stationary_h_inverse = np.empty((n_lam, n_f, n_f))
    first_R = np.empty((n_lam, n_z, n_z))
    history = []  # per step j = N−1 .. first: (active λ, K_j, H_j⁻¹)
    first = 0
    for j in range(n_steps - 2, -1, -1):
        H = active_identity + R[:, -n_f:, -n_f:]  # H_j = B + Pᵀ R_{j+1} P
        H_inv = np.linalg.inv(H)
        RT = R @ T  # R_{j+1} T
        K = H_inv @ RT[:, -n_f:, :]  # K_j = H_j⁻¹ Pᵀ R_{j+1} T
        R_new = QtQ + T.T @ (RT - R[:, :, -n_f:] @ K)  # R_j = QᵀWQ + Tᵀ R_{j+1} (T − P K_j)
        R_new = 0.5 * (R_new + np.swapaxes(R_new, 1, 2))  # symmetric in exact arithmetic
        history.append((active, K, H_inv))
        if steady_tol is not None and j % _CHECK_EVERY == 0:
            done = _lti.converged(R_new, R, steady_tol)
            if done.any():  # these λ have converged: stationary from here on
                stationary_gain[active[done]] = K[done]
                stationary_h_inverse[active[done]] = H_inv[done]
                first_R[active[done]] = R_new[done]
                active, R_new = active[~done], R_new[~done]
                active_identity = lam_identity[active]
                K, H_inv = K[~done], H_inv[~done]
        R = R_new
        if not active.size:
            first = j  # steps 0 .. j−1 use the (stationary) gains of step j
            break
    else:  # recursion run to j = 0 for the λ that remain
        stationary_gain[active], stationary_h_inverse[active] = K, H_inv
        first_R[active] = R
    n_tail = len(history)
    gain = np.broadcast_to(stationary_gain, (n_tail, *stationary_gain.shape)).copy()
    h_inverse = np.broadcast_to(stationary_h_inverse, (n_tail, *stationary_h_inverse.shape)).copy()
    for step, (indices, K, H_inv) in enumerate(reversed(history)):
        gain[step, indices], h_inverse[step, indices] = K, H_inv
    return gain, h_inverse, first_R, first


def _initial_state(
    R1: np.ndarray, s1: np.ndarray, known: np.ndarray | None, n_forces: int
) -> np.ndarray:
    """``z_1`` minimising ``zᵀ R_1 z + 2 zᵀ s_1`` over its unknown part, shape (n_lam, n_z)."""
    n_lam, n_z = s1.shape
    if known is None:  # all of z_1 unknown: R_1 z_1 = −s_1
        return np.linalg.solve(R1, -s1[..., None])[..., 0]
    if known.size == n_z:
        return np.broadcast_to(known, (n_lam, n_z)).copy()
    n_known = n_z - n_forces  # {y, ẏ} part known: R_gg g_1 = −(s_g + R_gX X_1)
    rhs = -(s1[:, n_known:] + R1[:, n_known:, :n_known] @ known)
    force = np.linalg.solve(R1[:, n_known:, n_known:], rhs[..., None])[..., 0]
    return np.concatenate([np.broadcast_to(known, (n_lam, n_known)), force], axis=1)


def solve(
    system: AugmentedStateSpace,
    data: np.ndarray,
    lam: np.ndarray,
    initial_state: np.ndarray | None = None,
    *,
    initial_force_known: bool = False,
    steady_tol: float | None = 1e-10,
    keep_states: bool = True,
) -> DPSolution:
    """Solve Eq. (11) by dynamic programming for every λ of a grid at once.

    Parameters
    ----------
    system : AugmentedStateSpace
        ``T, P, Q`` of Eq. (9).
    data : ndarray, shape (n_samples, n_sensors) [m/s²]
        Measurements ``d_j`` (at least 2 samples).
    lam : ndarray, shape (n_lam,) [(m/s²)² / N²]
        Regularisation parameters ``B = λ I`` (> 0; checked by the caller).
    initial_state : ndarray, shape (n_state,), optional
        ``X̂_1 = {y_1, ẏ_1, g_1}``. Its observable ``{y, ẏ}`` part is imposed and its rigid-body
        part starts the rigid-body propagation; ``g_1`` is imposed only with
        ``initial_force_known`` and otherwise optimised. None: the observable part of ``X̂_1``
        is optimised as well and the rigid-body part starts at zero.
    initial_force_known : bool
        Impose ``g_1`` from ``initial_state`` too.
    steady_tol : float or None
        Relative tolerance for switching to the stationary gains (module docstring); None runs
        the full recursion.
    keep_states : bool
        Keep the state and increment histories (else only the norms of Eq. 12–13).

    Returns
    -------
    DPSolution
    """
    split = observable_split(system)
    T, Q = split.transition, split.observation
    V, U = split.observable_basis, split.rigid_basis
    n_f = system.n_forces
    lam = np.asarray(lam, dtype=float).reshape(-1)
    if initial_state is None:
        known = None
        rigid_start = np.zeros(U.shape[1])
    else:
        known = V.T @ initial_state  # z_1 = Vᵀ X̂_1 (V, U orthonormal)
        known = known if initial_force_known else known[:-n_f]
        rigid_start = U.T @ initial_state  # u_1 = Uᵀ X̂_1
    sweeps = _compiled_sweeps if _kernels.enabled() else _numpy_sweeps
    residual_sq, increment_sq, z_all, first = sweeps(T, Q, n_f, lam, data, known, steady_tol,
                                                     keep_states)
    residual_norm = np.sqrt(residual_sq)  # Eq. (12)
    increment_norm = np.sqrt(increment_sq)  # Eq. (13)
    states = increments = None
    if keep_states:
        states = z_all @ V.T  # X̂ = V z + U u
        if U.shape[1]:
            states += rigid_body_motion(split, z_all, rigid_start, system.time_step) @ U.T
        states = np.swapaxes(states, 0, 1)
        increments = np.swapaxes(np.diff(z_all[..., -n_f:], axis=0), 0, 1)
    return DPSolution(
        lam=lam,
        states=states,
        increments=increments,
        residual_norm=residual_norm,
        increment_norm=increment_norm,
        steady_steps=first,
    )


def _numpy_sweeps(
    T: np.ndarray,
    Q: np.ndarray,
    n_f: int,
    lam: np.ndarray,
    data: np.ndarray,
    known: np.ndarray | None,
    steady_tol: float | None,
    keep_states: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, int]:
    """Gains, both sweeps and the squared norms of Eq. (12–13), vectorised over λ (numpy).

    Returns ``residual_sq``, ``increment_sq`` (n_lam,), the states ``z`` (n_samples, n_lam,
    n_z) or None (``keep_states`` False) and ``first``, the number of early steps that use
    the stationary gains.
    """
    n_z = T.shape[0]
    n_samples, n_sensors = data.shape
    n_lam = lam.size
    gain, h_inverse, R1, first = _gains(T, Q, n_f, lam, n_samples, steady_tol)
    closed_tail = T - _pad_rows(gain, n_z)  # T − P K_j, shape (n_tail, n_lam, n_z, n_z)
    closed = closed_tail[0]  # stationary
    weighted = data @ Q  # (QᵀW d_j)ᵀ, shape (n_samples, n_z)

    # backward sweep, s_N = −QᵀW d_N; s_j = −QᵀW d_j + (T − P K_j)ᵀ s_{j+1}: first the
    # time-varying gains near the end, for all λ (s_first .. s_N), ...
    s_tail = np.empty((n_samples - first, n_lam, n_z))
    s_tail[-1] = -weighted[-1]
    for j in range(n_samples - 2, first - 1, -1):
        s_tail[j - first] = (s_tail[j + 1 - first, :, None, :] @ closed_tail[j - first])[:, 0]
        s_tail[j - first] -= weighted[j]
    # k_j = H_j⁻¹ Pᵀ s_{j+1} for j = first .. N−1
    k_tail = (h_inverse @ s_tail[1:, :, -n_f:, None])[..., 0]

    # ... then, a few λ at a time (bounded memory), the stationary gains of the early steps,
    # the initial state and the forward sweep up to `first`
    residual_sq = np.zeros(n_lam)
    increment_sq = np.zeros(n_lam)
    z_first = np.empty((n_lam, n_z))
    z_all = np.empty((n_samples, n_lam, n_z)) if keep_states else None
    per_lam_sample = 8 * (4 * n_z + 2 * n_f + n_sensors)
    for batch in batching.lam_batches(n_lam, first + 1, per_lam_sample):
        z_first[batch] = _stationary_sweeps(
            closed[batch], h_inverse[0, batch], R1[batch], s_tail[0, batch], weighted, data,
            Q, known, first, residual_sq[batch], increment_sq[batch],
            None if z_all is None else z_all[: first + 1, batch],
        )
    # forward sweep over the time-varying tail, all λ: r_j = −K_j z_j − k_j,
    # z_{j+1} = T z_j + P r_j = (T − P K_j) z_j − P k_j
    z_tail = np.empty((n_samples - first, n_lam, n_z))  # z_first .. z_N
    z_tail[0] = z_first
    for j in range(first, n_samples - 1):
        z_tail[j + 1 - first] = (closed_tail[j - first] @ z_tail[j - first, :, :, None])[..., 0]
        z_tail[j + 1 - first, :, -n_f:] -= k_tail[j - first]
    residual = data[first + 1 :, None, :] - z_tail[1:] @ Q.T  # d_j − Q X̂_j (Q U = 0)
    residual_sq += np.einsum("jls,jls->l", residual, residual)
    r_tail = np.diff(z_tail[..., -n_f:], axis=0)  # r_j = g_{j+1} − g_j (Pᵀ T = [0, I])
    increment_sq += np.einsum("jlf,jlf->l", r_tail, r_tail)
    if keep_states:
        z_all[first + 1 :] = z_tail[1:]
    return residual_sq, increment_sq, z_all, first


def _compiled_sweeps(
    T: np.ndarray,
    Q: np.ndarray,
    n_f: int,
    lam: np.ndarray,
    data: np.ndarray,
    known: np.ndarray | None,
    steady_tol: float | None,
    keep_states: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, int]:
    """:func:`_numpy_sweeps` by the compiled kernel :func:`._kernels.dp_sweeps`, in blocks of λ."""
    n_z = T.shape[0]
    n_samples = data.shape[0]
    z_all = np.empty((n_samples if keep_states else 0, lam.size, n_z))
    n_known = -1 if known is None else known.size
    residual_sq, increment_sq, steady = _kernels.kernel("dp_sweeps")(
        np.ascontiguousarray(T), np.ascontiguousarray(Q),
        Q.T @ Q, data @ Q, np.ascontiguousarray(data), n_f, lam,
        np.zeros(0) if known is None else np.ascontiguousarray(known, dtype=float), n_known,
        -1.0 if steady_tol is None else float(steady_tol), _CHECK_EVERY, z_all,
    )
    return residual_sq, increment_sq, z_all if keep_states else None, int(steady.min())


def _stationary_sweeps(
    closed: np.ndarray,
    h_inverse: np.ndarray,
    R1: np.ndarray,
    s_first: np.ndarray,
    weighted: np.ndarray,
    data: np.ndarray,
    observation: np.ndarray,
    known: np.ndarray | None,
    first: int,
    residual_sq: np.ndarray,
    increment_sq: np.ndarray,
    z_out: np.ndarray | None,
) -> np.ndarray:
    """Both sweeps over the steps ``j < first`` (stationary gains) for a batch of λ.

    ``closed`` (n_b, n_z, n_z) is ``T − P K`` and ``h_inverse`` (n_b, n_f, n_f) ``H⁻¹`` of the
    stationary gains, ``R1`` (n_b, n_z, n_z) ``R_1`` and ``s_first`` (n_b, n_z) the backward
    state at ``first`` from the tail sweep. Adds the squared residuals of the samples
    ``0 .. first`` and the squared increments ``r_0 .. r_{first−1}`` to ``residual_sq`` and
    ``increment_sq`` (n_b,) in place, writes ``z_0 .. z_first`` to ``z_out`` (first + 1, n_b,
    n_z) when given, and returns ``z_first`` (n_b, n_z).
    """
    n_b, n_z = s_first.shape
    n_f = h_inverse.shape[-1]
    if first:  # s_j for j = first−1 .. 0: an LTI recursion, run backward
        forcing = np.broadcast_to(-weighted[first - 1 :: -1, None, :], (first, n_b, n_z))
        s = np.empty((first + 1, n_b, n_z))  # s_0 .. s_first
        s[first - 1 :: -1] = _lti.stationary_recursion(np.swapaxes(closed, 1, 2), forcing,
                                                      s_first)
        s[first] = s_first
        s_start = s[0]
        # k_j = H⁻¹ Pᵀ s_{j+1}, j = 0 .. first−1, as one product per λ; the forward forcing −P k_j
        forcing = np.zeros((first, n_b, n_z))
        forcing[..., -n_f:] = -np.swapaxes(
            np.swapaxes(s[1:, :, -n_f:], 0, 1) @ np.swapaxes(h_inverse, 1, 2), 0, 1)
        del s
    else:
        s_start = s_first
    z = np.empty((first + 1, n_b, n_z)) if z_out is None else z_out
    z[0] = _initial_state(R1, s_start, known, n_f)
    if first:  # forward sweep: z_{j+1} = (T − P K) z_j − P k_j
        z[1:] = _lti.stationary_recursion(closed, forcing, z[0])
        del forcing
    residual = data[: first + 1, None, :] - z @ observation.T  # d_j − Q X̂_j (Q U = 0)
    residual_sq += np.einsum("jls,jls->l", residual, residual)
    increments = np.diff(z[..., -n_f:], axis=0)
    increment_sq += np.einsum("jlf,jlf->l", increments, increments)
    return z[first].copy()


def estimate(problem: Problem, lam: float) -> Estimate:
    """Method ``"dp"`` of :data:`vbi.identification.registry.METHODS` (its contract).

    :func:`solve` at one λ [(m/s²)² / N²]: the states, no standard deviations, and
    ``info["steady_steps"]``.
    """
    solution = solve(problem.system, problem.data, np.array([lam]), problem.initial_state,
                     initial_force_known=problem.initial_force_known)
    return Estimate(states=solution.states[0], info={"steady_steps": solution.steady_steps})


def _pad_rows(gain: np.ndarray, n_z: int) -> np.ndarray:
    """``P K`` for stacked gains ``K`` (..., n_f, n_z): zero rows above ``K``."""
    padded = np.zeros((*gain.shape[:-2], n_z, n_z))
    padded[..., n_z - gain.shape[-2] :, :] = gain
    return padded
