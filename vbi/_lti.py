"""Linear time-invariant (LTI) systems: discretisation and recursions that vbi uses everywhere.

One home for three operations that the inverse problem (:mod:`vbi.identification`) and the
IRI (:mod:`vbi.metrics.iri`) share:

* :func:`zero_order_hold`: the exact discrete model of ``ẋ = A x + B u`` with ``u`` held
  constant over each step, from one matrix exponential of a block matrix (Van Loan 1978);
* :func:`stationary_recursion`: ``x_{i+1} = A x_i + f_i`` with a constant ``A``, run mode by
  mode as scalar recursions (:func:`first_order_recursion`, vectorised in blocks);
* :func:`stepped_recursion`: the same recursion stepped directly, for many right-hand sides
  (one small matrix product a step for all of them);
* :func:`stepped_response`: the outputs of such a recursion, stepped directly, without the
  states;
* :func:`stationary_response`: the outputs ``y_i = C x_i`` of many such recursions (a grid of
  ``A``) driven through their own ``B`` by one shared input sequence, without the states;
* :func:`double_integrator`: the same recursion for the Jordan block ``[[I, h I], [0, I]]``
  of free rigid-body modes, by cumulative sums;

and :func:`converged`, the test that stops a Riccati recursion once it has become stationary.

Conventions. Time runs along axis 0 of every time series (``docs/architecture.md``); states are
the last axis. ``time_step`` is in seconds when ``A`` is in 1/s; any consistent unit works (the
IRI's golden car steps in seconds of travel at 80 km/h). A recursion's result holds
``x_1 .. x_n`` (the start ``x_0`` is not repeated).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from vbi.errors import SolverError

__all__ = [
    "converged",
    "double_integrator",
    "first_order_recursion",
    "stationary_recursion",
    "stationary_response",
    "stepped_recursion",
    "stepped_response",
    "zero_order_hold",
]

#: Largest condition number of an eigenvector matrix for the modal recursion; a worse
#: (nearly defective) matrix is stepped directly.
MAX_MODAL_CONDITION = 1e6
#: Bytes of work arrays of the modal recursion per group of batch entries (a few λ at a time
#: keeps the memory per sample small and the arrays near the caches).
_CHUNK_BYTES = 8 * 2**20
#: Bytes of the complex modal work array of :func:`stationary_response` per group of batch
#: entries (measured fastest at 4 MiB for 5 700 steps, against 1 and 64 MiB: fewer groups
#: save Python-level steps of :func:`first_order_recursion`, smaller ones stay in cache).
_RESPONSE_CHUNK_BYTES = 4 * 2**20
#: Steps per chunk of :func:`stepped_response` (200 right-hand sides of 12 states: 5 MB).
_STEPPED_CHUNK = 256


def zero_order_hold(
    state_matrix: np.ndarray, input_matrix: np.ndarray, time_step: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact discrete model of ``ẋ = A x + B u`` with ``u`` held over each step.

    ``x_{j+1} = Φ x_j + Γ u_j`` with ``Φ = e^{A h}`` and ``Γ = ∫_0^h e^{A s} ds B``, both read
    from one exponential (Van Loan 1978, IEEE TAC 23)::

        expm([[A, B], [0, 0]] h) = [[Φ, Γ], [0, I]]

    which is exact for any ``A``. It needs no ``A⁻¹``: the closed form ``Γ = A⁻¹ (Φ − I) B``
    fails for a singular ``A`` (free rigid-body modes) and loses digits to the cancellation in
    ``Φ − I`` when ``h`` is small against the time constants of ``A``.

    Parameters
    ----------
    state_matrix : ndarray, shape (n, n) [1/s]
        ``A``.
    input_matrix : ndarray, shape (n, m) [state unit / (input unit s)]
        ``B``.
    time_step : float [s]
        ``h``.

    Returns
    -------
    transition : ndarray, shape (n, n)
        ``Φ``.
    input_transition : ndarray, shape (n, m)
        ``Γ`` [state unit / input unit].
    """
    n, m = input_matrix.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = state_matrix
    block[:n, n:] = input_matrix
    exponential = scipy.linalg.expm(block * time_step)  # [[Φ, Γ], [0, I]]
    return exponential[:n, :n], exponential[:n, n:]


