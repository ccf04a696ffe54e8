"""Compiled loops of the road and latent-force priors: the likelihood on a grid and the draws.

:mod:`vbi.identification.road` (and through it :mod:`~vbi.identification.latent`) spends its
time in two places: the prediction-error likelihood on a grid of (model, λ) pairs (the Matérn
rule: 13 corner frequencies × 41 λ, 533 stationary filters over the record) and the
simulation smoother of the posterior draws (200 right-hand sides, each simulated, filtered
and smoothed). In numpy the first runs as one modal LTI response of all pairs
(:func:`vbi._lti.stationary_response`), whose cost is the memory traffic of its complex work
arrays, and the second steps all draws together (:func:`vbi._lti.stepped_recursion`), whose
cost is a few small products and their Python calls at every sample. The loops here step the
same recursions directly with the pair or draw index innermost (independent, contiguous sums:
they vectorise across the batch):

* :func:`innovation_quadratics`: ``Σ_j v_jᵀ F⁻¹ v_j`` with ``v_j = d_j − C a_j`` and
  ``a_{j+1} = L a_j + K d_j`` from ``a_1 = 0`` for each pair
  (:func:`vbi.identification.road.log_likelihoods`);
* :func:`draw_outputs`: ``R x⁺ + R x̂(d − d⁺)`` for each draw, the simulation smoother of
  :func:`vbi.identification.road.posterior_draws` from the same random numbers.

They keep the equations of the numpy path and differ from it by rounding only: direct
stepping instead of the modal form (the likelihood), sums in the order of the numpy path's
products, and fused multiply-adds (``fastmath={"contract"}``, no reassociation). The tests
compare both paths to 1e-10 (``tests/test_road_prior.py``, ``tests/test_latent_prior.py``).

Selection as for the identification's other kernels: :func:`vbi.identification._kernels.enabled`
(the environment variable ``VBI_NUMBA``). numba is imported on the first call of
:func:`kernel`, never at ``import vbi``; the compiled code is cached (``cache=True``).
The kernels release the GIL (``nogil``): the likelihood's pairs run in groups, one per
thread (:mod:`vbi.identification._parallel`).
"""

from __future__ import annotations

import numpy as np

from vbi.identification import _kernels

__all__ = ["DRAW_BLOCK", "draw_outputs", "innovation_quadratics", "kernel"]

_KERNELS = ("innovation_quadratics", "draw_outputs")
_HELPERS = ("_draw_block",)
#: Draws stepped together by :func:`draw_outputs`: a block's work arrays (a dozen rows of
#: 64 values each step) stay in the L1 cache; measured fastest of 8, 16, 32, 64, 100 and 200
#: on the default record (0.28 s against 0.49 s for all 200 draws at once, CPU, loaded).
DRAW_BLOCK = 64
kernel = _kernels.lazy_kernels(globals(), _HELPERS, _KERNELS)


