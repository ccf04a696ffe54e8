"""Compiled loops of the shared-road prior: its covariance filter, smoothers and draws.

:mod:`vbi.identification.shared_road` runs a time-varying Kalman filter over a state of tens to
hundreds of entries (70 for the half-car at 22 m/s and 1 kHz with nodes 4 samples apart: the
Matérn model's 12, a delay line of 56, a bridge term of 2; 230 with a node a sample), most of
which is a delay line whose transition is a shift. In numpy each step is a dozen calls on
arrays of that size (the shift a copy of the whole covariance or of every draw's state): with
a node a sample the rule and the method of one identification cost 9–13 s on the default
record. The loops here step the same recursions:

* :func:`covariance_filter`: the covariance recursion of ``shared_road._run_filter`` (the gains,
  ``P_j Cᵀ F_j⁻¹``, ``F_j⁻¹``, the maps of the force rows and ``log det F_j``, with the same
  convergence tests at the same steps), the covariance held with its delay line in a ring
  buffer in both indices (the prediction changes only the rows and columns of ``x``, the new
  ``ζ_1`` and the bridge terms);
* :func:`innovations`: the mean filter of ``shared_road._innovations`` for a batch of records
  (the mean's or the draws' residuals), the delay line of the state held as a ring buffer (its
  shift moves the ring's head, not the entries);
* :func:`smoothed`: the backward ``r`` recursion and the fast state smoother of
  ``shared_road._smoothed_states`` (ring buffer backward; the forward pass on the Matérn
  model's states only: nothing of the delay line or the bridge term reaches them);
* :func:`force_variances`: the backward ``N_j`` recursion of ``shared_road._force_variances``
  over the filter's time-varying samples (those of the held filter are summed at once there);
* :func:`held_quadratics`: the forward recursions of ``shared_road._held_variances`` (the maps
  of each phase of a held filter propagated by ``L_j = T_j − K_j C_j``);
* :func:`simulate`: the unconditioned draws of the simulation smoother and their observations
  (``shared_road.posterior_draws``), from the same standard normals in the same order.

They keep the equations of the numpy path and differ from it by rounding only: products as
loops in their own order (``fastmath={"contract"}``: fused multiply-adds, no reassociation);
the prediction ``T P Tᵀ`` (and ``Tᵀ N T``) forms the rows it changes and mirrors them into
the columns, where numpy forms ``T (T P)ᵀ`` whole (the same for a symmetric matrix, but for
rounding), and the backward ``N_j`` is averaged with its transpose only on the entries whose
two sides are formed apart (numpy: every entry, every step); ``F_j`` is factorised by
Cholesky in both, a factorisation that fails being the loss of positive definiteness.
Dot products are avoided in the long loops: without reassociation a sum waits on its last
term, so the loops run independent sums innermost (a row of ``N`` times each gain column at
once, say). The tests compare both paths (``tests/test_shared_road.py``: measured up to 2.5e-9
of the states' scale on a record of 1 500 samples, the covariance recursion's rounding amplified
by the start's condition number).

The state is ordered as in :class:`~vbi.identification.shared_road.SharedRoadModel`: the Matérn
model's ``x`` (``n_x``), the delay line ``ζ_1 … ζ_L`` (its nodes), the rest (the bridge
terms, transition ``T_r``). In a ring buffer the delay line's logical entry ``i`` (0-based)
is held in slot ``(head + i) mod L``; the line shifts (the head moves) at the steps from the
samples ``j ≡ 0 (mod stride)`` and holds at the others (``shift``). Each kernel that reads
the filter's gains takes them at ``_held(j, steady, period)``: a converged filter holds a gain
of the model's period (1 at a constant speed with a node a sample, ``stride`` with nodes a
stride apart). The observation is passed as its fixed part (sensors,
and the relations on ``x`` and the bridge terms) and, per relation, the column of ``ζ_D`` and
``α`` at each sample (one row at a constant speed; one per sample at a varying one):
:func:`_step_support` forms each sample's rows on their support.

Selection as for the identification's other kernels: :func:`vbi.identification._kernels.enabled`
(the environment variable ``VBI_NUMBA``). numba is imported on the first call of
:func:`kernel`, never at ``import vbi``; the compiled code is cached (``cache=True``).
The kernels release the GIL (``nogil``): the rule's filters and the smoother's two
recursions run in threads (:mod:`vbi.identification._parallel`).
"""

from __future__ import annotations

import numpy as np

from vbi.identification import _kernels

__all__ = ["covariance_filter", "force_variances", "held_quadratics", "innovations", "kernel",
           "simulate", "smoothed"]

_KERNELS = ("covariance_filter", "innovations", "smoothed", "force_variances",
            "held_quadratics", "simulate")
_HELPERS = ("_support", "_fixed_support", "_step_support", "_held", "_slot", "_slots",
            "_changed", "_add_row_times",
            "_symmetrise_block", "_predict_rows", "_ring_predict", "_ring_predict_t",
            "_ring_predict_states",
            "_symmetrise", "_cholesky_inverse", "_grown")
kernel = _kernels.lazy_kernels(globals(), _HELPERS, _KERNELS)


def _support(matrix: np.ndarray) -> np.ndarray:
    """The columns of ``matrix`` with a nonzero entry."""
    n_rows, n_cols = matrix.shape
    count = 0
    flags = np.zeros(n_cols, dtype=np.bool_)
    for b in range(n_cols):
        for a in range(n_rows):
            if matrix[a, b] != 0.0:
                flags[b] = True
        if flags[b]:
            count += 1
    out = np.empty(count, dtype=np.int64)
    count = 0
    for b in range(n_cols):
        if flags[b]:
            out[count] = b
            count += 1
    return out


