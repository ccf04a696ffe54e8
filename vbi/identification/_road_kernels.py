"""Compiled loops of the road and latent-force priors: likelihood and simulation smoother.

:mod:`vbi.identification.road` (and through it :mod:`~vbi.identification.latent`) spends its
time in two places: the prediction-error likelihood on a grid of (model, λ) pairs (the Matérn
rule: 13 corner frequencies × 41 λ) and the simulation smoother of the posterior draws (200
right-hand sides, each simulated, filtered and smoothed). In numpy both run as modal LTI
recursions (:mod:`vbi._lti`) over arrays of every pair or draw at once, whose cost is memory
traffic. The loops here step the same recursions directly, one pair or one draw at a time,
keeping a step's state in a few small arrays:

* :func:`innovation_quadratics`: ``Σ_j v_jᵀ F⁻¹ v_j`` with ``v_j = d_j − C a_j`` and
  ``a_{j+1} = L a_j + K d_j`` from ``a_1 = 0`` for each pair
  (:func:`vbi.identification.road.log_likelihoods`);
* :func:`draw_outputs`: ``R x⁺ + R x̂(d − d⁺)`` for each draw, the simulation smoother of
  :func:`vbi.identification.road.posterior_draws` with the same random numbers.

They keep the equations of the numpy path and differ from it by rounding only: direct stepping
instead of the modal form, sums in sample order, and fused multiply-adds
(``fastmath={"contract"}``, no reassociation). The tests compare both paths to 1e-10
(``tests/test_road_prior.py``, ``tests/test_latent_prior.py``).

Selection as for the identification's other kernels: :func:`vbi.identification._kernels.enabled`
(the environment variable ``VBI_NUMBA``). numba is imported on the first call of
:func:`kernel`, never at ``import vbi``; the compiled code is cached (``cache=True``).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["draw_outputs", "innovation_quadratics", "kernel"]

_KERNELS = ("innovation_quadratics", "draw_outputs")
_compiled: dict[str, Callable[..., Any]] = {}


def kernel(name: str) -> Callable[..., Any]:
    """The compiled kernel ``name`` (numba imported and the kernels compiled on first use)."""
    if not _compiled:
        numba = importlib.import_module("numba")
        for entry in _KERNELS:
            _compiled[entry] = numba.njit(cache=True, fastmath={"contract"})(globals()[entry])
    return _compiled[name]


def innovation_quadratics(closed: np.ndarray, gain: np.ndarray, observation: np.ndarray,
                          inverse: np.ndarray, data: np.ndarray) -> np.ndarray:
    """``Σ_j v_jᵀ F⁻¹ v_j`` of the stationary filter of each batch entry.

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
    quadratic = np.zeros(n_batch)
    state = np.zeros(n)
    following = np.zeros(n)
    innovation = np.zeros(m)
    for b in range(n_batch):
        for i in range(n):
            state[i] = 0.0  # a_1 = 0
        total = 0.0
        for j in range(n_samples):
            for i in range(m):  # v_j = d_j − C a_j
                value = data[j, i]
                for k in range(n):
                    value -= observation[b, i, k] * state[k]
                innovation[i] = value
            for i in range(m):  # v_jᵀ F⁻¹ v_j
                weighted = 0.0
                for k in range(m):
                    weighted += inverse[b, i, k] * innovation[k]
                total += innovation[i] * weighted
            if j + 1 < n_samples:  # a_{j+1} = L a_j + K d_j
                for i in range(n):
                    value = 0.0
                    for k in range(n):
                        value += closed[b, i, k] * state[k]
                    for k in range(m):
                        value += gain[b, i, k] * data[j, k]
                    following[i] = value
                for i in range(n):
                    state[i] = following[i]
        quadratic[b] = total
    return quadratic