def white_noise_response(
    state_matrix: np.ndarray, noise_covariance: np.ndarray, time_step: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact discrete model of the SDE ``dx = A x dt + dη``, ``E[dη dηᵀ] = W dt``.

    ``x_{j+1} = Φ x_j + η_j``, ``η_j ~ N(0, Q_h)``, ``Φ = e^{A h}``,
    ``Q_h = ∫_0^h e^{A s} W e^{Aᵀ s} ds``, both from one exponential (Van Loan 1978)::

        expm([[−A, W], [0, Aᵀ]] h) = [[·, Φ⁻¹ Q_h], [0, Φᵀ]]

    ``Q_h`` is returned symmetrised (rounding).

    Parameters
    ----------
    state_matrix : ndarray, shape (n, n) [1/s]
        ``A``.
    noise_covariance : ndarray, shape (n, n) [state unit² / s]
        ``W`` (``B Bᵀ`` for unit white noise through ``B``).
    time_step : float [s]
        ``h``.

    Returns
    -------
    transition : ndarray, shape (n, n)
        ``Φ``.
    process : ndarray, shape (n, n) [state unit²]
        ``Q_h``.
    """
    n = state_matrix.shape[0]
    block = np.zeros((2 * n, 2 * n))
    block[:n, :n] = -state_matrix
    block[:n, n:] = noise_covariance
    block[n:, n:] = state_matrix.T
    exponential = scipy.linalg.expm(block * time_step)
    transition = exponential[n:, n:].T
    process = transition @ exponential[:n, n:]
    return transition, 0.5 * (process + process.T)


def first_order_recursion(
    multiplier: np.ndarray, forcing: np.ndarray, start: np.ndarray, axis: int = 0
) -> np.ndarray:
    """``ω_{i+1} = μ ω_i + f_i`` for i = 0 .. n−1, element by element, in blocks.

    The steps are cut into blocks of ``B ≈ √n`` steps. Within block ``b``, whose state before
    its first step is ``c_b``, ``ω_{bB+t+1} = μ^{t+1} c_b + ℓ_{b,t}``, where the local solution
    ``ℓ_{b,t} = μ ℓ_{b,t−1} + f_{bB+t}`` (``ℓ_{b,−1} = 0``) runs for all blocks at once; the
    block starts follow ``c_{b+1} = μ^B c_b + ℓ_{b,B−1}`` (``c_0 = ω_0``), and ``μ^{t+1} c_b``
    is added for all blocks at once. That is about ``3√n`` vectorised steps instead of ``n``
    scalar ones, with the same ``O(n)`` arithmetic; the work array holds step ``t`` of every
    block contiguously. It equals direct stepping to rounding for ``|μ| <= 1``.

    Parameters
    ----------
    multiplier : ndarray
        ``μ`` (real or complex), broadcastable to ``forcing`` without its time axis.
    forcing : ndarray, time along ``axis``
        ``f_i``.
    start : ndarray
        ``ω_0``, broadcastable like ``multiplier``.
    axis : int
        The time axis of ``forcing`` and of the result.

    Returns
    -------
    ndarray, shape of ``forcing``
        ``ω_1 .. ω_n``.
    """
    axis = axis % forcing.ndim
    forcing = np.moveaxis(forcing, axis, 0)
    n_steps, rest = forcing.shape[0], forcing.shape[1:]
    dtype = np.result_type(multiplier, forcing, start)
    mu = np.broadcast_to(multiplier, rest)
    block = max(1, int(np.sqrt(n_steps)))
    n_blocks = -(-n_steps // block)
    full = (n_blocks - 1) * block  # steps in the complete blocks before the last one
    local = np.empty((block, n_blocks, *rest), dtype=dtype)  # [t, b]: step bB + t
    local[:, :-1] = np.swapaxes(forcing[:full].reshape(n_blocks - 1, block, *rest), 0, 1)
    local[: n_steps - full, -1] = forcing[full:]
    local[n_steps - full :, -1] = 0.0
    for t in range(1, block):  # ℓ_{b,t} = μ ℓ_{b,t−1} + f_{bB+t}, all blocks at once
        local[t] += mu * local[t - 1]
    powers = np.cumprod(np.broadcast_to(mu, (block, *rest)), axis=0)  # μ^1 .. μ^B
    carry = np.empty((n_blocks, *rest), dtype=dtype)  # c_b, the state before block b
    carry[0] = start
    for b in range(n_blocks - 1):  # c_{b+1} = μ^B c_b + ℓ_{b,B−1}
        carry[b + 1] = local[-1, b] + powers[-1] * carry[b]
    for t in range(block):  # ω_{bB+t+1} = ℓ_{b,t} + μ^{t+1} c_b, all blocks at once
        local[t] += powers[t] * carry
    result = np.swapaxes(local, 0, 1).reshape(n_blocks * block, *rest)[:n_steps]
    return np.moveaxis(result, 0, axis)


def stationary_recursion(
    matrix: np.ndarray,
    forcing: np.ndarray,
    start: np.ndarray,
    output: np.ndarray | None = None,
) -> np.ndarray:
    """``x_{i+1} = A x_i + f_i`` for i = 0 .. n−1 with one constant ``A`` per batch entry.

    Each ``A`` is balanced and diagonalised, ``A = E Λ E⁻¹``; every mode is then a scalar
    first-order recursion ``ω_{i+1} = μ ω_i + (E⁻¹ f)_i``, run for all batch entries, modes and
    right-hand sides at once by :func:`first_order_recursion`, and ``x = E ω``. A batch entry
    whose eigenvector matrix is worse conditioned than :data:`MAX_MODAL_CONDITION` (a nearly
    defective ``A``) is stepped directly instead. The result equals direct stepping to
    rounding times the condition number of ``E`` (below 1e3 after balancing for the closed
    loops of the identification and for the golden car).

    Parameters
    ----------
    matrix : ndarray, shape (n_batch, n, n)
        ``A`` for each batch entry (e.g. each λ of a grid).
    forcing : ndarray, shape (n_steps, n_batch, ..., n)
        ``f_i``; any axes between the batch axis and the state are independent right-hand
        sides.
    start : ndarray, shape (n_batch, ..., n)
        ``x_0``.
    output : ndarray, shape (n_out, n), optional
        ``C``: return ``y_i = C x_i`` instead of the states (cheaper when ``n_out < n``).

    Returns
    -------
    ndarray, shape of ``forcing`` (last axis n_out with ``output``)
        ``x_1 .. x_n`` (or ``y_1 .. y_n``).
    """
    n_batch, n = matrix.shape[0], matrix.shape[-1]
    n_steps = forcing.shape[0]
    forcing_rhs = forcing.reshape(n_steps, n_batch, -1, n)  # (n_steps, n_batch, n_rhs, n)
    start_rhs = start.reshape(n_batch, -1, n)
    balanced, scale = np.empty_like(matrix), np.empty((n_batch, n))
    for index, A in enumerate(matrix):
        balanced[index], (scale[index], _) = scipy.linalg.matrix_balance(
            A, permute=False, separate=True
        )
    eigenvalues, vectors = np.linalg.eig(balanced)  # balanced = V Λ V⁻¹
    modal_ok = np.linalg.cond(vectors) <= MAX_MODAL_CONDITION
    n_out = n if output is None else output.shape[0]
    result = np.empty((*forcing_rhs.shape[:-1], n_out))
    if modal_ok.any():
        ok = np.flatnonzero(modal_ok)
        mu = eigenvalues[ok].astype(complex)  # (n_ok, n)
        modes = scale[ok, :, None] * vectors[ok]  # E = D V (right eigenvectors of A)
        left = np.linalg.inv(vectors[ok]) / scale[ok, None, :]  # E⁻¹ = V⁻¹ D⁻¹
        # A is real: its complex modes come in conjugate pairs whose ω are conjugate, so only
        # the mode with Im μ > 0 of each pair counts, twice, in x = Re Σ w_m E_m ω_m (the
        # conjugates get w = 0 and are not filtered)
        weight = np.where(mu.imag > 0.0, 2.0, np.where(mu.imag == 0.0, 1.0, 0.0))
        n_rhs = forcing_rhs.shape[2]
        filtered = np.flatnonzero(weight.any(axis=0))  # modes kept by some batch entry
        n_kept = filtered.size
        left_t = np.swapaxes(left[:, filtered], 1, 2)  # (n_ok, n, n_kept)
        # The columns of E⁻¹ᵀ interleaved (Re, Im, Re, Im, ...): the real product f @ them is
        # the complex E⁻¹ f_i in place; the rows of (w E)ᵀ as (Re, −Im, ...): the real
        # product of ω (viewed as real) with them is x = Re E ω = Re ω Re Eᵀ − Im ω Im Eᵀ.
        interleaved = np.empty((ok.size, n, 2 * n_kept))
        interleaved[..., 0::2], interleaved[..., 1::2] = left_t.real, left_t.imag
        right = modes[:, :, filtered] * weight[:, None, filtered]  # w_m E_m, (n_ok, n, n_kept)
        if output is not None:
            right = output @ right  # y = C E ω
        right_t = np.swapaxes(right, 1, 2)  # (n_ok, n_kept, n_out)
        stacked = np.empty((ok.size, 2 * n_kept, n_out))
        stacked[:, 0::2], stacked[:, 1::2] = right_t.real, -right_t.imag
        modal_start = start_rhs[ok] @ left_t  # E⁻¹ x_0, shape (n_ok, n_rhs, n_kept)
        # A few batch entries at a time, batch axis first, contiguous operands (a strided
        # operand takes matmul's slow path): the work arrays stay within _CHUNK_BYTES
        per_entry = n_steps * n_rhs * (n + 2 * n_kept + n_out) * 8
        chunk = max(1, min(ok.size, _CHUNK_BYTES // max(per_entry, 1)))
        for first in range(0, ok.size, chunk):
            part = slice(first, first + chunk)
            entries = ok[part]
            f = np.ascontiguousarray(np.moveaxis(forcing_rhs[:, entries], 0, 1)).reshape(
                entries.size, n_steps * n_rhs, n)
            modal = (f @ interleaved[part]).view(complex)  # E⁻¹ f_i
            del f
            modal = first_order_recursion(  # time along axis 1
                mu[part, None][..., filtered],
                modal.reshape(entries.size, n_steps, n_rhs, n_kept),
                modal_start[part], axis=1,
            ).reshape(entries.size, n_steps * n_rhs, n_kept)
            x = modal.view(float) @ stacked[part]  # x = Re E ω
            del modal
            result[:, entries] = np.moveaxis(x.reshape(entries.size, n_steps, n_rhs, n_out),
                                             1, 0)
    for index in np.flatnonzero(~modal_ok):
        A, f, x = matrix[index], forcing_rhs[:, index], start_rhs[index]
        for i in range(n_steps):  # ill-conditioned modes: step the recursion directly
            x = x @ A.T + f[i]
            result[i, index] = x if output is None else x @ output.T
    return result.reshape(*forcing.shape[:-1], n_out)


def stepped_recursion(
    matrix: np.ndarray,
    forcing: np.ndarray,
    start: np.ndarray,
    input_matrix: np.ndarray | None = None,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """``x_{i+1} = A x_i + B f_i`` for i = 0 .. n−1, stepped directly for all right-hand sides.

    Two small matrix products a step for all right-hand sides (``x_i Aᵀ`` and ``f_i Bᵀ``).
    For a record of thousands of steps and hundreds of right-hand sides (the simulation
    smoother's draws) this is cheaper than the modal form of :func:`stationary_recursion`,
    whose cost is the traffic of its complex work arrays, and it needs no eigendecomposition
    (a defective ``A`` is fine); with ``B`` the forcing ``B f_i`` of every step is never
    stored.

    Parameters
    ----------
    matrix : ndarray, shape (n, n)
        ``A``.
    forcing : ndarray, shape (n_steps, ..., n_in)
        ``f_i``; the axes between the first and the last are independent right-hand sides.
    start : ndarray, broadcastable to ``forcing[0]`` with n states
        ``x_0``.
    input_matrix : ndarray, shape (n, n_in), optional
        ``B``; default the identity (``n_in = n``).
    out : ndarray, shape (n_steps, ..., n), optional
        Where to write the result (e.g. a slice of a larger array; any strides along the
        first axis).

    Returns
    -------
    ndarray, shape (n_steps, ..., n)
        ``x_1 .. x_n`` (``out`` if given).
    """
    transpose = np.ascontiguousarray(matrix.T)
    input_t = None if input_matrix is None else np.ascontiguousarray(input_matrix.T)
    n = matrix.shape[0]
    result = np.empty((*forcing.shape[:-1], n)) if out is None else out
    state = np.broadcast_to(start, result.shape[1:])
    for i in range(forcing.shape[0]):
        np.matmul(state, transpose, out=result[i])
        result[i] += forcing[i] if input_t is None else forcing[i] @ input_t
        state = result[i]
    return result


def stepped_response(
    matrix: np.ndarray,
    forcing: np.ndarray,
    start: np.ndarray,
    output: np.ndarray,
    input_matrix: np.ndarray | None = None,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Outputs ``y_i = C x_i`` of ``x_{i+1} = A x_i + B f_i`` (i = 0 .. n−1), stepped directly
    for all right-hand sides, without storing the states.

    As :func:`stepped_recursion`, but the steps run in chunks of :data:`_STEPPED_CHUNK`:
    the forcing ``B f_i`` of a chunk is one product and its outputs ``C x_i`` another, so
    that a step costs one small product (``x_i Aᵀ``) and only a chunk of states is held.
    The states are the same sums as :func:`stepped_recursion`'s (its products, grouped
    differently: equal to rounding).

    Parameters
    ----------
    matrix : ndarray, shape (n, n)
        ``A``.
    forcing : ndarray, shape (n_steps, ..., n_in)
        ``f_i``; the axes between the first and the last are independent right-hand sides.
    start : ndarray, broadcastable to ``forcing[0]`` with n states
        ``x_0``.
    output : ndarray, shape (n_out, n)
        ``C``.
    input_matrix : ndarray, shape (n, n_in), optional
        ``B``; default the identity (``n_in = n``).
    out : ndarray, shape (n_steps, ..., n_out), optional
        Where to write the result (any strides, e.g. a reversed view).

    Returns
    -------
    ndarray, shape (n_steps, ..., n_out)
        ``y_1 .. y_n`` (``out`` if given).
    """
    n_steps, rest = forcing.shape[0], forcing.shape[1:-1]
    n = matrix.shape[0]
    transpose = np.ascontiguousarray(matrix.T)
    output_t = np.ascontiguousarray(output.T)
    result = np.empty((n_steps, *rest, output.shape[0])) if out is None else out
    chunk = np.empty((min(_STEPPED_CHUNK, n_steps), *rest, n))
    state = np.broadcast_to(start, (*rest, n))
    product = np.empty((*rest, n))
    for first in range(0, n_steps, _STEPPED_CHUNK):
        stop = min(first + _STEPPED_CHUNK, n_steps)
        states = chunk[: stop - first]
        states[...] = forcing[first:stop] if input_matrix is None else (
            np.reshape(forcing[first:stop], (-1, forcing.shape[-1])) @ input_matrix.T
        ).reshape(states.shape)
        for i in range(stop - first):  # x_{i+1} = x_i Aᵀ + (B f_i)
            np.matmul(state, transpose, out=product)
            states[i] += product
            state = states[i]
        result[first:stop] = (np.reshape(states, (-1, n)) @ output_t).reshape(
            *states.shape[:-1], output.shape[0])
        state = state.copy()  # the chunk buffer is reused
    return result


def stationary_response(
    matrix: np.ndarray,
    input_matrix: np.ndarray,
    inputs: np.ndarray,
    output: np.ndarray,
) -> np.ndarray:
    """Outputs of ``x_{i+1} = A_b x_i + B_b u_i``, ``x_0 = 0``, ``y_i = C_b x_i``, for a batch
    of systems ``b`` driven by one shared input sequence ``u``.

    As :func:`stationary_recursion` (balanced modal form, conjugate modes counted once), but
    the input enters each system's modes through ``E_b⁻¹ B_b`` (shape n × m_in) and leaves
    through ``C_b E_b`` (n_out × n): neither the states nor the forcing ``B_b u_i`` of every
    batch entry is formed, and all entries share each step of :func:`first_order_recursion`.
    Each entry's kept modes (``Im μ ≥ 0``) come first, so the work array holds at most the
    largest count of kept modes per entry. A nearly defective ``A_b`` (eigenvector condition
    above :data:`MAX_MODAL_CONDITION`) is stepped directly. The result equals direct stepping
    to rounding times the condition number of ``E_b``.

    Parameters
    ----------
    matrix : ndarray, shape (n_batch, n, n)
        ``A_b``.
    input_matrix : ndarray, shape (n_batch, n, m_in)
        ``B_b``.
    inputs : ndarray, shape (n_steps, m_in)
        ``u_0 .. u_{n_steps−1}``, the same for every batch entry.
    output : ndarray, shape (n_batch, n_out, n) or (n_out, n)
        ``C_b``.

    Returns
    -------
    ndarray, shape (n_steps, n_batch, n_out)
        ``y_1 .. y_{n_steps}``.
    """
    n_batch, n = matrix.shape[0], matrix.shape[-1]
    n_steps = inputs.shape[0]
    output = np.broadcast_to(output, (n_batch, *output.shape[-2:]))
    n_out = output.shape[1]
    balanced, scale = np.empty_like(matrix), np.empty((n_batch, n))
    for index, A in enumerate(matrix):
        balanced[index], (scale[index], _) = scipy.linalg.matrix_balance(
            A, permute=False, separate=True
        )
    eigenvalues, vectors = np.linalg.eig(balanced)  # balanced = V Λ V⁻¹
    modal_ok = np.linalg.cond(vectors) <= MAX_MODAL_CONDITION
    result = np.empty((n_steps, n_batch, n_out))
    ok = np.flatnonzero(modal_ok)
    if ok.size:
        mu = eigenvalues[ok].astype(complex)  # (n_ok, n)
        modes = scale[ok, :, None] * vectors[ok]  # E = D V
        left = np.linalg.inv(vectors[ok]) / scale[ok, None, :]  # E⁻¹ = V⁻¹ D⁻¹
        weight = np.where(mu.imag > 0.0, 2.0, np.where(mu.imag == 0.0, 1.0, 0.0))
        order = np.argsort(weight == 0.0, axis=1, kind="stable")  # kept modes first
        n_kept = int((weight > 0.0).sum(axis=1).max())
        order = order[:, :n_kept]
        mu = np.take_along_axis(mu, order, axis=1)
        weight = np.take_along_axis(weight, order, axis=1)
        mu = np.where(weight > 0.0, mu, 0.0)  # padding modes: ω stays 0
        # modal input E⁻¹ B as real columns (Re, Im, ...) of u @ them; output rows of
        # (w C E)ᵀ as (Re, −Im, ...): y = Re Σ w_m (C E)_m ω_m
        modal_input = np.take_along_axis(left, order[:, :, None], axis=1) @ input_matrix[ok]
        modal_input = np.swapaxes(modal_input, 1, 2)  # (n_ok, m_in, n_kept)
        interleaved = np.empty((ok.size, inputs.shape[1], 2 * n_kept))
        interleaved[..., 0::2], interleaved[..., 1::2] = modal_input.real, modal_input.imag
        right = output[ok] @ np.take_along_axis(modes, order[:, None, :], axis=2)
        right = right * weight[:, None, :]  # (n_ok, n_out, n_kept)
        right_t = np.swapaxes(right, 1, 2)
        stacked = np.empty((ok.size, 2 * n_kept, n_out))
        stacked[:, 0::2], stacked[:, 1::2] = right_t.real, -right_t.imag
        chunk = max(1, min(ok.size, _RESPONSE_CHUNK_BYTES // max(n_steps * n_kept * 16, 1)))
        for first in range(0, ok.size, chunk):
            part = slice(first, first + chunk)
            entries = ok[part]
            # time first and contiguous throughout: one product for the modal inputs of the
            # whole group, E⁻¹ B u_i of shape (n_steps, n_group, n_kept)
            columns = np.moveaxis(interleaved[part], 0, 1).reshape(inputs.shape[1], -1)
            modal = (inputs @ columns).reshape(n_steps, entries.size, 2 * n_kept).view(complex)
            modal = first_order_recursion(mu[part], modal, 0.0)
            result[:, entries] = np.einsum("jbk,bko->jbo", modal.view(float), stacked[part],
                                           optimize=True)
    for index in np.flatnonzero(~modal_ok):
        A_t, forcing = matrix[index].T, inputs @ input_matrix[index].T
        states = np.empty((n_steps, n))
        x = np.zeros(n)
        for i in range(n_steps):  # ill-conditioned modes: step the recursion directly
            x = x @ A_t + forcing[i]
            states[i] = x
        result[:, index] = states @ output[index].T
    return result


def double_integrator(
    transition: np.ndarray, forcing: np.ndarray, start: np.ndarray, time_step: float
) -> np.ndarray:
    """``u_{j+1} = J u_j + f_j`` for the Jordan block ``J = [[I, h I], [0, I]]``.

    ``u = {p, v}`` (``k`` positions, then ``k`` velocities): ``v_{j+1} = v_j + f_v,j`` and
    ``p_{j+1} = p_j + h v_j + f_p,j``, so the recursion is two cumulative sums. This is the
    discrete model of free rigid-body modes (no stiffness, no damping), whose eigenvalue 1 is
    defective and so has no modal form.

    Parameters
    ----------
    transition : ndarray, shape (2 k, 2 k)
        ``J``; checked against ``[[I, h I], [0, I]]`` to 1e-12.
    forcing : ndarray, shape (n_steps, ..., 2 k)
        ``f_j`` for j = 0 .. n_steps − 1.
    start : ndarray, shape (2 k,) or broadcastable to ``forcing[0]``
        ``u_0``.
    time_step : float [s]
        ``h``.

    Returns
    -------
    ndarray, shape (n_steps + 1, ...) + (2 k,)
        ``u_0 .. u_{n_steps}`` (the start included).

    Raises
    ------
    SolverError
        If ``transition`` is not the Jordan block of free rigid-body modes.
    """
    k = transition.shape[0] // 2
    jordan = np.eye(2 * k)
    jordan[:k, k:] = time_step * np.eye(k)
    if not np.allclose(transition, jordan, rtol=0.0, atol=1e-12):
        raise SolverError(
            "the rigid-body block of the transition matrix is not [[I, hI], [0, I]]; the "
            "vehicle's rigid-body modes are not free (check K_v and C_v)"
        )
    u = np.empty((forcing.shape[0] + 1, *forcing.shape[1:]))
    u[0] = start
    velocity = start[..., k:] + np.cumsum(forcing[..., k:], axis=0)  # v_1 .. v_n
    u[1:, ..., k:] = velocity
    previous_velocity = np.concatenate(
        [np.broadcast_to(start[..., k:], (1, *velocity.shape[1:])), velocity[:-1]]
    )  # v_0 .. v_{n−1}
    u[1:, ..., :k] = start[..., :k] + np.cumsum(
        time_step * previous_velocity + forcing[..., :k], axis=0
    )
    return u


def converged(new: np.ndarray, old: np.ndarray, tol: float) -> np.ndarray:
    """Whether a batch of symmetric matrices has stopped changing, entry by entry.

    ``|new_ab − old_ab| <= tol √(new_aa new_bb)`` for every entry: a relative test that does not
    depend on the units of the states (the Riccati recursions of the identification converge
    geometrically to a stationary solution; this decides when it has been reached).

    Parameters
    ----------
    new, old : ndarray, shape (n_batch, n, n)
    tol : float
        Relative tolerance.

    Returns
    -------
    ndarray of bool, shape (n_batch,)
    """
    diagonal = np.sqrt(np.abs(np.diagonal(new, axis1=1, axis2=2)))
    scale = diagonal[:, :, None] * diagonal[:, None, :]
    return np.all(np.abs(new - old) <= tol * scale, axis=(1, 2))