def _fixed_support(C: np.ndarray, relation_rows: np.ndarray, weights: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, int]:
    """Work arrays of :func:`_step_support`: the columns of the fixed part ``C`` with a nonzero
    entry, then room for the relations' taps on the delay line (``relation_rows.size`` rows
    of ``weights.shape[2]`` taps); ``C`` on them; and the number of fixed columns."""
    fixed = _support(C)
    columns = np.empty(fixed.size + relation_rows.size * weights.shape[2], dtype=np.int64)
    values = np.zeros((C.shape[0], columns.size))
    for e in range(fixed.size):
        columns[e] = fixed[e]
        for i in range(C.shape[0]):
            values[i, e] = C[i, fixed[e]]
    return columns, values, fixed.size


def _step_support(n_fixed: int, relation_rows: np.ndarray, relation_columns: np.ndarray,
                  weights: np.ndarray, j: int, columns: np.ndarray, values: np.ndarray) -> int:
    """The observation at sample ``j`` on its support: ``columns[:n_fixed]`` and
    ``values[:, :n_fixed]`` hold the fixed part (:func:`_fixed_support`); each relation's
    interpolation, ``−weights[c, r, t]`` on the delay-line column ``relation_columns[c, r] + t``
    (``c = j mod n_c``: one row, a constant delay and a node a sample; a row per phase
    ``j mod stride``; or one per sample), is added after them. Returns the support's size."""
    c = j % relation_columns.shape[0]
    size = n_fixed
    for e in range(n_fixed, columns.size):
        for i in range(values.shape[0]):
            values[i, e] = 0.0
    for r in range(relation_rows.size):
        for offset in range(weights.shape[2]):
            column = relation_columns[c, r] + offset
            weight = -weights[c, r, offset]
            at = -1
            for e in range(n_fixed, size):
                if columns[e] == column:
                    at = e
            if at < 0:
                at = size
                columns[at] = column
                size += 1
            values[relation_rows[r], at] += weight
    return size


def _held(j: int, steady: int, period: int) -> int:
    """The index of sample ``j``'s gains in a filter run held with period ``period`` from
    step ``steady`` on (``shared_road._Filtered.at``)."""
    return j if j <= steady else steady - (steady - j) % period


def _slot(index: int, n_x: int, n_delay: int, head: int) -> int:
    """Storage row of the logical state entry ``index`` with the delay line in a ring buffer
    whose head is ``head``."""
    if n_x <= index < n_x + n_delay:
        return n_x + (head + index - n_x) % n_delay
    return index


def _predict_rows(T_x: np.ndarray, t_row: np.ndarray, T_r: np.ndarray, n_delay: int,
                  source: np.ndarray, out: np.ndarray, shift: bool) -> None:
    """``out = T source`` (rows are states), the delay line shifted by copying (or, without
    ``shift``, held)."""
    n_x = T_x.shape[0]
    n_cols = source.shape[1]
    rest = n_x + n_delay
    n_r = T_r.shape[0]
    for a in range(n_x + 1 if shift else n_x):
        for b in range(n_cols):
            out[a, b] = 0.0
        for c in range(n_x):
            value = T_x[a, c] if a < n_x else t_row[c]
            if value != 0.0:
                for b in range(n_cols):
                    out[a, b] += value * source[c, b]
    if shift:
        for i in range(n_delay - 1):
            for b in range(n_cols):
                out[n_x + 1 + i, b] = source[n_x + i, b]
    else:
        for i in range(n_delay):
            for b in range(n_cols):
                out[n_x + i, b] = source[n_x + i, b]
    for a in range(n_r):
        for b in range(n_cols):
            out[rest + a, b] = 0.0
        for c in range(n_r):
            value = T_r[a, c]
            if value != 0.0:
                for b in range(n_cols):
                    out[rest + a, b] += value * source[rest + c, b]


def _cholesky_inverse(matrix: np.ndarray, size: int, factor: np.ndarray,
                      out: np.ndarray) -> float:
    """``out = A⁻¹`` of the leading ``size`` × ``size`` block of ``matrix`` by its Cholesky
    factor (``factor``: work of the same shape), returning ``log det A``, or NaN if ``A`` is
    not (numerically) positive definite."""
    log_det = 0.0
    for a in range(size):
        for b in range(a + 1):
            total = matrix[a, b]
            for c in range(b):
                total -= factor[a, c] * factor[b, c]
            if a == b:
                if not total > 0.0 or not np.isfinite(total):
                    return np.nan
                factor[a, a] = np.sqrt(total)
                log_det += 2.0 * np.log(factor[a, a])
            else:
                factor[a, b] = total / factor[b, b]
    for b in range(size):  # columns of L⁻¹ (lower), into out's upper triangle transposed
        for a in range(size):
            if a < b:
                out[a, b] = 0.0
                continue
            total = 1.0 if a == b else 0.0
            for c in range(b, a):
                total -= factor[a, c] * out[c, b]
            out[a, b] = total / factor[a, a]
    for a in range(size):  # A⁻¹ = L⁻ᵀ L⁻¹, upper triangle from the lower L⁻¹ in out
        for b in range(a, size):
            total = 0.0
            for c in range(b, size):
                total += out[c, a] * out[c, b]
            factor[a, b] = total
    for a in range(size):
        for b in range(a, size):
            out[a, b] = factor[a, b]
            out[b, a] = factor[a, b]
    return log_det


def _grown(array: np.ndarray, capacity: int) -> np.ndarray:
    """A copy of ``array`` (n_steps, a, b) with room for ``capacity`` steps."""
    out = np.empty((capacity, array.shape[1], array.shape[2]))
    for j in range(array.shape[0]):
        for a in range(array.shape[1]):
            for b in range(array.shape[2]):
                out[j, a, b] = array[j, a, b]
    return out


def _add_row_times(rows: np.ndarray, a: int, first: int, block: np.ndarray,
                   out: np.ndarray) -> None:
    """``out[b] += Σ_c rows[a, first + c] block[c, b]`` (``c`` ascending, ``b`` innermost):
    row ``a``'s entries from column ``first`` on times a block of the transition (or its
    transpose), the product of one changed row in :func:`_ring_predict` and
    :func:`_ring_predict_t`."""
    for c in range(block.shape[0]):
        value = rows[a, first + c]
        for b in range(block.shape[1]):
            out[b] += value * block[c, b]