def innovation_quadratics(closed: np.ndarray, gain: np.ndarray, observation: np.ndarray,
                          inverse: np.ndarray, data: np.ndarray) -> np.ndarray:
    """``Σ_j v_jᵀ F⁻¹ v_j`` of the stationary filter of each batch entry.

    All entries step together, the batch index innermost (contiguous, independent sums: the
    loops vectorise across the batch); each entry's sums run in the order of the numpy path.

    Parameters
    ----------
    closed : ndarray, shape (n_batch, n, n)
        ``L = T − K C``.
    gain : ndarray, shape (n_batch, n, m)
        ``K``.
    observation : ndarray, shape (n_batch, m, n)
        ``C``.
    inverse : ndarray, shape (n_batch, m, m)
        ``F⁻¹``.
    data : ndarray, shape (n_samples, m)
        ``d_j``, shared by all entries.

    Returns
    -------
    ndarray, shape (n_batch,)
    """
    n_batch, n = closed.shape[0], closed.shape[1]
    n_samples, m = data.shape
    closed_b = np.ascontiguousarray(closed.transpose(1, 2, 0))  # [i, k, b]
    gain_b = np.ascontiguousarray(gain.transpose(1, 2, 0))
    observation_b = np.ascontiguousarray(observation.transpose(1, 2, 0))
    inverse_b = np.ascontiguousarray(inverse.transpose(1, 2, 0))
    state = np.zeros((n, n_batch))  # a_1 = 0
    following = np.zeros((n, n_batch))
    innovation = np.zeros((m, n_batch))
    weighted = np.zeros(n_batch)
    total = np.zeros(n_batch)
    for j in range(n_samples):
        for i in range(m):  # v_j = d_j − C a_j
            for b in range(n_batch):
                innovation[i, b] = data[j, i]
            for k in range(n):
                for b in range(n_batch):
                    innovation[i, b] -= observation_b[i, k, b] * state[k, b]
        for i in range(m):  # v_jᵀ F⁻¹ v_j
            for b in range(n_batch):
                weighted[b] = 0.0
            for k in range(m):
                for b in range(n_batch):
                    weighted[b] += inverse_b[i, k, b] * innovation[k, b]
            for b in range(n_batch):
                total[b] += innovation[i, b] * weighted[b]
        if j + 1 < n_samples:  # a_{j+1} = L a_j + K d_j
            for i in range(n):
                for b in range(n_batch):
                    following[i, b] = 0.0
                for k in range(n):
                    for b in range(n_batch):
                        following[i, b] += closed_b[i, k, b] * state[k, b]
                for k in range(m):
                    for b in range(n_batch):
                        following[i, b] += gain_b[i, k, b] * data[j, k]
            for i in range(n):
                for b in range(n_batch):
                    state[i, b] = following[i, b]
    return total


def draw_outputs(normals: np.ndarray, start: np.ndarray, noise: np.ndarray, data: np.ndarray,
                 joint: np.ndarray, joint_input: np.ndarray, simulated_rows: np.ndarray,
                 closed: np.ndarray, gain: np.ndarray, observation: np.ndarray,
                 weight: np.ndarray, outputs: np.ndarray, outputs_p: np.ndarray,
                 smoothed_input_u: np.ndarray, rigid_transition: np.ndarray,
                 rows_u: np.ndarray) -> np.ndarray:
    """Posterior draws of ``R x`` (:func:`vbi.identification.road.posterior_draws`): the
    simulation smoother, :data:`DRAW_BLOCK` draws stepped together, the draw index innermost.

    With ``s = (z, u)``: simulate ``s⁺_{j+1} = J s⁺_j + B ξ_j`` from ``s⁺_1 = start``;
    ``[d⁺; R x⁺]_j = M s⁺_j`` (``+ e_j`` for ``d⁺``); filter ``e = d − d⁺``:
    ``v_j = e_j − C a_j``, ``a_{j+1} = L a_j + K e_j`` from ``a_1 = 0``; backwards
    ``r[j] = (F⁻¹ C)ᵀ v_j + Lᵀ r[j+1]`` and ``O ẑ_j = O a_j + (O P) r[j]`` (``O`` = the rows
    of ``R V`` then ``Uᵀ Φ V``); forwards ``û_{j+1} = T_u û_j + Uᵀ Φ V ẑ_j + S r[j+1]``;
    the draw is ``R x⁺_j + R V ẑ_j + R U û_j``. The same sums, in the same order, as the numpy
    path's products; a product term whose matrix entry is exactly zero is skipped (``J`` is
    nearly half zeros: its ``Vᵀ Φ U = 0`` block and the rigid block ``T_u``), which leaves
    every sum unchanged (a fused ``0 · x + t`` is ``t``).

    The draws are independent: each block of :data:`DRAW_BLOCK` runs the three passes
    (forwards, backwards, the rigid part) over the record on its own (:func:`_draw_block`),
    with work arrays small enough to stay in the fastest cache. The forward pass keeps
    ``O a_j`` (``n_k + n_u`` rows), not ``a_j`` (``n_z``), for the backward one.

    Parameters
    ----------
    normals : ndarray, shape (n_samples − 1, n_draws, n_state)
        ``ξ_j``.
    start : ndarray, shape (n_draws, n_state)
        ``s⁺_1``.
    noise : ndarray, shape (n_samples, n_draws, m)
        ``e_j`` (σ included).
    data : ndarray, shape (n_samples, m)
    joint, joint_input : ndarray, shape (n_state, n_state)
        ``J`` and ``B``.
    simulated_rows : ndarray, shape (m + k, n_state)
        ``M = [C; R] [V, U]``.
    closed, gain, observation, weight : ndarray, shape (n_z, n_z), (n_z, m), (m, n_z), (m, n_z)
        ``L``, ``K``, ``C V``, ``F⁻¹ C``.
    outputs, outputs_p : ndarray, shape (k + n_u, n_z)
        ``O`` and ``O P``.
    smoothed_input_u, rigid_transition, rows_u : ndarray, shape (n_u, n_z), (n_u, n_u), (k, n_u)
        ``S = (q v / σ²) Uᵀ Q_h V``, ``T_u``, ``R U``.

    Returns
    -------
    ndarray, shape (n_samples, k, n_draws)
    """
    n_samples, n_draws, m = noise.shape
    draws = np.empty((n_samples, simulated_rows.shape[0] - m, n_draws))
    for first in range(0, n_draws, DRAW_BLOCK):
        _draw_block(normals, start, noise, data, joint, joint_input, simulated_rows, closed,
                    gain, observation, weight, outputs, outputs_p, smoothed_input_u,
                    rigid_transition, rows_u, draws, first, min(first + DRAW_BLOCK, n_draws))
    return draws