def draw_outputs(forcing: np.ndarray, start: np.ndarray, noise: np.ndarray, data: np.ndarray,
                 transition: np.ndarray, rigid_transition: np.ndarray, coupling: np.ndarray,
                 observation_z: np.ndarray, observation_u: np.ndarray, rows_z: np.ndarray,
                 rows_u: np.ndarray, closed: np.ndarray, gain: np.ndarray, weight: np.ndarray,
                 predicted: np.ndarray, smoothed_input_u: np.ndarray) -> np.ndarray:
    """Posterior draws of ``R x``: the simulation smoother, one draw at a time.

    Per draw ``i``: simulate ``z⁺_{j+1} = T z⁺_j + Vᵀ η_j``,
    ``u⁺_{j+1} = T_u u⁺_j + Uᵀ Φ V z⁺_j + Uᵀ η_j`` from ``z⁺_1``, ``u⁺_1 = 0``;
    ``d⁺_j = C_z z⁺_j + C_u u⁺_j + e_j``;
    filter ``d − d⁺`` (``a_{j+1} = L a_j + K (d − d⁺)_j``), smooth
    (``r[j] = Cᵀ F⁻¹ v_j + Lᵀ r[j+1]``, ``ẑ_j = a_j + P r[j]``, ``û_{j+1} = T_u û_j +
    Uᵀ Φ V ẑ_j + (q v / σ²) Uᵀ Q_h V r[j+1]``) and return
    ``R_z (z⁺ + ẑ) + R_u (u⁺ + û)``.

    Parameters
    ----------
    forcing : ndarray, shape (n_samples − 1, n_draws, n_z + n_u)
        ``{Vᵀ η_j, Uᵀ η_j}``, the process noise in the coordinates ``(z, u)``.
    start : ndarray, shape (n_draws, n_z)
        ``z⁺_1``.
    noise : ndarray, shape (n_samples, n_draws, m)
        ``e_j`` (σ included).
    data : ndarray, shape (n_samples, m)
    transition : ndarray, shape (n_z, n_z)
        ``T = Vᵀ Φ V``.
    rigid_transition, coupling : ndarray, shape (n_u, n_u), (n_u, n_z)
        ``T_u = Uᵀ Φ U`` and ``Uᵀ Φ V``.
    observation_z, observation_u : ndarray, shape (m, n_z), (m, n_u)
        ``C V``, ``C U``.
    rows_z, rows_u : ndarray, shape (k, n_z), (k, n_u)
        ``R V``, ``R U``.
    closed, gain, weight, predicted : ndarray, shape (n_z, n_z), (n_z, m), (m, n_z), (n_z, n_z)
        ``L``, ``K``, ``F⁻¹ C``, ``P``.
    smoothed_input_u : ndarray, shape (n_u, n_z)
        ``(q v / σ²) Uᵀ Q_h V``.

    Returns
    -------
    ndarray, shape (n_draws, n_samples, k)
    """
    n_samples, n_draws, m = noise.shape
    n_z, n_u, n_k = transition.shape[0], rigid_transition.shape[0], rows_z.shape[0]
    draws = np.zeros((n_draws, n_samples, n_k))
    for i in range(n_draws):
        difference = np.zeros((n_samples, m))
        means = np.zeros((n_samples, n_z))  # a_j, then ẑ_j
        cumulants = np.zeros((n_samples, n_z))  # Cᵀ F⁻¹ v_j, then r[j]
        z = np.zeros(n_z)
        z_next = np.zeros(n_z)
        u = np.zeros(n_u)
        u_next = np.zeros(n_u)
        v = np.zeros(m)
        for p in range(n_z):
            z[p] = start[i, p]
        for j in range(n_samples):  # x⁺ and d − d⁺
            for p in range(n_k):
                value = 0.0
                for q in range(n_z):
                    value += rows_z[p, q] * z[q]
                for q in range(n_u):
                    value += rows_u[p, q] * u[q]
                draws[i, j, p] = value
            for p in range(m):
                value = 0.0
                for q in range(n_z):
                    value += observation_z[p, q] * z[q]
                for q in range(n_u):
                    value += observation_u[p, q] * u[q]
                difference[j, p] = data[j, p] - (value + noise[j, i, p])
            if j + 1 < n_samples:
                for p in range(n_z):
                    value = 0.0
                    for q in range(n_z):
                        value += transition[p, q] * z[q]
                    z_next[p] = value + forcing[j, i, p]
                for p in range(n_u):
                    value = 0.0
                    for q in range(n_u):
                        value += rigid_transition[p, q] * u[q]
                    for q in range(n_z):
                        value += coupling[p, q] * z[q]
                    u_next[p] = value + forcing[j, i, n_z + p]
                for p in range(n_z):
                    z[p] = z_next[p]
                for p in range(n_u):
                    u[p] = u_next[p]
        for p in range(n_z):  # filter of d − d⁺ from a_1 = 0
            z[p] = 0.0
        for j in range(n_samples):
            for p in range(m):
                value = difference[j, p]
                for q in range(n_z):
                    value -= observation_z[p, q] * z[q]
                v[p] = value
            for p in range(n_z):  # Cᵀ F⁻¹ v_j
                value = 0.0
                for q in range(m):
                    value += weight[q, p] * v[q]
                cumulants[j, p] = value
                means[j, p] = z[p]
            if j + 1 < n_samples:
                for p in range(n_z):
                    value = 0.0
                    for q in range(n_z):
                        value += closed[p, q] * z[q]
                    for q in range(m):
                        value += gain[p, q] * difference[j, q]
                    z_next[p] = value
                for p in range(n_z):
                    z[p] = z_next[p]
        for p in range(n_z):  # r[N] = 0; r[j] = Cᵀ F⁻¹ v_j + Lᵀ r[j+1]; ẑ_j = a_j + P r[j]
            z[p] = 0.0
        for j in range(n_samples - 1, -1, -1):
            for p in range(n_z):
                value = cumulants[j, p]
                for q in range(n_z):
                    value += closed[q, p] * z[q]
                z_next[p] = value
            for p in range(n_z):
                z[p] = z_next[p]
                cumulants[j, p] = z[p]
            for p in range(n_z):
                value = means[j, p]
                for q in range(n_z):
                    value += predicted[p, q] * z[q]
                means[j, p] = value
        for p in range(n_u):  # û from û_1 = 0, and R ẑ + R û added to the draw
            u[p] = 0.0
        for j in range(n_samples):
            for p in range(n_k):
                value = draws[i, j, p]
                for q in range(n_z):
                    value += rows_z[p, q] * means[j, q]
                for q in range(n_u):
                    value += rows_u[p, q] * u[q]
                draws[i, j, p] = value
            if j + 1 < n_samples:
                for p in range(n_u):
                    value = 0.0
                    for q in range(n_u):
                        value += rigid_transition[p, q] * u[q]
                    for q in range(n_z):
                        value += coupling[p, q] * means[j, q]
                        value += smoothed_input_u[p, q] * cumulants[j + 1, q]
                    u_next[p] = value
                for p in range(n_u):
                    u[p] = u_next[p]
    return draws