def _ring_predict(T_x: np.ndarray, t_row: np.ndarray, T_r: np.ndarray, n_delay: int,
                  P: np.ndarray, head: int, rows: np.ndarray, T_xt: np.ndarray,
                  T_rt: np.ndarray, shift: bool) -> int:
    """``P ← T P Tᵀ`` in place for a symmetric ``P`` stored with the delay line in a ring
    buffer of head ``head``: only the rows and columns of ``x``, of the new ``ζ_1`` (the slot
    of the entry that leaves the line; none without ``shift``, the line held) and of the rest
    change. Those rows are ``T P Tᵀ``'s, the columns their mirror (the result symmetric);
    returns the new head. ``rows`` (n_x + 1 + n_r, n): work; ``T_xt``, ``T_rt``: ``T_xᵀ``
    and ``T_rᵀ``, contiguous."""
    n = P.shape[0]
    n_x = T_x.shape[0]
    rest = n_x + n_delay
    n_r = T_r.shape[0]
    if shift:
        head = head - 1 if head > 0 else n_delay - 1
    target = n_x + head
    n_changed = n_x + 1 + n_r
    for a in range(n_x + 1):  # rows of T P: x ← T_x x, ζ_1 ← t x, rest ← T_r rest
        if a == n_x and not shift:
            continue
        for b in range(n):
            rows[a, b] = 0.0
        for c in range(n_x):
            value = T_x[a, c] if a < n_x else t_row[c]
            if value != 0.0:
                for b in range(n):
                    rows[a, b] += value * P[c, b]
    for a in range(n_r):
        for b in range(n):
            rows[n_x + 1 + a, b] = 0.0
        for c in range(n_r):
            value = T_r[a, c]
            if value != 0.0:
                for b in range(n):
                    rows[n_x + 1 + a, b] += value * P[rest + c, b]
    for a in range(n_changed):  # times Tᵀ on their changed columns
        if a == n_x and not shift:
            continue
        x_part = np.zeros(n_x + 1)
        _add_row_times(rows, a, 0, T_xt, x_part)
        for c in range(n_x):
            x_part[n_x] += rows[a, c] * t_row[c]
        r_part = np.zeros(n_r)
        _add_row_times(rows, a, rest, T_rt, r_part)
        for b in range(n_x):
            rows[a, b] = x_part[b]
        if shift:
            rows[a, target] = x_part[n_x]
        for b in range(n_r):
            rows[a, rest + b] = r_part[b]
    for a in range(n_x):
        for b in range(n):
            P[a, b] = rows[a, b]
    if shift:
        for b in range(n):
            P[target, b] = rows[n_x, b]
    for a in range(n_r):
        for b in range(n):
            P[rest + a, b] = rows[n_x + 1 + a, b]
    for a in range(n):  # the columns: the rows' mirror
        for b in range(n_x):
            P[a, b] = rows[b, a]
        if shift:
            P[a, target] = rows[n_x, a]
        for b in range(n_r):
            P[a, rest + b] = rows[n_x + 1 + b, a]
    _symmetrise_block(P, _changed(n_x, n_r, rest, target, shift))
    return head


def _ring_predict_t(T_x: np.ndarray, t_row: np.ndarray, T_r: np.ndarray, n_delay: int,
                    N: np.ndarray, head: int, rows: np.ndarray, square: bool,
                    shift: bool) -> int:
    """``N ← Tᵀ N`` in place, or with ``square`` ``N ← Tᵀ N T`` for a symmetric ``N`` (its
    changed columns the mirror of its changed rows), in the ring storage of
    :func:`_ring_predict`: ``x ← T_xᵀ x + tᵀ ζ_1``, the line shifted up (the old ``ζ_1``'s
    slot becomes the last entry, 0), ``rest ← T_rᵀ rest``; without ``shift`` (the line held)
    ``x ← T_xᵀ x`` and the line unchanged. Returns the new head. ``rows`` (n_x + n_r,
    n_cols): work."""
    n, n_cols = N.shape
    n_x = T_x.shape[0]
    rest = n_x + n_delay
    n_r = T_r.shape[0]
    leaving = n_x + head
    for a in range(n_x):
        value = t_row[a] if shift else 0.0
        for b in range(n_cols):
            rows[a, b] = value * N[leaving, b]
    for c in range(n_x):
        for a in range(n_x):
            value = T_x[c, a]
            if value != 0.0:
                for b in range(n_cols):
                    rows[a, b] += value * N[c, b]
    for a in range(n_r):
        for b in range(n_cols):
            rows[n_x + a, b] = 0.0
    for c in range(n_r):
        for a in range(n_r):
            value = T_r[c, a]
            if value != 0.0:
                for b in range(n_cols):
                    rows[n_x + a, b] += value * N[rest + c, b]
    if square:
        for a in range(n_x + n_r):  # times T on their changed columns
            value = rows[a, leaving] if shift else 0.0
            x_part = np.empty(n_x)
            for b in range(n_x):
                x_part[b] = value * t_row[b]
            _add_row_times(rows, a, 0, T_x, x_part)
            r_part = np.zeros(n_r)
            _add_row_times(rows, a, rest, T_r, r_part)
            for b in range(n_x):
                rows[a, b] = x_part[b]
            if shift:
                rows[a, leaving] = 0.0
            for b in range(n_r):
                rows[a, rest + b] = r_part[b]
    for a in range(n_x):
        for b in range(n_cols):
            N[a, b] = rows[a, b]
    if shift:
        for b in range(n_cols):
            N[leaving, b] = 0.0
    for a in range(n_r):
        for b in range(n_cols):
            N[rest + a, b] = rows[n_x + a, b]
    if square:
        for a in range(n):  # the columns: the rows' mirror
            for b in range(n_x):
                N[a, b] = rows[b, a]
            if shift:
                N[a, leaving] = 0.0
            for b in range(n_r):
                N[a, rest + b] = rows[n_x + b, a]
        _symmetrise_block(N, _changed(n_x, n_r, rest, leaving, shift))
    if not shift:
        return head
    return head + 1 if head < n_delay - 1 else 0