def _draw_block(normals: np.ndarray, start: np.ndarray, noise: np.ndarray, data: np.ndarray,
                joint: np.ndarray, joint_input: np.ndarray, simulated_rows: np.ndarray,
                closed: np.ndarray, gain: np.ndarray, observation: np.ndarray,
                weight: np.ndarray, outputs: np.ndarray, outputs_p: np.ndarray,
                smoothed_input_u: np.ndarray, rigid_transition: np.ndarray, rows_u: np.ndarray,
                draws: np.ndarray, first: int, stop: int) -> None:
    """Draws ``first .. stop − 1`` of :func:`draw_outputs` into ``draws[:, :, first:stop]``
    (arguments as there)."""
    n_samples, m = data.shape
    nb = stop - first
    n_state, n_z = joint.shape[0], closed.shape[0]
    n_k = simulated_rows.shape[0] - m
    n_o = outputs.shape[0]
    n_u = n_o - n_k
    smoothed = np.empty((n_samples, n_o, nb))  # O a_j, then O a_j + (O P) r[j]
    innovations = np.empty((n_samples, m, nb))  # v_j
    increments = np.empty((n_samples, n_u, nb))  # Uᵀ Φ V ẑ_j + S r[j+1]
    state = np.empty((n_state, nb))
    state_next = np.empty((n_state, nb))
    normal = np.empty((n_state, nb))
    mean = np.zeros((n_z, nb))  # a_1 = 0, later r[j]
    mean_next = np.empty((n_z, nb))
    difference = np.empty((m, nb))
    simulated = np.empty((m + n_k, nb))
    total = np.empty(nb)
    for p in range(n_state):
        for d in range(nb):
            state[p, d] = start[first + d, p]
    for j in range(n_samples):  # x⁺, d − d⁺ and the filter of d − d⁺
        for o in range(m + n_k):
            for d in range(nb):
                simulated[o, d] = 0.0
            for q in range(n_state):
                c = simulated_rows[o, q]
                if c != 0.0:
                    for d in range(nb):
                        simulated[o, d] += c * state[q, d]
        for o in range(m):
            for d in range(nb):
                difference[o, d] = data[j, o] - (simulated[o, d] + noise[j, first + d, o])
        for o in range(n_k):
            for d in range(nb):
                draws[j, o, first + d] = simulated[m + o, d]
        for o in range(m):  # v_j = e_j − C a_j
            for d in range(nb):
                total[d] = 0.0
            for q in range(n_z):
                c = observation[o, q]
                if c != 0.0:
                    for d in range(nb):
                        total[d] += c * mean[q, d]
            for d in range(nb):
                innovations[j, o, d] = difference[o, d] - total[d]
        for o in range(n_o):  # O a_j
            for d in range(nb):
                total[d] = 0.0
            for q in range(n_z):
                c = outputs[o, q]
                if c != 0.0:
                    for d in range(nb):
                        total[d] += c * mean[q, d]
            for d in range(nb):
                smoothed[j, o, d] = total[d]
        if j + 1 < n_samples:
            for d in range(nb):  # ξ_j, draw index innermost
                for q in range(n_state):
                    normal[q, d] = normals[j, first + d, q]
            for p in range(n_state):  # s⁺_{j+1} = J s⁺_j + B ξ_j
                for d in range(nb):
                    state_next[p, d] = 0.0
                for q in range(n_state):
                    c = joint[p, q]
                    if c != 0.0:
                        for d in range(nb):
                            state_next[p, d] += c * state[q, d]
                for q in range(n_state):
                    c = joint_input[p, q]
                    if c != 0.0:
                        for d in range(nb):
                            state_next[p, d] += c * normal[q, d]
            for p in range(n_state):
                for d in range(nb):
                    state[p, d] = state_next[p, d]
            for p in range(n_z):  # a_{j+1} = L a_j + K e_j
                for d in range(nb):
                    mean_next[p, d] = 0.0
                for q in range(n_z):
                    c = closed[p, q]
                    if c != 0.0:
                        for d in range(nb):
                            mean_next[p, d] += c * mean[q, d]
                for q in range(m):
                    c = gain[p, q]
                    if c != 0.0:
                        for d in range(nb):
                            mean_next[p, d] += c * difference[q, d]
            for p in range(n_z):
                for d in range(nb):
                    mean[p, d] = mean_next[p, d]
    for p in range(n_z):  # r[N] = 0, then backwards
        for d in range(nb):
            mean[p, d] = 0.0
    for j in range(n_samples - 1, -1, -1):
        for o in range(n_u):  # S r[j+1] (r[N] = 0)
            for d in range(nb):
                total[d] = 0.0
            for q in range(n_z):
                c = smoothed_input_u[o, q]
                if c != 0.0:
                    for d in range(nb):
                        total[d] += c * mean[q, d]
            for d in range(nb):
                increments[j, o, d] = total[d]
        for p in range(n_z):  # r[j] = (F⁻¹ C)ᵀ v_j + Lᵀ r[j+1]
            for d in range(nb):
                mean_next[p, d] = 0.0
            for q in range(n_z):
                c = closed[q, p]
                if c != 0.0:
                    for d in range(nb):
                        mean_next[p, d] += c * mean[q, d]
            for q in range(m):
                c = weight[q, p]
                if c != 0.0:
                    for d in range(nb):
                        mean_next[p, d] += c * innovations[j, q, d]
        for p in range(n_z):
            for d in range(nb):
                mean[p, d] = mean_next[p, d]
        for o in range(n_o):  # O ẑ_j = O a_j + (O P) r[j]
            for d in range(nb):
                total[d] = smoothed[j, o, d]
            for q in range(n_z):
                c = outputs_p[o, q]
                if c != 0.0:
                    for d in range(nb):
                        total[d] += c * mean[q, d]
            if o < n_k:
                for d in range(nb):
                    draws[j, o, first + d] += total[d]
            else:
                for d in range(nb):
                    increments[j, o - n_k, d] += total[d]
    rigid = np.zeros((n_u, nb))  # û from û_1 = 0
    rigid_next = np.empty((n_u, nb))
    for j in range(n_samples):
        for o in range(n_k):
            for q in range(n_u):
                c = rows_u[o, q]
                if c != 0.0:
                    for d in range(nb):
                        draws[j, o, first + d] += c * rigid[q, d]
        if j + 1 < n_samples:
            for p in range(n_u):
                for d in range(nb):
                    rigid_next[p, d] = 0.0
                for q in range(n_u):
                    c = rigid_transition[p, q]
                    if c != 0.0:
                        for d in range(nb):
                            rigid_next[p, d] += c * rigid[q, d]
                for d in range(nb):
                    rigid_next[p, d] += increments[j, p, d]
            for p in range(n_u):
                for d in range(nb):
                    rigid[p, d] = rigid_next[p, d]
