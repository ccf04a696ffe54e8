"""Compiled loop of the road and latent-force priors: the likelihood on a grid.

The prediction-error likelihood of :func:`vbi.identification.road.log_likelihoods` runs on a
grid of (model, λ) pairs (the Matérn rule: 13 corner frequencies × 41 λ, 533 stationary
filters over the record). In numpy it runs as one modal LTI response of all pairs
(:func:`vbi._lti.stationary_response`), whose cost is the memory traffic of its complex work
arrays; :func:`innovation_quadratics` steps every pair's filter directly, all pairs together
(the pair index innermost, so the loops vectorise), and returns ``Σ_j v_jᵀ F⁻¹ v_j`` with
``v_j = d_j − C a_j`` and ``a_{j+1} = L a_j + K d_j`` from ``a_1 = 0``.

(The simulation smoother of the posterior draws has no kernel: its 200 right-hand sides make
numpy's direct stepping, one small product for all draws a step, as fast as a compiled loop
over the draws, measured.)

The loop keeps the equations of the numpy path and differs from it by rounding only: direct
stepping instead of the modal form, sums in sample order, and fused multiply-adds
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

__all__ = ["innovation_quadratics", "kernel"]

_KERNELS = ("innovation_quadratics",)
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