def _changed(n_x: int, n_r: int, rest: int, slot: int, shift: bool) -> np.ndarray:
    """The storage rows a prediction changes: ``x``, the delay-line slot ``slot`` (with
    ``shift``), the rest."""
    line = 1 if shift else 0
    out = np.empty(n_x + line + n_r, dtype=np.int64)
    for a in range(n_x):
        out[a] = a
    if shift:
        out[n_x] = slot
    for a in range(n_r):
        out[n_x + line + a] = rest + a
    return out


def _symmetrise_block(matrix: np.ndarray, indices: np.ndarray) -> None:
    """``A ← (A + Aᵀ) / 2`` on the rows and columns ``indices`` (distinct) alone."""
    for e in range(indices.size):
        for f in range(e + 1, indices.size):
            a, b = indices[e], indices[f]
            mean = 0.5 * (matrix[a, b] + matrix[b, a])
            matrix[a, b] = mean
            matrix[b, a] = mean


def _ring_predict_states(T_x: np.ndarray, t_row: np.ndarray, T_r: np.ndarray, n_delay: int,
                         states: np.ndarray, head: int, work: np.ndarray, shift: bool) -> int:
    """``states ← T states`` in place for a batch of states (n, n_batch) with the delay line
    in a ring buffer of head ``head``: ``ζ_1 ← w_1`` into the slot of the entry that leaves
    the line (with ``shift``; without, the line held), ``x ← T_x x``, the rest ``← T_r``
    rest; returns the new head. ``work`` (max(n_x, n_r) + 1, n_batch)."""
    n_batch = states.shape[1]
    n_x = T_x.shape[0]
    rest = n_x + n_delay
    n_r = T_r.shape[0]
    if shift:
        head = head - 1 if head > 0 else n_delay - 1
        for b in range(n_batch):
            work[0, b] = 0.0
        for c in range(n_x):
            for b in range(n_batch):
                work[0, b] += t_row[c] * states[c, b]
        for b in range(n_batch):
            states[n_x + head, b] = work[0, b]
    for p in range(n_x):
        for b in range(n_batch):
            work[1 + p, b] = 0.0
        for c in range(n_x):
            value = T_x[p, c]
            if value != 0.0:
                for b in range(n_batch):
                    work[1 + p, b] += value * states[c, b]
    for p in range(n_x):
        for b in range(n_batch):
            states[p, b] = work[1 + p, b]
    for p in range(n_r):
        for b in range(n_batch):
            work[1 + p, b] = 0.0
        for c in range(n_r):
            value = T_r[p, c]
            if value != 0.0:
                for b in range(n_batch):
                    work[1 + p, b] += value * states[rest + c, b]
    for p in range(n_r):
        for b in range(n_batch):
            states[rest + p, b] = work[1 + p, b]
    return head


def _slots(n: int, n_x: int, n_delay: int, head: int, out: np.ndarray) -> None:
    """``out[a]``: the storage row of logical entry ``a`` (:func:`_slot`) for every ``a``."""
    for a in range(n):
        out[a] = _slot(a, n_x, n_delay, head)


def _symmetrise(matrix: np.ndarray) -> None:
    """``A ← (A + Aᵀ) / 2`` in place, by tiles (the transposed reads stay in the cache)."""
    n = matrix.shape[0]
    tile = 16
    for first_a in range(0, n, tile):
        for first_b in range(first_a, n, tile):
            for a in range(first_a, min(first_a + tile, n)):
                for b in range(max(first_b, a + 1), min(first_b + tile, n)):
                    mean = 0.5 * (matrix[a, b] + matrix[b, a])
                    matrix[a, b] = mean
                    matrix[b, a] = mean


def covariance_filter(T_x: np.ndarray, t_row: np.ndarray, T_r: np.ndarray, n_delay: int,
                      stride: int,
                      C: np.ndarray, relation_rows: np.ndarray, relation_columns: np.ndarray,
                      weights: np.ndarray, R: np.ndarray, starts: np.ndarray, Q: np.ndarray,
                      start: np.ndarray, rows: np.ndarray, n_samples: int, log_det_only: bool,
                      period: int, steady_tolerance: float, steady_steps: int,
                      log_det_tolerance: float, window: int, symmetrise_every: int):
    """The covariance recursion of ``shared_road._run_filter`` (see there; the same tests),
    ``P`` held with its delay line in a ring buffer (the gains and maps returned in the
    state's order).

    Parameters
    ----------
    T_x, t_row, T_r : ndarray
        The transition's blocks: ``T[:n_x, :n_x]``, the row ``T[n_x, :n_x]`` (``ζ_1 = w_1``)
        and the rest's block; the delay line is a shift at the steps from the samples
        ``j ≡ 0 (mod stride)``, held at the others.
    n_delay, stride : int
        ``L`` and the samples between the line's nodes.
    C : ndarray, shape (m, n)
        Observation rows but for the relations' delay-line entries.
    relation_rows, relation_columns, weights : ndarray
        The rows of ``C`` that are relations, and per row of the relation table (a sample,
        or a phase of the samples) the delay-line column of each one's first tap and its
        taps' weights (n_c, n_relations, n_taps) (:func:`_step_support`).
    R : ndarray, shape (m, m)
        Noise covariance.
    starts : ndarray of int, shape (m,)
        First sample of each row.
    Q, start : ndarray, shape (n, n)
        Process and start covariances (``Q`` zero on the delay line).
    rows : ndarray, shape (k, n)
        Rows whose maps ``P_j rowsᵀ`` are kept (zero on the delay line).
    n_samples, log_det_only, steady_tolerance, steady_steps, log_det_tolerance, window,
    symmetrise_every
        As in ``shared_road._run_filter`` and its constants.
    period : int
        The period of the gain a converged filter holds (``SharedRoadModel.period``; 0: the
        filter never holds): the gain is compared with that of ``period`` steps before.

    Returns
    -------
    gains, filtered : ndarray, shape (n_steps, n, m)
    inverse : ndarray, shape (n_steps, m, m)
    maps : ndarray, shape (n_steps, n, k)
    log_det : ndarray, shape (n_steps,)
        Empty gains, filtered, inverse and maps with ``log_det_only``.
    failed : int
        The sample at which ``F_j`` was not positive definite, or −1.
    """
    n = start.shape[0]
    m = C.shape[0]
    k = rows.shape[0]
    n_x = T_x.shape[0]
    n_r = T_r.shape[0]
    support, support_values, n_fixed = _fixed_support(C, relation_rows, weights)
    driven = _support(Q)
    row_support = _support(rows)
    P = np.empty((n, n))
    for a in range(n):
        for b in range(n):
            P[a, b] = start[a, b]
    T_xt = np.ascontiguousarray(T_x.T)
    T_rt = np.ascontiguousarray(T_r.T)
    work_rows = np.empty((n_x + 1 + n_r, n))
    slots = np.empty(n, dtype=np.int64)
    support_slots = np.empty(support.size, dtype=np.int64)
    PCt = np.empty((m, n))  # (P Cᵀ)ᵀ of the active rows in storage order, 0 on the others
    mapped = np.empty((k, n))
    G = np.empty((n, m))  # P Cᵀ F⁻¹ in the state's order
    G_stored = np.empty((n, m))  # and in storage order
    K = np.empty((n, m))
    factor = np.empty((m, m))
    F_small = np.empty((m, m))
    inverse_small = np.empty((m, m))
    F_inverse = np.empty((m, m))
    active = np.empty(m, dtype=np.int64)
    capacity = 0 if log_det_only else min(n_samples, 1024)
    gains = np.empty((capacity, n, m))
    filtered = np.empty((capacity, n, m))
    inverse = np.empty((capacity, m, m))
    maps = np.empty((capacity, n, k))
    log_det = np.empty(n_samples)
    quiet = 0
    n_steps = 0
    failed = -1
    head = 0
    for j in range(n_samples):
        _slots(n, n_x, n_delay, head, slots)
        n_s = _step_support(n_fixed, relation_rows, relation_columns, weights, j, support,
                            support_values)
        for e in range(n_s):
            support_slots[e] = slots[support[e]]
        n_active = 0
        for i in range(m):
            if starts[i] <= j:
                active[n_active] = i
                n_active += 1
        for i in range(m):  # C P (P symmetric): rows of P, independent sums innermost
            for a in range(n):
                PCt[i, a] = 0.0
            if starts[i] <= j:
                for e in range(n_s):
                    value = support_values[i, e]
                    if value != 0.0:
                        slot = support_slots[e]
                        for a in range(n):
                            PCt[i, a] += value * P[slot, a]
        for a in range(m):
            for b in range(m):
                F_inverse[a, b] = 0.0
        value = 0.0
        if n_active > 0:
            for p in range(n_active):
                for q in range(n_active):
                    total = 0.0
                    for e in range(n_s):
                        total += support_values[active[p], e] * PCt[active[q], support_slots[e]]
                    F_small[p, q] = total + R[active[p], active[q]]
            for p in range(n_active):  # symmetric part (LAPACK reads one triangle)
                for q in range(p):
                    F_small[p, q] = 0.5 * (F_small[p, q] + F_small[q, p])
            value = _cholesky_inverse(F_small, n_active, factor, inverse_small)
            if not np.isfinite(value):
                failed = j
                break
            for p in range(n_active):
                for q in range(n_active):
                    F_inverse[active[p], active[q]] = inverse_small[p, q]
        for a in range(n):  # P Cᵀ F⁻¹ in storage order, then in the state's
            for i in range(m):
                total = 0.0
                for q in range(m):
                    total += PCt[q, a] * F_inverse[q, i]
                G_stored[a, i] = total
        for a in range(n):
            for i in range(m):
                G[a, i] = G_stored[slots[a], i]
        log_det[j] = value
        steady = False
        if log_det_only:
            if (period > 0 and n_active == m and j + 1 >= 2 * window
                    and (j + 1) % window == 0):
                recent = 0.0
                earlier = 0.0
                for i in range(window):
                    recent += log_det[j - i]
                    earlier += log_det[j - window - i]
                steady = abs(recent / window - earlier / window) <= log_det_tolerance
            n_steps = j + 1
        else:
            _predict_rows(T_x, t_row, T_r, n_delay, G, K, j % stride == 0)
            if period > 0 and n_steps >= period and n_active == m:
                change = 0.0
                largest = 0.0
                for a in range(n):
                    for i in range(m):
                        change = max(change, abs(K[a, i] - gains[n_steps - period, a, i]))
                        largest = max(largest, abs(K[a, i]))
                quiet = quiet + 1 if change <= steady_tolerance * largest else 0
            steady = quiet >= steady_steps
            if n_steps == capacity:
                capacity = min(n_samples, 2 * capacity)
                gains = _grown(gains[:n_steps], capacity)
                filtered = _grown(filtered[:n_steps], capacity)
                inverse = _grown(inverse[:n_steps], capacity)
                maps = _grown(maps[:n_steps], capacity)
            for q in range(k):  # rows P (P symmetric), in storage order
                for a in range(n):
                    mapped[q, a] = 0.0
                for c in row_support:
                    value = rows[q, c]
                    slot = slots[c]
                    for a in range(n):
                        mapped[q, a] += value * P[slot, a]
            for a in range(n):
                slot = slots[a]
                for i in range(m):
                    gains[n_steps, a, i] = K[a, i]
                    filtered[n_steps, a, i] = G[a, i]
                for q in range(k):
                    maps[n_steps, a, q] = mapped[q, slot]
            for a in range(m):
                for b in range(m):
                    inverse[n_steps, a, b] = F_inverse[a, b]
            n_steps += 1
        if steady or j == n_samples - 1:
            break
        for a in range(n):  # P − (P Cᵀ F⁻¹)(P Cᵀ)ᵀ, in storage order
            for p in range(n_active):
                i = active[p]
                g = G_stored[a, i]
                if g != 0.0:
                    for b in range(n):
                        P[a, b] -= g * PCt[i, b]
        head = _ring_predict(T_x, t_row, T_r, n_delay, P, head, work_rows, T_xt, T_rt,
                             j % stride == 0)
        for a in driven:
            for b in driven:
                P[a, b] += Q[a, b]
        if j % symmetrise_every == 0:
            _symmetrise(P)
    if log_det_only:
        return gains, filtered, inverse, maps, log_det[:n_steps].copy(), failed
    return (gains[:n_steps].copy(), filtered[:n_steps].copy(), inverse[:n_steps].copy(),
            maps[:n_steps].copy(), log_det[:n_steps].copy(), failed)


def innovations(T_x: np.ndarray, t_row: np.ndarray, T_r: np.ndarray, n_delay: int,
                stride: int,
                C: np.ndarray, relation_rows: np.ndarray, relation_columns: np.ndarray,
                weights: np.ndarray, filtered: np.ndarray, steady: int, period: int,
                observed: np.ndarray) -> np.ndarray:
    """``v_j = o_j − C_j a_j`` with ``a_{j+1} = T (a_j + P_j C_jᵀ F_j⁻¹ v_j)`` from ``a_1 = 0``
    for each of a batch of records ``observed`` (n_samples, m, n_batch), the batch innermost.

    ``C``, ``relation_rows``, ``relation_columns``, ``weights``: the observation as
    :func:`covariance_filter` takes it; ``filtered`` (n_steps, n, m): ``P_j C_jᵀ F_j⁻¹``, held
    with period ``period`` from step ``steady`` on (:func:`_held`).
    """
    n_samples, m, n_batch = observed.shape
    n = filtered.shape[1]
    n_x = T_x.shape[0]
    n_r = T_r.shape[0]
    support, support_values, n_fixed = _fixed_support(C, relation_rows, weights)
    a = np.zeros((n, n_batch))
    new = np.empty((max(n_x, n_r) + 1, n_batch))
    v = np.empty((m, n_batch))
    out = np.empty((n_samples, m, n_batch))
    head = 0
    for j in range(n_samples):
        i = _held(j, steady, period)
        n_s = _step_support(n_fixed, relation_rows, relation_columns, weights, j, support,
                            support_values)
        for r in range(m):
            for b in range(n_batch):
                v[r, b] = observed[j, r, b]
            for e in range(n_s):
                value = support_values[r, e]
                if value != 0.0:
                    slot = _slot(support[e], n_x, n_delay, head)
                    for b in range(n_batch):
                        v[r, b] -= value * a[slot, b]
            for b in range(n_batch):
                out[j, r, b] = v[r, b]
        for row in range(n):
            slot = _slot(row, n_x, n_delay, head)
            for r in range(m):
                g = filtered[i, row, r]
                if g != 0.0:
                    for b in range(n_batch):
                        a[slot, b] += g * v[r, b]
        head = _ring_predict_states(T_x, t_row, T_r, n_delay, a, head, new, j % stride == 0)
    return out


def smoothed(T_x: np.ndarray, t_row: np.ndarray, T_r: np.ndarray, n_delay: int,
             stride: int, C: np.ndarray,
             relation_rows: np.ndarray, relation_columns: np.ndarray, weights: np.ndarray,
             gains: np.ndarray, inverse: np.ndarray, steady: int, period: int,
             innovations: np.ndarray,
             Q_x: np.ndarray, start_x: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Smoothed means of ``rows @ x`` (n_samples, k, n_batch) from the innovations
    (n_samples, m, n_batch) (the observation as :func:`covariance_filter` takes it): backward
    ``r_{j−1} = Tᵀ r_j + C_jᵀ (F_j⁻¹ v_j − K_jᵀ r_j)`` from
    ``r_N = 0`` (ring buffer), then ``x̂_1 = P_1 r_0``, ``x̂_{j+1} = T x̂_j + Q r_j`` on the
    Matérn model's states (``Q_x = Q[:n_x, :n_x]``, ``start_x = P_1[:n_x, :n_x]``; the start
    and process covariances are block diagonal, and nothing of the delay line or the rest
    reaches ``x``)."""
    n_samples, m, n_batch = innovations.shape
    n = gains.shape[1]
    n_x = T_x.shape[0]
    n_r = T_r.shape[0]
    k = rows.shape[0]
    support, support_values, n_fixed = _fixed_support(C, relation_rows, weights)
    keep = _support(Q_x)
    r = np.zeros((n, n_batch))
    new = np.empty((n_x, n_batch))
    work = np.empty((n_x + n_r, n_batch))
    u = np.empty((m, n_batch))
    kept = np.zeros((n_samples + 1, keep.size, n_batch))
    head = 0
    for j in range(n_samples - 1, -1, -1):
        i = _held(j, steady, period)
        for p in range(m):  # u = F⁻¹ v_j − Kᵀ r_j (one pass over r's rows)
            for b in range(n_batch):
                u[p, b] = 0.0
            for q in range(m):
                value = inverse[i, p, q]
                if value != 0.0:
                    for b in range(n_batch):
                        u[p, b] += value * innovations[j, q, b]
        for row in range(n):
            slot = _slot(row, n_x, n_delay, head)
            for p in range(m):
                g = gains[i, row, p]
                if g != 0.0:
                    for b in range(n_batch):
                        u[p, b] -= g * r[slot, b]
        # Tᵀ r: x ← T_xᵀ r_x + t_row r_ζ1, the line shifted up (its last entry 0)
        head = _ring_predict_t(T_x, t_row, T_r, n_delay, r, head, work, False,
                               j % stride == 0)
        n_s = _step_support(n_fixed, relation_rows, relation_columns, weights, j, support,
                            support_values)
        for e in range(n_s):  # + C_jᵀ u
            slot = _slot(support[e], n_x, n_delay, head)
            for p in range(m):
                value = support_values[p, e]
                if value != 0.0:
                    for b in range(n_batch):
                        r[slot, b] += value * u[p, b]
        for e in range(keep.size):
            for b in range(n_batch):
                kept[j, e, b] = r[keep[e], b]
    x = np.zeros((n_x, n_batch))
    for p in range(n_x):
        for c in range(n_x):
            value = start_x[p, c]
            if value != 0.0:
                for b in range(n_batch):
                    x[p, b] += value * r[c, b]
    out = np.empty((n_samples, k, n_batch))
    for j in range(n_samples):
        for q in range(k):
            for b in range(n_batch):
                out[j, q, b] = 0.0
            for c in range(n_x):
                value = rows[q, c]
                if value != 0.0:
                    for b in range(n_batch):
                        out[j, q, b] += value * x[c, b]
        for p in range(n_x):
            for b in range(n_batch):
                new[p, b] = 0.0
            for c in range(n_x):
                value = T_x[p, c]
                if value != 0.0:
                    for b in range(n_batch):
                        new[p, b] += value * x[c, b]
            for e in range(keep.size):
                value = Q_x[p, keep[e]]
                if value != 0.0:
                    for b in range(n_batch):
                        new[p, b] += value * kept[j + 1, e, b]
        for p in range(n_x):
            for b in range(n_batch):
                x[p, b] = new[p, b]
    return out


def force_variances(T_x: np.ndarray, t_row: np.ndarray, T_r: np.ndarray, n_delay: int,
                    stride: int,
                    C: np.ndarray, relation_rows: np.ndarray, relation_columns: np.ndarray,
                    weights: np.ndarray, gains: np.ndarray, inverse: np.ndarray, maps: np.ndarray,
                    steady: int, period: int, n_out: int, rows: np.ndarray,
                    N_start: np.ndarray) -> np.ndarray:
    """``Var A x_j = A P_j Aᵀ − (P_j Aᵀ)ᵀ N_{j−1} (P_j Aᵀ)`` of the samples ``j < n_out`` of
    ``shared_road._force_variances``: ``N_{j−1} = C_jᵀ F_j⁻¹ C_j + L_jᵀ N_j L_j`` back from
    ``N_start = N_{n_out−1}`` (``n_out = steady``: the held samples' recursion summed there;
    the gains held with period ``period`` from step ``steady`` on, :func:`_held`; the
    observation as :func:`covariance_filter` takes it), shape (n_out, k); ``N`` held with its
    delay line in a ring buffer (:func:`_ring_predict_t`)."""
    n = gains.shape[1]
    m = C.shape[0]
    k = rows.shape[0]
    n_x = T_x.shape[0]
    n_r = T_r.shape[0]
    support, support_values, n_fixed = _fixed_support(C, relation_rows, weights)
    n_s = support.size
    support_slots = np.empty(n_s, dtype=np.int64)
    slots = np.empty(n, dtype=np.int64)
    N = np.empty((n, n))
    for a in range(n):
        for b in range(n):
            N[a, b] = N_start[a, b]
    work_rows = np.empty((n_x + n_r, n))
    Kt = np.empty((m, n))  # K_jᵀ in storage order
    NK = np.empty((n, m))
    NKt = np.empty((m, n))
    W = np.empty((n, n_s))
    inner = np.empty((m, m))
    mapped = np.empty((k, n))
    NM = np.empty((k, n))
    out = np.empty((n_out, k))
    head = 0
    for j in range(n_out - 1, -1, -1):
        i = _held(j, steady, period)
        _slots(n, n_x, n_delay, head, slots)
        for a in range(n):
            for p in range(m):
                Kt[p, slots[a]] = gains[i, a, p]
        for p in range(m):  # (N K)ᵀ = Kᵀ N (N symmetric): one pass over N's rows
            for a in range(n):
                NKt[p, a] = 0.0
        for c in range(n):
            for p in range(m):
                value = Kt[p, c]
                if value != 0.0:
                    for a in range(n):
                        NKt[p, a] += value * N[c, a]
        for a in range(n):
            for p in range(m):
                NK[a, p] = NKt[p, a]
        for p in range(m):  # F⁻¹ + Kᵀ N K
            for q in range(m):
                total = inverse[i, p, q]
                for a in range(n):
                    total += Kt[p, a] * NK[a, q]
                inner[p, q] = total
        shift = j % stride == 0
        _ring_predict_t(T_x, t_row, T_r, n_delay, NK, head, work_rows, False, shift)
        head = _ring_predict_t(T_x, t_row, T_r, n_delay, N, head, work_rows, True, shift)
        n_s = _step_support(n_fixed, relation_rows, relation_columns, weights, j, support,
                            support_values)
        for e in range(n_s):
            support_slots[e] = _slot(support[e], n_x, n_delay, head)
        for a in range(n):  # W = Tᵀ N K C on the support's columns
            for e in range(n_s):
                total = 0.0
                for p in range(m):
                    total += NK[a, p] * support_values[p, e]
                W[a, e] = total
        for a in range(n):
            for e in range(n_s):
                N[a, support_slots[e]] -= W[a, e]
                N[support_slots[e], a] -= W[a, e]
        for e in range(n_s):
            for f in range(n_s):
                total = 0.0
                for p in range(m):
                    for q in range(m):
                        total += support_values[p, e] * inner[p, q] * support_values[q, f]
                N[support_slots[e], support_slots[f]] += total
        # symmetric but for rounding on the support's block (the two subtractions of W in
        # either order, Kᵀ N K): averaged there
        _symmetrise_block(N, support_slots[:n_s])
        _slots(n, n_x, n_delay, head, slots)
        for q in range(k):
            for a in range(n):
                mapped[q, slots[a]] = maps[i, a, q]
        for q in range(k):  # (P Aᵀ)ᵀ N: one pass over N's rows
            for b in range(n):
                NM[q, b] = 0.0
        for a in range(n):
            for q in range(k):
                value = mapped[q, a]
                if value != 0.0:
                    for b in range(n):
                        NM[q, b] += value * N[a, b]
        for q in range(k):
            total = 0.0
            for a in range(n):
                total += maps[i, a, q] * rows[q, a]
            for a in range(n):
                total -= mapped[q, a] * NM[q, a]
            out[j, q] = total
    return out


def held_quadratics(T_x: np.ndarray, t_row: np.ndarray, T_r: np.ndarray, n_delay: int,
                    stride: int, C: np.ndarray, relation_rows: np.ndarray,
                    relation_columns: np.ndarray, weights: np.ndarray, gains: np.ndarray,
                    inverse: np.ndarray, maps: np.ndarray, steady: int, period: int,
                    n_samples: int) -> np.ndarray:
    """The sequences ``q_t = |F_l^{−1/2} C_l u_t|²`` (per column of ``u``) of
    ``shared_road._held_variances``: for each of the first ``period`` held samples
    ``j_0 = steady + φ``, ``u_0 = P_{j_0} Aᵀ`` (``maps``, (n_steps, n, k)) and
    ``u_{t+1} = (T_l − K_l C_l) u_t`` for ``l = j_0 + t`` up to the record's end (gains held
    with period ``period``, :func:`_held`; the observation as :func:`covariance_filter`
    takes it), shape (n_phases, n_samples − steady, k) (a phase's sequence is shorter by
    ``φ``: the rest is 0); ``u`` in a ring buffer (:func:`_ring_predict_states`)."""
    n = gains.shape[1]
    m = C.shape[0]
    k = maps.shape[2]
    n_x = T_x.shape[0]
    n_r = T_r.shape[0]
    support, support_values, n_fixed = _fixed_support(C, relation_rows, weights)
    count = n_samples - steady
    n_phases = min(period, count)
    out = np.zeros((n_phases, count, k))
    u = np.empty((n, k))
    new = np.empty((max(n_x, n_r) + 1, k))
    v = np.empty((m, k))
    for phase in range(n_phases):
        first = steady + phase
        start = _held(first, steady, period)
        for a in range(n):
            for q in range(k):
                u[a, q] = maps[start, a, q]
        head = 0
        for t in range(n_samples - first):
            sample = first + t
            i = _held(sample, steady, period)
            n_s = _step_support(n_fixed, relation_rows, relation_columns, weights, sample,
                                support, support_values)
            for r in range(m):  # v = C u
                for q in range(k):
                    v[r, q] = 0.0
                for e in range(n_s):
                    value = support_values[r, e]
                    if value != 0.0:
                        slot = _slot(support[e], n_x, n_delay, head)
                        for q in range(k):
                            v[r, q] += value * u[slot, q]
            for q in range(k):  # vᵀ F⁻¹ v
                total = 0.0
                for r in range(m):
                    for c in range(m):
                        total += v[r, q] * inverse[i, r, c] * v[c, q]
                out[phase, t, q] = total
            head = _ring_predict_states(T_x, t_row, T_r, n_delay, u, head, new,
                                        sample % stride == 0)
            for a in range(n):  # − K v, K in the state's order
                slot = _slot(a, n_x, n_delay, head)
                for r in range(m):
                    g = gains[i, a, r]
                    if g != 0.0:
                        for q in range(k):
                            u[slot, q] -= g * v[r, q]
    return out


def simulate(T_x: np.ndarray, t_row: np.ndarray, T_r: np.ndarray, n_delay: int,
             stride: int, C: np.ndarray,
             relation_rows: np.ndarray, relation_columns: np.ndarray, weights: np.ndarray,
             noise_std: np.ndarray, rows: np.ndarray, driven: np.ndarray,
             process_root: np.ndarray, observed: np.ndarray, normals: np.ndarray,
             x: np.ndarray, head: int, residual: np.ndarray, plus: np.ndarray,
             first: int) -> int:
    """Steps the unconditioned draws ``x`` (n, n_batch; delay line in a ring buffer with head
    ``head``) over the samples ``first, first + 1, …`` of the record whose observations are
    ``observed`` (c, m), writing ``o_j − o⁺_j`` into ``residual`` (c, m, n_batch) and
    ``rows @ x⁺_j`` into ``plus`` (c, k, n_batch); the observation as
    :func:`covariance_filter` takes it; ``normals`` (c, m + n_driven, n_batch): the
    observation noise's and then the process noise's standard normals of each sample (the
    order of the numpy path's calls). Returns the new head."""
    n_samples, m = observed.shape
    n_batch = x.shape[1]
    n_x = T_x.shape[0]
    n_r = T_r.shape[0]
    k = rows.shape[0]
    support, support_values, n_fixed = _fixed_support(C, relation_rows, weights)
    new = np.empty((max(n_x, n_r) + 1, n_batch))
    for j in range(n_samples):
        n_s = _step_support(n_fixed, relation_rows, relation_columns, weights, first + j,
                            support, support_values)
        for p in range(m):
            for b in range(n_batch):
                new[0, b] = 0.0
            for e in range(n_s):
                value = support_values[p, e]
                if value != 0.0:
                    slot = _slot(support[e], n_x, n_delay, head)
                    for b in range(n_batch):
                        new[0, b] += value * x[slot, b]
            for b in range(n_batch):
                residual[j, p, b] = observed[j, p] - (new[0, b]
                                                      + noise_std[p] * normals[j, p, b])
        for q in range(k):
            for b in range(n_batch):
                plus[j, q, b] = 0.0
            for c in range(n_x):
                value = rows[q, c]
                if value != 0.0:
                    for b in range(n_batch):
                        plus[j, q, b] += value * x[c, b]
        head = _ring_predict_states(T_x, t_row, T_r, n_delay, x, head, new,
                                    (first + j) % stride == 0)
        for e in range(driven.size):
            for f in range(driven.size):
                value = process_root[e, f]
                if value != 0.0:
                    for b in range(n_batch):
                        x[driven[e], b] += value * normals[j, m + f, b]
    return head
