"""Compiled loops of the identification (issue 18): the sequential recursions of DP and smoother.

The dynamic programming sweeps (:mod:`~vbi.identification.dp`) and the Kalman filter and
smoother (:mod:`~vbi.identification.smoother`) are recursions over the samples of a record with
matrices of the size of the observable state (6 × 6 for the half-car). In numpy each step is
a few calls on tiny arrays, so their cost is the per-call overhead, not the arithmetic; this
module holds the same recursions as plain loops, written once in the subset of Python and numpy
that numba compiles (``numba.njit(cache=True)``), and the modules above call them when
:func:`enabled` is true. Their numpy formulations stay as the reference and the path used
without numba; the tests compare both to 1e-10 (``tests/test_kernels.py``).

The loops keep the equations of the numpy path: the same association of the products, the
same symmetrisations, the same convergence tests at the same steps and the same choice of
which step's quantities become the stationary ones (one exception, the held information
matrix of a grid, below). They differ from it by rounding only: the
small products run as loops (compiled with ``fastmath={"contract"}``, which allows fused
multiply-adds, as BLAS uses, and no reassociation), the small inverses and the initial-state
solve by Gauss–Jordan and Gaussian elimination with partial pivoting instead of LAPACK, and
where numpy runs a stationary recursion mode by mode (:func:`vbi._lti.stationary_recursion`)
the loop steps it directly. Array assignments and LAPACK calls are avoided inside the kernels
because numba compiles them slowly (they tripled the compile time).

The smoother's kernels run a grid of λ with the λ axis innermost: the filter gains, the
information recursion, ``tr H`` and the means store their arrays with λ last and contiguous
(``(n_steps, n_z, n_z, n_λ)``), so that each small product is a loop over contiguous λ that
vectorises, instead of λ by λ; the gains are stepped for all λ at once, each λ stopping at
its own convergence and the steps running the λ still running. ``tr H`` is summed inside the
information recursion (no stored ``N_j`` on the grid). For the λ rules
(``smoother.grid_statistics``) two fused passes (:func:`grid_filter`, :func:`grid_smoother`)
keep only the innovations: the fit is formed from them (``d_j − Q ẑ_j = v_j − Q P_j r_{j−1}``)
instead of from stored means; they store the innovations λ last for every step and run λ
innermost throughout, the stationary steps (most of a record) with the stationary gains
gathered λ last once. The DP sweeps (:func:`dp_sweeps`) run the same way in blocks of
:data:`DP_BLOCK` λ, after each λ's Riccati recursion. The single-λ posterior covariance of
``smoother.smooth`` is formed sample by sample (:func:`posterior_covariance`). Exact zeros
of ``Q``, ``T`` and ``QᵀQ`` (the force columns and rows) are skipped in the products (adding
``0 · x`` changes nothing). Loops over the λ from a variable start (the lanes still running,
a batch's columns of the gains) take unsigned bounds and indices (``np.uintp``): numba wraps
negative indices, and with a signed start it cannot prove an index non-negative, so every
access is checked and the loop does not vectorise (measured on the default grid's loops: 3 to
4 times slower per multiply-add; ``filter_gains`` 12 ms against 18 ms).
Where these differ from the numpy path's association beyond rounding of the same sums: the
information matrix is formed as its upper triangle and mirrored (numpy averages the two
triangles), ``log det F_j`` comes from the elimination of the kernels (numpy: LAPACK's LU),
the time-varying steps' part of ``tr H`` from ``Q P_j`` (``tr((Q P_j) N (Q P_j)ᵀ)``, numpy:
``tr(P_j QᵀQ P_j N)``), and the fit from the innovations, as above; measured differences are
in the tests. On a grid whose information matrix converged backward (and is held down to the
filter's stationary step, as in numpy), the time-varying steps before it step ``N`` only for
the λ whose filter quantities still change there: for the others those steps are the
stationary recursion applied to its converged value, which numpy runs and which changes it
by rounding and by what is left of the convergence (the held value passed the convergence
test for every λ; the λ whose filter converges last are stepped throughout), so their ``N``
stays held (:func:`smoother_information`; measured against stepping it: ``tr H`` equal to
1e-16 relative on the default crossing and the lab vehicle).

Selection, by the environment variable ``VBI_NUMBA``: unset, compiled when numba is installed
(the ``fast`` extra), except inside :func:`numpy_unless_it_pays` for small work (one
``vbi run`` or ``vbi identify`` of a default-size record); ``0``, the numpy path always;
``1``, compiled, and an error if numba is missing. numba is imported on the first call of a
kernel, never at ``import vbi`` (its import costs about 0.5 s); the compiled code is cached
next to this file (or, when the package directory is not writable, in numba's user-wide
cache, or in ``NUMBA_CACHE_DIR``), so only the first process compiles (about 30 s of CPU on
the 2-core development machine) and later ones load it (about 0.7 s, 1.1 s with numba's
import).
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from vbi.errors import MissingDependencyError, ParameterError

__all__ = ["BREAK_EVEN_WORK", "ENVIRONMENT_VARIABLE", "compile_into", "enabled", "kernel",
           "lazy_kernels", "numpy_unless_it_pays"]

#: The environment variable that selects the path: "0" numpy, "1" compiled (numba required).
ENVIRONMENT_VARIABLE = "VBI_NUMBA"

#: Helpers first, kernels after: a compiled kernel may call only compiled helpers.
_HELPERS = ("_converged", "_matmul", "_matmul_nt", "_matmul_tn", "_copy", "_symmetrise",
            "_inverse", "_log_abs_det", "_solve", "_trace_product_last", "_covariance_products",
            "_row_product", "_backward_information", "_observed_traces")
_KERNELS = (
    "dp_sweeps",
    "filter_gains",
    "filter_means",
    "smoothed_means",
    "smoother_information",
    "grid_filter",
    "grid_smoother",
    "rigid_gain",
    "posterior_covariance",
)

#: Work (samples × λ values × prior models) of one identification below which loading the
#: compiled kernels costs a process more than they save: numba's import and the cache load
#: take about 1.1 s, and the compiled GCV saves about 2.7 µs per λ-sample (measured with
#: ``vbi run --no-plots`` on the idle development machine: 5 682 samples × 41 λ, numpy path
#: 2.39 s against 3.41 s compiled; 14 773 × 41, 5.40 s against 4.71 s).
BREAK_EVEN_WORK = 400_000
#: Set by :func:`numpy_unless_it_pays` for its block (None: :func:`enabled` decides alone).
_numpy_only: bool | None = None


def enabled() -> bool:
    """Whether the identification runs the compiled kernels (see the module docstring).

    Raises
    ------
    ParameterError
        If ``VBI_NUMBA`` is set to something other than ``0`` or ``1``.
    MissingDependencyError
        If ``VBI_NUMBA=1`` and numba is not installed.
    """
    setting = os.environ.get(ENVIRONMENT_VARIABLE, "").strip()
    if setting not in ("", "0", "1"):
        raise ParameterError(
            f"{ENVIRONMENT_VARIABLE} must be 0 (numpy path) or 1 (compiled path, needs numba), "
            f"got {setting!r}"
        )
    if setting == "0" or (setting == "" and _numpy_only):
        return False
    available = importlib.util.find_spec("numba") is not None
    if setting == "1" and not available:
        raise MissingDependencyError(
            f"{ENVIRONMENT_VARIABLE}=1 asks for the compiled identification kernels, but numba "
            "is not installed: pip install 'vbi[fast]' (or unset the variable for the numpy "
            "path)"
        )
    return available


@contextmanager
def numpy_unless_it_pays(work: int) -> Iterator[None]:
    """Run the block on the numpy path if its work is below :data:`BREAK_EVEN_WORK` and numba
    is not loaded yet (``VBI_NUMBA`` unset): for a process that runs one identification (one
    ``vbi run`` or ``vbi identify``), where numba's import and cache load would cost more than
    the compiled kernels save. Both paths give the same numbers to 1e-10.

    Parameters
    ----------
    work : int
        Samples × λ values × prior models of the identification(s) the block runs.
    """
    global _numpy_only
    previous = _numpy_only
    _numpy_only = work < BREAK_EVEN_WORK and "numba" not in sys.modules
    try:
        yield
    finally:
        _numpy_only = previous


def compile_into(compiled: dict[str, Callable[..., Any]], namespace: dict[str, Any],
                 helpers: tuple[str, ...], kernels: tuple[str, ...]) -> None:
    """Compile a module's kernels into ``compiled`` (numba imported here, on first use).

    ``helpers`` are rebound in ``namespace`` (the module's globals) first, so that the kernels
    compile against the compiled helpers; all with ``njit(cache=True, fastmath={"contract"},
    nogil=True)`` (fused multiply-adds, no reassociation: module docstring; the GIL released,
    so that threads run kernels at the same time: :mod:`vbi.identification._parallel`).
    """
    numba = importlib.import_module("numba")
    jit = numba.njit(cache=True, fastmath={"contract"}, nogil=True)
    for helper in helpers:
        namespace[helper] = jit(namespace[helper])
    for entry in kernels:
        compiled[entry] = jit(namespace[entry])


def lazy_kernels(namespace: dict[str, Any], helpers: tuple[str, ...],
                 kernels: tuple[str, ...]) -> Callable[[str], Callable[..., Any]]:
    """A kernel module's ``kernel(name)``: the compiled kernel ``name``, the module's
    ``kernels`` (and ``helpers``, in ``namespace``: its globals) compiled on the first call by
    :func:`compile_into`, so that numba is imported then and never at ``import vbi``; once,
    when threads ask at the same time (:mod:`vbi.identification._parallel`)."""
    compiled: dict[str, Callable[..., Any]] = {}
    lock = threading.Lock()

    def kernel(name: str) -> Callable[..., Any]:
        """The compiled kernel ``name`` (numba imported and the kernels compiled on first
        use)."""
        if not compiled:
            with lock:
                if not compiled:
                    built: dict[str, Callable[..., Any]] = {}
                    compile_into(built, namespace, helpers, kernels)
                    compiled.update(built)
        return compiled[name]

    return kernel


kernel = lazy_kernels(globals(), _HELPERS, _KERNELS)


def _converged(new: np.ndarray, old: np.ndarray, tol: float) -> bool:
    """:func:`vbi._lti.converged` for one matrix: ``|new − old| <= tol √(new_aa new_bb)``."""
    n = new.shape[0]
    for a in range(n):
        scale_a = np.sqrt(np.abs(new[a, a]))
        for b in range(n):
            if np.abs(new[a, b] - old[a, b]) > tol * (scale_a * np.sqrt(np.abs(new[b, b]))):
                return False
    return True


def _matmul(left: np.ndarray, right: np.ndarray, out: np.ndarray) -> None:
    """``out = A B``."""
    n_rows, n_inner = left.shape
    n_cols = right.shape[1]
    for a in range(n_rows):
        for b in range(n_cols):
            out[a, b] = 0.0
        for c in range(n_inner):
            value = left[a, c]
            for b in range(n_cols):
                out[a, b] += value * right[c, b]


def _matmul_nt(left: np.ndarray, right: np.ndarray, out: np.ndarray) -> None:
    """``out = A Bᵀ``."""
    n_rows, n_inner = left.shape
    n_cols = right.shape[0]
    for a in range(n_rows):
        for b in range(n_cols):
            total = 0.0
            for c in range(n_inner):
                total += left[a, c] * right[b, c]
            out[a, b] = total


def _matmul_tn(left: np.ndarray, right: np.ndarray, out: np.ndarray) -> None:
    """``out = Aᵀ B``."""
    n_inner, n_rows = left.shape
    n_cols = right.shape[1]
    for a in range(n_rows):
        for b in range(n_cols):
            out[a, b] = 0.0
    for c in range(n_inner):
        for a in range(n_rows):
            value = left[c, a]
            for b in range(n_cols):
                out[a, b] += value * right[c, b]


def _copy(source: np.ndarray, target: np.ndarray) -> None:
    """``target[...] = source`` for matrices, by loops (array assignments compile slowly)."""
    n_rows, n_cols = source.shape
    for a in range(n_rows):
        for b in range(n_cols):
            target[a, b] = source[a, b]


def _symmetrise(matrix: np.ndarray) -> None:
    """``A ← (A + Aᵀ) / 2`` in place."""
    n = matrix.shape[0]
    for a in range(n):
        for b in range(a + 1, n):
            mean = 0.5 * (matrix[a, b] + matrix[b, a])
            matrix[a, b] = mean
            matrix[b, a] = mean


def _inverse(matrix: np.ndarray, work: np.ndarray, out: np.ndarray) -> None:
    """``out = A⁻¹`` by Gauss–Jordan elimination with partial pivoting (``work``: n × n)."""
    n = matrix.shape[0]
    for a in range(n):
        for b in range(n):
            work[a, b] = matrix[a, b]
            out[a, b] = 1.0 if a == b else 0.0
    for column in range(n):
        pivot = column
        for a in range(column + 1, n):
            if np.abs(work[a, column]) > np.abs(work[pivot, column]):
                pivot = a
        if pivot != column:
            for b in range(n):
                work[column, b], work[pivot, b] = work[pivot, b], work[column, b]
                out[column, b], out[pivot, b] = out[pivot, b], out[column, b]
        scale = 1.0 / work[column, column]
        for b in range(n):
            work[column, b] *= scale
            out[column, b] *= scale
        for a in range(n):
            if a != column:
                factor = work[a, column]
                if factor != 0.0:
                    for b in range(n):
                        work[a, b] -= factor * work[column, b]
                        out[a, b] -= factor * out[column, b]


def _log_abs_det(matrix: np.ndarray, work: np.ndarray) -> float:
    """``log |det A|`` by Gaussian elimination with partial pivoting (as LAPACK's LU)."""
    n = matrix.shape[0]
    for a in range(n):
        for b in range(n):
            work[a, b] = matrix[a, b]
    total = 0.0
    for column in range(n):
        pivot = column
        for a in range(column + 1, n):
            if np.abs(work[a, column]) > np.abs(work[pivot, column]):
                pivot = a
        if pivot != column:
            for b in range(n):
                work[column, b], work[pivot, b] = work[pivot, b], work[column, b]
        total += np.log(np.abs(work[column, column]))
        for a in range(column + 1, n):
            factor = work[a, column] / work[column, column]
            for b in range(column + 1, n):
                work[a, b] -= factor * work[column, b]
    return total


def _solve(matrix: np.ndarray, rhs: np.ndarray, out: np.ndarray) -> None:
    """``out = A⁻¹ b`` by Gaussian elimination with partial pivoting (``A``, ``b`` overwritten)."""
    n = matrix.shape[0]
    for column in range(n):
        pivot = column
        for a in range(column + 1, n):
            if np.abs(matrix[a, column]) > np.abs(matrix[pivot, column]):
                pivot = a
        if pivot != column:
            for b in range(n):
                matrix[column, b], matrix[pivot, b] = matrix[pivot, b], matrix[column, b]
            rhs[column], rhs[pivot] = rhs[pivot], rhs[column]
        for a in range(column + 1, n):
            factor = matrix[a, column] / matrix[column, column]
            for b in range(column + 1, n):
                matrix[a, b] -= factor * matrix[column, b]
            rhs[a] -= factor * rhs[column]
    for a in range(n - 1, -1, -1):  # back substitution
        total = rhs[a]
        for b in range(a + 1, n):
            total -= matrix[a, b] * out[b]
        out[a] = total / matrix[a, a]


def _trace_product_last(left: np.ndarray, right: np.ndarray, out: np.ndarray,
                        stop: int) -> None:
    """``out[l] = tr(A_l B_l)`` for matrices stored λ last, (n, n, n_lam) each, the λ before
    ``stop``."""
    n = left.shape[0]
    for index in range(stop):
        out[index] = 0.0
    for a in range(n):
        for b in range(n):
            for index in range(stop):
                out[index] += left[a, b, index] * right[b, a, index]


def _covariance_products(qtq: np.ndarray, P: np.ndarray, PQ: np.ndarray, PQP: np.ndarray,
                         signal: np.ndarray) -> None:
    """``P QᵀQ``, ``(P QᵀQ) P`` and ``tr(QᵀQ P)`` for ``P`` stored λ last (n_z, n_z,
    n_lam)."""
    n_z, n_lam = P.shape[0], P.shape[2]
    for a in range(n_z):
        for b in range(n_z):
            for index in range(n_lam):
                PQ[a, b, index] = 0.0
            for c in range(n_z):
                q = qtq[c, b]
                if q == 0.0:  # an exact zero of Q or T adds nothing
                    continue
                for index in range(n_lam):
                    PQ[a, b, index] += P[a, c, index] * q
    for a in range(n_z):
        for b in range(n_z):
            for index in range(n_lam):
                PQP[a, b, index] = 0.0
        for c in range(n_z):
            for b in range(n_z):
                for index in range(n_lam):
                    PQP[a, b, index] += PQ[a, c, index] * P[c, b, index]
    for index in range(n_lam):
        signal[index] = 0.0
    for a in range(n_z):
        for b in range(n_z):
            q = qtq[a, b]
            if q == 0.0:  # an exact zero of Q or T adds nothing
                continue
            for index in range(n_lam):
                signal[index] += q * P[b, a, index]


def _row_product(matrix: np.ndarray, row: int, right: np.ndarray, out: np.ndarray,
                 start: np.uintp, end: np.uintp) -> None:
    """Row ``row`` of ``matrix @ right`` into ``out[row]``, ``right`` and ``out`` stored λ
    last ((n, k, n_lam) and (·, k, n_lam)), for the λ ``start .. end − 1``: the sum from its
    first nonzero term (assigned, no pass of zeros before it), zeros where the row has none."""
    terms = 0
    for e in range(matrix.shape[1]):
        q = matrix[row, e]
        if q == 0.0:  # an exact zero of Q or T adds nothing
            continue
        for b in range(right.shape[1]):
            if terms == 0:
                for lane in range(start, end):
                    out[row, b, lane] = q * right[e, b, lane]
            else:
                for lane in range(start, end):
                    out[row, b, lane] += q * right[e, b, lane]
        terms += 1
    if terms == 0:
        for b in range(right.shape[1]):
            for lane in range(start, end):
                out[row, b, lane] = 0.0


def _backward_information(observation: np.ndarray, weighted: np.ndarray,
                          propagated: np.ndarray, total: np.ndarray,
                          out: np.ndarray) -> None:
    """``r_{j−1} = Qᵀ w + Lᵀ r_j`` into ``out`` (n_z, n_lam) from ``w = F⁻¹ v`` (m, n_lam)
    and ``propagated = Lᵀ r_j`` (n_z, n_lam): each entry's sum over ``Q``'s column from its
    first nonzero term (assigned; ``total`` (n_lam,) the workspace), ``Lᵀ r_j`` alone where
    the column is zero (the same numbers, no pass of zeros)."""
    m, n_z = observation.shape
    n_lam = out.shape[1]
    for b in range(n_z):
        terms = 0
        for c in range(m):
            q = observation[c, b]
            if q == 0.0:  # an exact zero of Q or T adds nothing
                continue
            if terms == 0:
                for index in range(n_lam):
                    total[index] = weighted[c, index] * q
            else:
                for index in range(n_lam):
                    total[index] += weighted[c, index] * q
            terms += 1
        if terms == 0:
            for index in range(n_lam):
                out[b, index] = propagated[b, index]
        else:
            for index in range(n_lam):
                out[b, index] = total[index] + propagated[b, index]


def _observed_traces(observation: np.ndarray, QP: np.ndarray, N: np.ndarray, QPN: np.ndarray,
                     signal: np.ndarray, trace: np.ndarray, low: int) -> None:
    """``tr(QᵀQ P)`` and ``tr(P QᵀQ P N) = tr((Q P) N (Q P)ᵀ)`` from ``Q P`` (m, n_z, n_lam) and
    ``N`` (n_z, n_z, n_lam) stored λ last, for the λ from ``low`` on.

    Through ``Q P`` (``QPN``: n_z × n_lam workspace): about 90 multiply-adds per λ for the
    half-car against 350 through ``P QᵀQ P`` (:func:`_covariance_products`), for a ``P`` used
    once.
    """
    m, n_z = observation.shape
    start, end = np.uintp(low), np.uintp(QP.shape[2])  # unsigned: module docstring
    for index in range(start, end):
        signal[index] = 0.0
        trace[index] = 0.0
    for c in range(m):
        for b in range(n_z):  # tr(QᵀQ P) = Σ Q ∘ (Q P)
            q = observation[c, b]
            if q == 0.0:  # an exact zero of Q or T adds nothing
                continue
            for index in range(start, end):
                signal[index] += q * QP[c, b, index]
        for b in range(n_z):  # row c of (Q P) N, then its product with row c of Q P
            for index in range(start, end):
                QPN[b, index] = 0.0
            for a in range(n_z):
                for index in range(start, end):
                    QPN[b, index] += QP[c, a, index] * N[a, b, index]
            for index in range(start, end):
                trace[index] += QPN[b, index] * QP[c, b, index]


#: λ of :func:`dp_sweeps` whose sweeps are stepped together (lane innermost).
DP_BLOCK = 16


def dp_sweeps(
    transition: np.ndarray,
    observation: np.ndarray,
    qtq: np.ndarray,
    weighted: np.ndarray,
    data: np.ndarray,
    n_forces: int,
    lam: np.ndarray,
    known: np.ndarray,
    n_known: int,
    steady_tol: float,
    check_every: int,
    z_out: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Riccati recursion, both sweeps and the norms of Eq. (12–13) of ``dp.solve``, per λ.

    ``transition`` ``T`` (n_z, n_z), ``observation`` ``Q`` (m, n_z),
    ``qtq`` ``QᵀQ``, ``weighted`` ``d Q`` (n_samples, n_z), ``data`` (n_samples, m). The start:
    ``n_known`` −1 all of ``z_1`` optimised, ``n_z`` all known (``known``), else its first
    ``n_known`` entries known. ``steady_tol < 0``: the full recursion. ``z_out`` (n_samples,
    n_lam, n_z) receives the states when it has n_samples rows (else it is not touched).

    The λ run in blocks of :data:`DP_BLOCK`: the Riccati recursion λ by λ (each until its own
    ``R_j`` converges), its closed loops ``T − P K_j`` and ``H_j⁻¹`` recorded per λ and then
    laid out step by step with the λ last (each λ's stationary gains repeated after its own
    tail), and both sweeps for the whole block with the λ innermost (the products vectorise
    over λ, and the recursions of the block's λ interleave instead of waiting on one another).
    Each λ's arithmetic is that of its own recursion, in the same order, whatever its block.

    Returns ``residual_sq``, ``increment_sq`` (n_lam,) and, per λ, the step ``j`` whose gains
    hold for all earlier steps (0: none converged).
    """
    n_samples = data.shape[0]
    n_z = transition.shape[0]
    n_f = n_forces
    g = n_z - n_f  # the forces are the last n_f entries of z
    n_lam = lam.size
    n_sensors = data.shape[1]
    keep = z_out.shape[0] == n_samples
    residual_sq = np.zeros(n_lam)
    increment_sq = np.zeros(n_lam)
    steady = np.zeros(n_lam, dtype=np.int64)
    lanes = min(DP_BLOCK, n_lam)
    at_h = n_z * n_z  # offset of H_j⁻¹ in a recorded step, after T − P K_j
    capacity = min(n_samples - 1, 256)
    records = np.empty((lanes, capacity, n_z * n_z + n_f * n_f))  # per λ, steps N−1 downward
    closed = np.empty((capacity, n_z, n_z, lanes))  # the block's records, λ last
    h_inverses = np.empty((capacity, n_f, n_f, lanes))
    n_tail = np.empty(lanes, dtype=np.int64)
    R_first = np.empty((lanes, n_z, n_z))  # R_1 (stationary) per λ
    k_history = np.empty((n_samples - 1, n_f, lanes))  # k_j = H_j⁻¹ Pᵀ s_{j+1}
    s = np.empty((n_z, lanes))
    s_next = np.empty((n_z, lanes))
    z = np.empty((n_z, lanes))
    z_next = np.empty((n_z, lanes))
    total = np.empty(lanes)
    residual_total = np.empty(lanes)
    increment_total = np.empty(lanes)
    z_one = np.empty(n_z)
    R = np.empty((n_z, n_z))
    RT = np.empty((n_z, n_z))
    H = np.empty((n_f, n_f))
    H_inv = np.empty((n_f, n_f))
    work = np.empty((n_f, n_f))
    K = np.empty((n_f, n_z))
    M = np.empty((n_z, n_z))
    R_new = np.empty((n_z, n_z))
    for low in range(0, n_lam, lanes):
        n_block = min(lanes, n_lam - low)
        for lane in range(n_block):
            index = low + lane
            # backward Riccati sweep (data independent), j = N−1 .. 1, until stationary
            _copy(qtq, R)  # R_N = QᵀWQ
            count = 0
            first = 0
            for j in range(n_samples - 2, -1, -1):
                for e in range(n_f):  # H_j = B + Pᵀ R_{j+1} P
                    for f in range(n_f):
                        H[e, f] = R[g + e, g + f]
                    H[e, e] += lam[index]
                _inverse(H, work, H_inv)
                _matmul(R, transition, RT)  # R_{j+1} T
                _matmul(H_inv, RT[g:, :], K)  # K_j = H_j⁻¹ Pᵀ R_{j+1} T
                for a in range(n_z):  # R_{j+1} (T − P K_j)
                    for b in range(n_z):
                        value = 0.0
                        for f in range(n_f):
                            value += R[a, g + f] * K[f, b]
                        M[a, b] = RT[a, b] - value
                _matmul_tn(transition, M, R_new)  # R_j = QᵀWQ + Tᵀ R_{j+1} (T − P K_j)
                for a in range(n_z):
                    for b in range(n_z):
                        R_new[a, b] = qtq[a, b] + R_new[a, b]
                _symmetrise(R_new)  # symmetric in exact arithmetic
                if count == capacity:  # grow the records (all lanes)
                    grown = np.empty((lanes, min(n_samples - 1, 4 * capacity),
                                      records.shape[2]))
                    for other in range(lanes):
                        for t in range(capacity):
                            for e in range(records.shape[2]):
                                grown[other, t, e] = records[other, t, e]
                    records = grown
                    capacity = grown.shape[1]
                record = records[lane, count]
                for a in range(n_z):  # T − P K_j
                    for b in range(n_z):
                        record[a * n_z + b] = transition[a, b] - (K[a - g, b] if a >= g
                                                                  else 0.0)
                for e in range(n_f):
                    for f in range(n_f):
                        record[at_h + e * n_f + f] = H_inv[e, f]
                count += 1
                done = steady_tol >= 0.0 and j % check_every == 0 and _converged(R_new, R,
                                                                                  steady_tol)
                _copy(R_new, R)
                if done:
                    first = j  # steps 0 .. j−1 use the gains of step j
                    break
            steady[index] = first
            n_tail[lane] = count
            _copy(R, R_first[lane])
        longest = 0
        for lane in range(n_block):
            longest = max(longest, n_tail[lane])
        if closed.shape[0] < longest:
            closed = np.empty((capacity, n_z, n_z, lanes))
            h_inverses = np.empty((capacity, n_f, n_f, lanes))
        for t in range(longest):  # the records λ last, each λ's stationary step repeated
            for lane in range(n_block):
                record = records[lane, min(t, n_tail[lane] - 1)]
                for a in range(n_z):
                    for b in range(n_z):
                        closed[t, a, b, lane] = record[a * n_z + b]
                for e in range(n_f):
                    for f in range(n_f):
                        h_inverses[t, e, f, lane] = record[at_h + e * n_f + f]
        # backward sweep: s_N = −QᵀW d_N, s_j = −QᵀW d_j + (T − P K_j)ᵀ s_{j+1}
        for a in range(n_z):
            for lane in range(n_block):
                s[a, lane] = -weighted[n_samples - 1, a]
        for j in range(n_samples - 2, -1, -1):
            t = min(n_samples - 2 - j, longest - 1)  # stored step (stationary below `first`)
            C = closed[t]
            H_t = h_inverses[t]
            for f in range(n_f):  # k_j = H_j⁻¹ Pᵀ s_{j+1}
                for lane in range(n_block):
                    total[lane] = 0.0
                for e in range(n_f):
                    for lane in range(n_block):
                        total[lane] += H_t[f, e, lane] * s[g + e, lane]
                for lane in range(n_block):
                    k_history[j, f, lane] = total[lane]
            for b in range(n_z):  # (T − P K_j)ᵀ s_{j+1}
                for lane in range(n_block):
                    s_next[b, lane] = 0.0
            for a in range(n_z):
                for b in range(n_z):
                    for lane in range(n_block):
                        s_next[b, lane] += C[a, b, lane] * s[a, lane]
            for a in range(n_z):
                for lane in range(n_block):
                    s[a, lane] = s_next[a, lane] - weighted[j, a]
        # z_1 minimising zᵀ R_1 z + 2 zᵀ s_1 over its unknown part, λ by λ
        for lane in range(n_block):
            if n_known == n_z:
                for a in range(n_z):
                    z_one[a] = known[a]
            else:  # R_gg g_1 = −(s_g + R_gX X_1) over the unknown entries (all: n_known = 0)
                n_fixed = max(n_known, 0)
                n_free = n_z - n_fixed
                system = np.empty((n_free, n_free))
                rhs = np.empty(n_free)
                for a in range(n_free):
                    value = 0.0
                    for b in range(n_fixed):
                        value += R_first[lane, n_fixed + a, b] * known[b]
                    rhs[a] = -(s[n_fixed + a, lane] + value)
                    for b in range(n_free):
                        system[a, b] = R_first[lane, n_fixed + a, n_fixed + b]
                for a in range(n_fixed):
                    z_one[a] = known[a]
                _solve(system, rhs, z_one[n_fixed:])
            for a in range(n_z):
                z[a, lane] = z_one[a]
        # forward sweep: z_{j+1} = (T − P K_j) z_j − P k_j, with the norms on the way
        for lane in range(n_block):
            residual_total[lane] = 0.0
            increment_total[lane] = 0.0
        for j in range(n_samples):
            if keep:
                for lane in range(n_block):
                    for a in range(n_z):
                        z_out[j, low + lane, a] = z[a, lane]
            for c in range(n_sensors):  # d_j − Q X̂_j (Q U = 0)
                for lane in range(n_block):
                    total[lane] = 0.0
                for a in range(n_z):
                    q = observation[c, a]
                    for lane in range(n_block):
                        total[lane] += q * z[a, lane]
                for lane in range(n_block):
                    residual = data[j, c] - total[lane]
                    residual_total[lane] += residual * residual
            if j == n_samples - 1:
                break
            t = min(n_samples - 2 - j, longest - 1)
            C = closed[t]
            for b in range(n_z):  # (T − P K_j) z_j, summed in the order of z's entries
                for lane in range(n_block):
                    z_next[b, lane] = 0.0
            for a in range(n_z):
                for b in range(n_z):
                    for lane in range(n_block):
                        z_next[b, lane] += C[b, a, lane] * z[a, lane]
            for f in range(n_f):
                for lane in range(n_block):
                    z_next[g + f, lane] -= k_history[j, f, lane]
                    increment = z_next[g + f, lane] - z[g + f, lane]  # r_j = g_{j+1} − g_j
                    increment_total[lane] += increment * increment
            z, z_next = z_next, z
        for lane in range(n_block):
            residual_sq[low + lane] = residual_total[lane]
            increment_sq[low + lane] = increment_total[lane]
    return residual_sq, increment_sq, steady


def filter_gains(
    transition: np.ndarray,
    observation: np.ndarray,
    process: np.ndarray,
    steady_tol: float,
    n_samples: int,
    predicted: np.ndarray,
    inverse: np.ndarray,
    gain: np.ndarray,
    closed: np.ndarray,
    observed: np.ndarray,
    log_det: np.ndarray,
) -> tuple[int, np.ndarray]:
    """Covariance recursion of ``smoother._filter_gains`` from ``P_1 = 0``, every λ.

    ``process`` (n_lam, n_z, n_z) is ``P Pᵀ / λ``. Each λ runs until its ``P_{j+1}`` has
    converged against ``P_j`` (step ``c``; ``steady_tol < 0``: never), then one step more,
    storing ``P_j, F_j⁻¹, K_j, L_j``, ``Q P_j`` and ``log det F_j``. ``first`` is the step
    at which the last λ converges (``n_samples − 1`` if one never does); a λ's stationary
    quantities are those of step ``c + 1``, or of step ``c`` for the λ that converge last (as
    in the numpy loop, which they end), repeated down to row ``first``. Writes them λ last to
    ``predicted``, ``inverse``, ``gain``, ``closed``, ``observed`` and ``log_det`` ((capacity,
    n_z, n_z, n_lam), (capacity, m, m, n_lam), (capacity, n_z, m, n_lam), (capacity, n_z, n_z,
    n_lam), (capacity, m, n_z, n_lam), (capacity, n_lam); ``Q P_j``, formed here for ``F_j``,
    is what the smoother's grid passes use of ``P_j`` at the time-varying steps, so
    ``predicted`` may have two rows instead, which then hold rows ``j`` and ``j − 1`` at row
    ``j % 2``: row ``first % 2`` holds the stationary ``P`` at the end; allocated by the
    caller: numpy backs large arrays with huge pages, a kernel's own allocation faults in
    7 000 small pages per call here; rows ``0 .. first`` valid) and returns ``first``
    and per λ the row whose quantities are its stationary ones (the rows after it repeat it), or
    ``first = −1`` when ``capacity`` rows were too few.

    All λ start together, one lane each, stepped with the lane innermost (the products
    vectorise; the inverse, its log det and the convergence test lane by lane), and step ``j``
    writes row ``j`` of the λ-last arrays as it goes: the running lanes' quantities, and for the
    λ that have stopped a copy of their row ``j − 1`` (their stationary quantities), each row's λ
    contiguous. A step runs the lanes from the first λ still running to the last: the small λ
    converge first (on the default grid from 247 steps at the smallest λ to 992 at the largest),
    so the lanes stepped shrink with the λ still running; a λ that has stopped before a running
    one is stepped on, its quantities not stored. (Measured on the default grid, in
    ``grid_statistics``: the kernel 17 ms against 23 ms when 8 lanes were refilled as their λ
    stopped, each λ's steps kept in a record of its own and laid out λ last at the end.) Each
    λ's arithmetic is that of its own recursion whatever the others, so the results do not
    depend on the grid around it.
    """
    n_lam, n_z = process.shape[0], transition.shape[0]
    m = observation.shape[0]
    capacity = inverse.shape[0]
    n_rows = predicted.shape[0]  # capacity, or 2: P_j at row j % n_rows
    # the grid's quantities, λ last (P_j, its successor and the products of one step)
    P = np.zeros((n_z, n_z, n_lam))  # P_1 = 0
    P_next = np.empty((n_z, n_z, n_lam))
    QP = np.empty((m, n_z, n_lam))
    F = np.empty((m, m, n_lam))
    F_inv = np.empty((m, m, n_lam))
    TP = np.empty((n_z, n_z, n_lam))
    TPQt = np.empty((n_z, m, n_lam))
    K = np.empty((n_z, m, n_lam))
    L = np.empty((n_z, n_z, n_lam))
    LP = np.empty((n_z, n_z, n_lam))
    one = np.empty((m, m))  # F_j of one λ, its inverse and elimination workspace
    one_inverse = np.empty((m, m))
    work = np.empty((m, m))
    scale = np.empty((n_z, n_lam))
    total = np.empty(n_lam)
    noise = np.empty((n_z, n_z, n_lam))  # P Pᵀ / λ
    for a in range(n_z):
        for b in range(n_z):
            for index in range(n_lam):
                noise[a, b, index] = process[index, a, b]
    rows = np.full(n_lam, -1, dtype=np.int64)  # rows stored per λ, −1 while running
    steps = np.full(n_lam, -1, dtype=np.int64)  # step c at which P converged, −1: never
    running = np.ones(n_lam, dtype=np.bool_)
    low = 0  # the first λ still running: steps run the lanes low .. n_lam − 1
    lanes, end = np.uintp(low), np.uintp(n_lam)  # the lanes' bounds unsigned: module docstring
    j = 0
    while low < n_lam:
        if j == capacity:
            return -1, np.empty(0, np.int64)
        # the sums of the products from their first nonzero term (assigned: no pass of zeros,
        # the same numbers), zeros where they have none
        for c in range(m):  # F_j = Q P_j Qᵀ + σ² I
            _row_product(observation, c, P, QP, lanes, end)
        for c in range(m):
            for d in range(m):
                for lane in range(lanes, end):
                    F[c, d, lane] = 0.0
                for b in range(n_z):
                    q = observation[d, b]
                    if q == 0.0:  # an exact zero of Q or T adds nothing
                        continue
                    for lane in range(lanes, end):
                        F[c, d, lane] += QP[c, b, lane] * q
            for lane in range(lanes, end):
                F[c, c, lane] += 1.0
        for lane in range(lanes, end):  # F_j⁻¹ and log det F_j, λ by λ (pivoting)
            for c in range(m):
                for d in range(m):
                    one[c, d] = F[c, d, lane]
            _inverse(one, work, one_inverse)
            _symmetrise(one_inverse)
            if running[lane]:
                log_det[j, lane] = _log_abs_det(one, work)
            for c in range(m):
                for d in range(m):
                    F_inv[c, d, lane] = one_inverse[c, d]
        for a in range(n_z):  # K_j = T P_j Qᵀ F_j⁻¹
            _row_product(transition, a, P, TP, lanes, end)
            for c in range(m):
                for lane in range(lanes, end):
                    TPQt[a, c, lane] = 0.0
                for b in range(n_z):
                    q = observation[c, b]
                    if q == 0.0:  # an exact zero of Q or T adds nothing
                        continue
                    for lane in range(lanes, end):
                        TPQt[a, c, lane] += TP[a, b, lane] * q
            for c in range(m):  # the first term assigned (no pass of zeros), then the others
                for lane in range(lanes, end):
                    K[a, c, lane] = TPQt[a, 0, lane] * F_inv[0, c, lane]
            for d in range(1, m):
                for c in range(m):
                    for lane in range(lanes, end):
                        K[a, c, lane] += TPQt[a, d, lane] * F_inv[d, c, lane]
            for b in range(n_z):  # L_j = T − K_j Q
                terms = 0
                for c in range(m):
                    q = observation[c, b]
                    if q == 0.0:  # an exact zero of Q or T adds nothing
                        continue
                    if terms == 0:
                        for lane in range(lanes, end):
                            L[a, b, lane] = K[a, c, lane] * q
                    else:
                        for lane in range(lanes, end):
                            L[a, b, lane] += K[a, c, lane] * q
                    terms += 1
                t = transition[a, b]
                if terms == 0:  # T's entry: K_j Q adds 0 there
                    for lane in range(lanes, end):
                        L[a, b, lane] = t
                else:
                    for lane in range(lanes, end):
                        L[a, b, lane] = t - L[a, b, lane]
        # row j: the stopped λ before `low` repeat row j − 1, the lanes store step j
        here, before = j % n_rows, (j - 1) % n_rows  # rows j and j − 1 of predicted
        for a in range(n_z):
            for b in range(n_z):
                for index in range(low):
                    predicted[here, a, b, index] = predicted[before, a, b, index]
                    closed[j, a, b, index] = closed[j - 1, a, b, index]
                for lane in range(lanes, end):
                    predicted[here, a, b, lane] = P[a, b, lane]
                    closed[j, a, b, lane] = L[a, b, lane]
            for c in range(m):
                for index in range(low):
                    gain[j, a, c, index] = gain[j - 1, a, c, index]
                for lane in range(lanes, end):
                    gain[j, a, c, lane] = K[a, c, lane]
        for c in range(m):
            for d in range(m):
                for index in range(low):
                    inverse[j, c, d, index] = inverse[j - 1, c, d, index]
                for lane in range(lanes, end):
                    inverse[j, c, d, lane] = F_inv[c, d, lane]
            for b in range(n_z):
                for index in range(low):
                    observed[j, c, b, index] = observed[j - 1, c, b, index]
                for lane in range(lanes, end):
                    observed[j, c, b, lane] = QP[c, b, lane]
        for index in range(low):
            log_det[j, index] = log_det[j - 1, index]
        for lane in range(lanes, end):
            if running[lane]:
                if steps[lane] >= 0 or j == n_samples - 1:  # its last step: it stops
                    rows[lane] = j + 1
                    running[lane] = False
                continue
            # stopped before a running λ: its row j repeats row j − 1
            for a in range(n_z):
                for b in range(n_z):
                    predicted[here, a, b, lane] = predicted[before, a, b, lane]
                    closed[j, a, b, lane] = closed[j - 1, a, b, lane]
                for c in range(m):
                    gain[j, a, c, lane] = gain[j - 1, a, c, lane]
            for c in range(m):
                for d in range(m):
                    inverse[j, c, d, lane] = inverse[j - 1, c, d, lane]
                for b in range(n_z):
                    observed[j, c, b, lane] = observed[j - 1, c, b, lane]
            log_det[j, lane] = log_det[j - 1, lane]
        while low < n_lam and not running[low]:
            low += 1
        lanes = np.uintp(low)
        # P_{j+1} = L_j P_j L_jᵀ + K_j K_jᵀ + P Pᵀ / λ, each sum's first term assigned
        for a in range(n_z):
            for b in range(n_z):
                for lane in range(lanes, end):
                    LP[a, b, lane] = L[a, 0, lane] * P[0, b, lane]
            for c in range(1, n_z):
                for b in range(n_z):
                    for lane in range(lanes, end):
                        LP[a, b, lane] += L[a, c, lane] * P[c, b, lane]
        for a in range(n_z):
            for b in range(n_z):
                for lane in range(lanes, end):
                    P_next[a, b, lane] = LP[a, 0, lane] * L[b, 0, lane]
                for c in range(1, n_z):
                    for lane in range(lanes, end):
                        P_next[a, b, lane] += LP[a, c, lane] * L[b, c, lane]
        for a in range(n_z):
            for b in range(n_z):
                for lane in range(lanes, end):
                    total[lane] = K[a, 0, lane] * K[b, 0, lane]
                for c in range(1, m):
                    for lane in range(lanes, end):
                        total[lane] += K[a, c, lane] * K[b, c, lane]
                for lane in range(lanes, end):
                    P_next[a, b, lane] = (P_next[a, b, lane] + total[lane]) + noise[a, b, lane]
        for a in range(n_z):  # Joseph form, symmetrised
            for b in range(a + 1, n_z):
                for lane in range(lanes, end):
                    mean = 0.5 * (P_next[a, b, lane] + P_next[b, a, lane])
                    P_next[a, b, lane] = mean
                    P_next[b, a, lane] = mean
        if steady_tol >= 0.0:  # |P_{j+1} − P_j| <= tol √(P_aa P_bb), as _converged
            for a in range(n_z):
                for lane in range(lanes, end):
                    scale[a, lane] = np.sqrt(np.abs(P_next[a, a, lane]))
            for lane in range(lanes, end):
                if not running[lane] or steps[lane] >= 0:
                    continue
                done = True
                for a in range(n_z):
                    for b in range(n_z):
                        if np.abs(P_next[a, b, lane] - P[a, b, lane]) > steady_tol * (
                                scale[a, lane] * scale[b, lane]):
                            done = False
                            break
                    if not done:
                        break
                if done:
                    steps[lane] = j
        P, P_next = P_next, P
        j += 1
    first = 0
    for index in range(n_lam):
        if steps[index] < 0:
            first = n_samples - 1
            break
        first = max(first, steps[index])
    last = np.empty(n_lam, dtype=np.int64)  # the row whose quantities are stationary, per λ
    for index in range(n_lam):
        converged = steps[index]
        if converged < 0:
            last[index] = rows[index] - 1
        else:
            last[index] = converged + 1 if converged < first else converged
    return first, last


def filter_means(
    gain: np.ndarray,
    closed: np.ndarray,
    first: int,
    lam_start: int,
    transition: np.ndarray,
    observation: np.ndarray,
    data: np.ndarray,
    start: np.ndarray,
    a: np.ndarray,
    innovations: np.ndarray,
) -> None:
    """Predicted means and innovations of ``smoother._filter_means``, in place, λ innermost.

    ``gain`` (n_stored, n_z, m, n_lam_all) and ``closed`` (n_stored, n_z, n_z, n_lam_all) are
    ``K_j`` and ``L_j`` with λ last (stationary from ``first``); the λ run are
    ``lam_start .. lam_start + n_lam``. ``start`` (n_rhs, n_z) holds the starts of the
    right-hand sides (0: the data, then the diffuse columns with zero data); writes ``a``
    (n_samples, n_rhs, n_z, n_lam) and ``innovations`` (n_samples, n_rhs, m, n_lam).
    """
    n_samples, n_rhs, n_z, n_lam = a.shape
    m = observation.shape[0]
    total = np.empty(n_lam)
    for rhs in range(n_rhs):
        for b in range(n_z):
            for index in range(n_lam):
                a[0, rhs, b, index] = start[rhs, b]
    for j in range(n_samples):
        step = min(j, first)
        K = gain[step]
        L = closed[step]
        for rhs in range(n_rhs):
            now = a[j, rhs]
            v = innovations[j, rhs]
            for c in range(m):  # v_j = d_j − Q a_j
                for index in range(n_lam):
                    total[index] = 0.0
                for b in range(n_z):
                    q = observation[c, b]
                    for index in range(n_lam):
                        total[index] += q * now[b, index]
                datum = data[j, c] if rhs == 0 else 0.0
                for index in range(n_lam):
                    v[c, index] = datum - total[index]
            if j == n_samples - 1:
                continue
            after = a[j + 1, rhs]
            for b in range(n_z):
                for index in range(n_lam):
                    total[index] = 0.0
                if j < first:  # a_{j+1} = T a_j + K_j v_j
                    for e in range(n_z):
                        t = transition[b, e]
                        for index in range(n_lam):
                            total[index] += t * now[e, index]
                    for index in range(n_lam):
                        driven = 0.0
                        for c in range(m):
                            driven += K[b, c, lam_start + index] * v[c, index]
                        after[b, index] = total[index] + driven
                else:  # stationary: a_{j+1} = L a_j + K d_j (zero data for rhs > 0)
                    for e in range(n_z):
                        for index in range(n_lam):
                            total[index] += L[b, e, lam_start + index] * now[e, index]
                    for index in range(n_lam):
                        driven = 0.0
                        if rhs == 0:
                            for c in range(m):
                                driven += K[b, c, lam_start + index] * data[j, c]
                        after[b, index] = total[index] + driven


def smoothed_means(
    inverse: np.ndarray,
    closed: np.ndarray,
    predicted: np.ndarray,
    first: int,
    lam_start: int,
    observation: np.ndarray,
    a: np.ndarray,
    innovations: np.ndarray,
    smoothed: np.ndarray,
) -> None:
    """``ẑ_j = a_j + P_j r_{j−1}``, ``r_{j−1} = Qᵀ F_j⁻¹ v_j + L_jᵀ r_j`` (``r_N = 0``), in place.

    ``inverse``, ``closed``, ``predicted`` (n_stored, ..., n_lam_all) are ``F_j⁻¹, L_j, P_j``
    with λ last (stationary from ``first``), the λ run ``lam_start .. lam_start + n_lam``;
    ``a`` and ``innovations`` from :func:`filter_means`; writes ``smoothed`` (n_samples, n_rhs,
    n_z, n_lam). λ innermost.
    """
    n_samples, n_rhs, n_z, n_lam = a.shape
    m = observation.shape[0]
    r = np.zeros((n_rhs, n_z, n_lam))
    r_next = np.empty((n_z, n_lam))
    weighted = np.empty((m, n_lam))
    total = np.empty(n_lam)
    for j in range(n_samples - 1, -1, -1):
        step = min(j, first)
        F_inv = inverse[step]
        L = closed[step]
        P = predicted[step]
        for rhs in range(n_rhs):
            later = r[rhs]
            v = innovations[j, rhs]
            for c in range(m):  # F_j⁻¹ v_j
                for index in range(n_lam):
                    total[index] = 0.0
                for n in range(m):
                    for index in range(n_lam):
                        total[index] += F_inv[c, n, lam_start + index] * v[n, index]
                for index in range(n_lam):
                    weighted[c, index] = total[index]
            for b in range(n_z):  # L_jᵀ r_j
                for index in range(n_lam):
                    r_next[b, index] = 0.0
            for e in range(n_z):
                for b in range(n_z):
                    for index in range(n_lam):
                        r_next[b, index] += L[e, b, lam_start + index] * later[e, index]
            for b in range(n_z):  # r_{j−1} = Qᵀ F_j⁻¹ v_j + L_jᵀ r_j
                for index in range(n_lam):
                    total[index] = 0.0
                for c in range(m):
                    q = observation[c, b]
                    for index in range(n_lam):
                        total[index] += weighted[c, index] * q
                for index in range(n_lam):
                    later[b, index] = total[index] + r_next[b, index]
            now = a[j, rhs]
            out = smoothed[j, rhs]
            for b in range(n_z):  # ẑ_j = a_j + P_j r_{j−1}
                for index in range(n_lam):
                    total[index] = 0.0
                for e in range(n_z):
                    for index in range(n_lam):
                        total[index] += P[b, e, lam_start + index] * later[e, index]
                for index in range(n_lam):
                    out[b, index] = now[b, index] + total[index]


def smoother_information(
    inverse: np.ndarray,
    closed: np.ndarray,
    steady_predicted: np.ndarray,
    observed: np.ndarray,
    transition: np.ndarray,
    observation: np.ndarray,
    qtq: np.ndarray,
    first: int,
    last: np.ndarray,
    n_samples: int,
    steady_tol: float,
    keep: bool,
) -> tuple[np.ndarray, np.ndarray, int, int, np.ndarray]:
    """``N_{j−1} = Qᵀ F_j⁻¹ Q + L_jᵀ N_j L_j`` of ``smoother._smoother_information`` and
    ``Σ_j tr(Q V_j Qᵀ)`` of ``smoother._influence_trace`` given δ (σ² = 1), all λ.

    ``inverse`` (n_stored, m, m, n_lam) is ``F_j⁻¹``, ``closed`` (n_stored, n_z, n_z, n_lam)
    ``L_j`` and ``observed`` (n_stored, m, n_z, n_lam) ``Q P_j`` (λ last, stationary from
    ``first``), ``steady_predicted`` (n_z, n_z, n_lam) the stationary ``P``. With ``keep``,
    returns ``head`` (first, n_z, n_z, n_lam) and ``tail`` (steps ``n_samples − 1`` downward,
    λ last; grown as needed) and the rows of ``tail`` filled,
    else empty arrays and 0; then ``stop``, as in the numpy version (the same convergence
    test, all λ at once, so the same steps), and ``tr H`` given δ (n_lam,), summed on the way:
    ``V_j = P_j − P_j N_{j−1} P_j``, ``tr(Q V_j Qᵀ) = tr(QᵀQ P_j) − tr(P_j QᵀQ P_j N_{j−1})``
    (``qtq`` ``QᵀQ``), the stationary ``N`` of steps ``first .. stop − 1`` counted once, the
    time-varying steps summed in their order. The stationary ``P`` enters through ``P QᵀQ P``,
    formed once; at a time-varying step ``j`` the traces are formed only for the λ from the
    first whose ``P`` still changes there (``last``: per λ the row from which its ``P`` is
    stationary), as ``tr((Q P_j) N_{j−1} (Q P_j)ᵀ)`` and ``tr(Q P_j Qᵀ)`` from the stored
    ``Q P_j`` (:func:`_observed_traces`: fewer products for a ``P`` used once; the numpy path forms
    ``P_j QᵀQ P_j``, equal but for rounding), and ``Qᵀ F_j⁻¹ Q`` likewise; the others keep
    their stationary products (the same numbers: the stored rows repeat them). When ``N``
    converged (``stop > first``) those others also keep the held ``N`` at those steps, whose
    traces are then the held steps' (module docstring; ``head`` repeats it for them): the
    recursion runs the λ from the first whose ``P`` changes at step ``j``. The columns of
    ``L_j = T − K_j Q`` where ``Q``'s column is zero are exactly ``transition``'s (``T``;
    ``K_j Q`` adds 0 there) and enter the products as those numbers, without their exact
    zeros. λ innermost.
    """
    n_lam, n_z, m = closed.shape[3], closed.shape[1], inverse.shape[1]
    # the columns of L_j = T − K_j Q where Q's column is zero: exactly T's (K_j Q adds 0 there)
    fixed = np.empty(n_z, dtype=np.bool_)
    for b in range(n_z):
        fixed[b] = True
        for c in range(m):
            if observation[c, b] != 0.0:
                fixed[b] = False
    information = np.zeros((n_z, n_z, n_lam))  # Qᵀ F_j⁻¹ Q of the current step (zero in the
    # rows and columns where Q's column is: `fixed`)
    QtF = np.empty((n_z, m, n_lam))
    information_step = -1
    head = np.empty((first if keep else 0, n_z, n_z, n_lam))
    tail = np.empty((min(n_samples - first, 256) if keep else 0, n_z, n_z, n_lam))
    N = np.zeros((n_z, n_z, n_lam))
    N_new = np.empty((n_z, n_z, n_lam))
    LtN = np.empty((n_z, n_z, n_lam))
    scale = np.empty((n_z, n_lam))
    PQ = np.empty((n_z, n_z, n_lam))  # P QᵀQ and P QᵀQ P of the stationary P
    PQP_steady = np.empty((n_z, n_z, n_lam))
    QPN = np.empty((n_z, n_lam))  # a row of (Q P_j) N_{j−1} at step j
    value = np.empty(n_lam)
    steady_signal = np.empty(n_lam)  # tr(QᵀQ P) of the stationary P
    signal_values = np.empty((first, n_lam))  # tr(QᵀQ P_j) and tr(P_j QᵀQ P_j N_{j−1}) of
    head_values = np.empty((first, n_lam))  # the time-varying steps
    middle = np.zeros(n_lam)  # of the held stationary N (once)
    later = np.zeros(n_lam)  # summed over the tail's steps
    _covariance_products(qtq, steady_predicted, PQ, PQP_steady, steady_signal)
    low = n_lam  # the λ from `low` on have a time-varying P at the current step
    end = np.uintp(n_lam)
    run = 0  # the λ from `run` on are stepped: all, or from `low` once N is held
    n_tail = 0
    stop = first
    moved = (0, 0, 0)  # (a, b, λ) of the entry of N that failed the last convergence test
    j = n_samples - 1
    while j >= 0:
        i = min(j, first)
        L = closed[i]
        if j < first:
            for index in range(low):  # the first λ whose P changes at step j or later
                if last[index] >= j:
                    low = index
                    break
            if stop > first:  # N held: the λ before `low` keep it (module docstring)
                run = low
        stepped = np.uintp(run)  # unsigned bounds: module docstring
        if i != information_step:  # Qᵀ F_j⁻¹ Q, as (Qᵀ F_j⁻¹) Q; at a time-varying step for
            # the λ from `low` on only: the others' F_j is the stationary one, whose product
            # they hold from the stationary steps (the same numbers: the stored rows repeat it)
            start = np.uintp(low if j < first else 0)
            for a in range(n_z):
                if fixed[a]:  # a zero row of Qᵀ F⁻¹ Q
                    continue
                for d in range(m):
                    for index in range(start, end):
                        QtF[a, d, index] = 0.0
                    for c in range(m):
                        q = observation[c, a]
                        if q == 0.0:  # an exact zero of Q or T adds nothing
                            continue
                        for index in range(start, end):
                            QtF[a, d, index] += q * inverse[i, c, d, index]
            for a in range(n_z):
                for b in range(n_z):
                    if fixed[a] or fixed[b]:  # zero
                        continue
                    for index in range(start, end):
                        information[a, b, index] = 0.0
                    for d in range(m):
                        q = observation[d, b]
                        if q == 0.0:  # an exact zero of Q or T adds nothing
                            continue
                        for index in range(start, end):
                            information[a, b, index] += QtF[a, d, index] * q
            information_step = i
        for a in range(n_z):  # Lᵀ N
            for b in range(n_z):
                for index in range(stepped, end):
                    LtN[a, b, index] = 0.0
        for c in range(n_z):
            for a in range(n_z):
                if fixed[a]:  # L_ca = T_ca for every λ: one number, not a row of λ
                    entry = transition[c, a]
                    if entry == 0.0:  # an exact zero of Q or T adds nothing
                        continue
                    for b in range(n_z):
                        for index in range(stepped, end):
                            LtN[a, b, index] += entry * N[c, b, index]
                    continue
                for b in range(n_z):
                    for index in range(stepped, end):
                        LtN[a, b, index] += L[c, a, index] * N[c, b, index]
        # (Lᵀ N) L + Qᵀ F⁻¹ Q, symmetric: its upper triangle, mirrored (the numpy path
        # averages the two triangles, equal but for rounding)
        for a in range(n_z):
            for b in range(a, n_z):
                for index in range(stepped, end):
                    N_new[a, b, index] = 0.0
            for c in range(n_z):
                for b in range(a, n_z):
                    if fixed[b]:  # L_cb = T_cb for every λ
                        entry = transition[c, b]
                        if entry == 0.0:  # an exact zero of Q or T adds nothing
                            continue
                        for index in range(stepped, end):
                            N_new[a, b, index] += LtN[a, c, index] * entry
                        continue
                    for index in range(stepped, end):
                        N_new[a, b, index] += LtN[a, c, index] * L[c, b, index]
            for b in range(a, n_z):
                for index in range(stepped, end):
                    total = information[a, b, index] + N_new[a, b, index]
                    N_new[a, b, index] = total
                    N_new[b, a, index] = total
        if keep:
            if j >= first:
                if n_tail == tail.shape[0]:  # grow the stored tail
                    grown = np.empty((min(n_samples - first, 4 * n_tail), n_z, n_z, n_lam))
                    for t in range(n_tail):
                        grown[t] = tail[t]
                    tail = grown
                target = tail[n_tail]
                n_tail += 1
            else:
                target = head[j]
            for a in range(n_z):
                for b in range(n_z):
                    for index in range(n_lam):
                        target[a, b, index] = N_new[a, b, index]
        if j < first:  # the λ before `low`: their stationary products
            for index in range(low):
                signal_values[j, index] = steady_signal[index]
            if run > 0:  # and their held N: the trace of the held steps
                for index in range(low):
                    head_values[j, index] = middle[index]
            else:
                _trace_product_last(PQP_steady, N_new, head_values[j], low)
            _observed_traces(observation, observed[j], N_new, QPN, signal_values[j],
                             head_values[j], low)
        else:
            _trace_product_last(PQP_steady, N_new, value, n_lam)
            for index in range(n_lam):
                later[index] += value[index]
        if j > first and steady_tol >= 0.0:  # |N_new − N| <= tol √(N_aa N_bb), every λ
            # the entry that failed the last test first (it mostly fails again: one entry's
            # test instead of the square roots of every λ and a scan), then all of them
            a, b, index = moved
            done = np.abs(N_new[a, b, index] - N[a, b, index]) <= steady_tol * (
                np.sqrt(np.abs(N_new[a, a, index])) * np.sqrt(np.abs(N_new[b, b, index])))
            if done:
                for a in range(n_z):
                    for index in range(n_lam):
                        scale[a, index] = np.sqrt(np.abs(N_new[a, a, index]))
                for a in range(n_z):
                    for b in range(n_z):
                        for index in range(n_lam):
                            if np.abs(N_new[a, b, index] - N[a, b, index]) > steady_tol * (
                                    scale[a, index] * scale[b, index]):
                                done = False
                                moved = (a, b, index)
                                break
                        if not done:
                            break
                    if not done:
                        break
            if done:
                stop = j  # steps first .. j−1 hold the stationary N_new
                for a in range(n_z):  # in both buffers: the λ that keep it are not stepped
                    for b in range(n_z):
                        for index in range(n_lam):
                            N[a, b, index] = N_new[a, b, index]
                for index in range(n_lam):
                    middle[index] = value[index]
                j = first
        N, N_new = N_new, N
        j -= 1
    signal = np.zeros(n_lam)  # Σ tr(QᵀQ P_j), and the time-varying steps' traces, in the
    subtracted = np.zeros(n_lam)  # order of the steps
    for j in range(first):
        for index in range(n_lam):
            signal[index] += signal_values[j, index]
            subtracted[index] += head_values[j, index]
    trace = np.empty(n_lam)
    for index in range(n_lam):
        signal[index] += (n_samples - first) * steady_signal[index]
        trace[index] = (signal[index] - subtracted[index] - (stop - first) * middle[index]
                        - later[index])
    return head, tail, n_tail, stop, trace


def grid_filter(
    gain: np.ndarray,
    closed: np.ndarray,
    inverse: np.ndarray,
    first: int,
    lam_start: int,
    transition: np.ndarray,
    observation: np.ndarray,
    data: np.ndarray,
    start: np.ndarray,
    innovations: np.ndarray,
    gram: np.ndarray,
) -> None:
    """Filter pass of ``smoother.grid_statistics``: innovations and ``Σ v_rᵀ F_j⁻¹ v_q``.

    The recursion of :func:`filter_means` (``gain``, ``closed``, ``inverse``: ``K_j, L_j,
    F_j⁻¹`` λ last, stationary from ``first``; the λ run ``lam_start .. lam_start + n_lam``)
    without storing the predicted means (the grid needs only ``v_j``, and ``Q a_j = d_j − v_j``
    for the data, ``−v_j`` for the diffuse columns). Writes the innovations to
    ``innovations`` (n_samples, n_rhs, m, n_lam) and ``gram`` (n_rhs, n_rhs, n_lam), the sums
    over the samples of ``v_rᵀ F_j⁻¹ v_q`` (the de Jong 1991 quantities of
    ``smoother._diffuse_solution``), all with λ innermost: the steps ``0 .. first − 1`` with
    each step's gains (``a_{j+1} = T a_j + K_j v_j``), the stationary ones ``first ..
    n_samples − 1`` with the stationary gains gathered λ last once (``a_{j+1} = L a_j +
    K d_j``). (Measured on the default grid: 14 ms against 33 ms when the stationary steps ran
    λ by λ into an array with λ first.)
    """
    n_samples, n_rhs, m, n_lam = innovations.shape
    n_z = transition.shape[0]
    # the λ columns of the gains, unsigned (module docstring)
    offset, lanes = np.uintp(lam_start), np.uintp(n_lam)
    now = np.empty((n_rhs, n_z, n_lam))
    after = np.empty((n_rhs, n_z, n_lam))
    total = np.empty(n_lam)
    weighted = np.empty((n_rhs, m, n_lam))
    for rhs in range(n_rhs):
        for b in range(n_z):
            for index in range(n_lam):
                now[rhs, b, index] = start[rhs, b]
        for q in range(n_rhs):
            for index in range(n_lam):
                gram[rhs, q, index] = 0.0
    for j in range(first):  # time-varying gains, λ innermost
        K = gain[j]
        F_inv = inverse[j]
        for rhs in range(n_rhs):
            v = innovations[j, rhs]
            for c in range(m):  # v_j = d_j − Q a_j
                for index in range(n_lam):
                    total[index] = 0.0
                for b in range(n_z):
                    q = observation[c, b]
                    if q == 0.0:  # an exact zero of Q or T adds nothing
                        continue
                    for index in range(n_lam):
                        total[index] += q * now[rhs, b, index]
                datum = data[j, c] if rhs == 0 else 0.0
                for index in range(n_lam):
                    v[c, index] = datum - total[index]
            for c in range(m):  # F_j⁻¹ v_j
                for index in range(n_lam):
                    total[index] = 0.0
                for e in range(m):
                    for index in range(lanes):
                        total[index] += F_inv[c, e, offset + index] * v[e, index]
                for index in range(n_lam):
                    weighted[rhs, c, index] = total[index]
            for b in range(n_z):  # a_{j+1} = T a_j + K_j v_j
                for index in range(n_lam):
                    total[index] = 0.0
                for e in range(n_z):
                    t = transition[b, e]
                    if t == 0.0:  # an exact zero of Q or T adds nothing
                        continue
                    for index in range(n_lam):
                        total[index] += t * now[rhs, e, index]
                for c in range(m):
                    for index in range(lanes):
                        total[index] += K[b, c, offset + index] * v[c, index]
                for index in range(n_lam):
                    after[rhs, b, index] = total[index]
        for rhs in range(n_rhs):  # Σ v_rᵀ F⁻¹ v_q
            for q in range(n_rhs):
                for c in range(m):
                    for index in range(n_lam):
                        gram[rhs, q, index] += (innovations[j, rhs, c, index]
                                                * weighted[q, c, index])
        now, after = after, now
    L = np.empty((n_z, n_z, n_lam))  # the stationary gains, λ last
    K_s = np.empty((n_z, m, n_lam))
    F_s = np.empty((m, m, n_lam))
    for index in range(lanes):
        column = offset + index
        for b in range(n_z):
            for e in range(n_z):
                L[b, e, index] = closed[first, b, e, column]
            for c in range(m):
                K_s[b, c, index] = gain[first, b, c, column]
        for c in range(m):
            for e in range(m):
                F_s[c, e, index] = inverse[first, c, e, column]
    for j in range(first, n_samples):  # stationary: a_{j+1} = L a_j + K d_j (0 for rhs > 0)
        v = innovations[j]
        for rhs in range(n_rhs):
            for c in range(m):  # v_j = d_j − Q a_j
                for index in range(n_lam):
                    total[index] = 0.0
                for b in range(n_z):
                    q = observation[c, b]
                    if q == 0.0:  # an exact zero of Q or T adds nothing
                        continue
                    for index in range(n_lam):
                        total[index] += q * now[rhs, b, index]
                datum = data[j, c] if rhs == 0 else 0.0
                for index in range(n_lam):
                    v[rhs, c, index] = datum - total[index]
            for c in range(m):  # F⁻¹ v_j
                for index in range(n_lam):
                    total[index] = 0.0
                for e in range(m):
                    for index in range(n_lam):
                        total[index] += F_s[c, e, index] * v[rhs, e, index]
                for index in range(n_lam):
                    weighted[rhs, c, index] = total[index]
            if j == n_samples - 1:
                continue
            for b in range(n_z):
                for index in range(n_lam):
                    total[index] = 0.0
                for e in range(n_z):
                    for index in range(n_lam):
                        total[index] += L[b, e, index] * now[rhs, e, index]
                if rhs == 0:
                    for c in range(m):
                        datum = data[j, c]
                        for index in range(n_lam):
                            total[index] += K_s[b, c, index] * datum
                for index in range(n_lam):
                    after[rhs, b, index] = total[index]
        for rhs in range(n_rhs):  # Σ v_rᵀ F⁻¹ v_q
            for q in range(n_rhs):
                for c in range(m):
                    for index in range(n_lam):
                        gram[rhs, q, index] += v[rhs, c, index] * weighted[q, c, index]
        now, after = after, now


def grid_smoother(
    inverse: np.ndarray,
    closed: np.ndarray,
    observed: np.ndarray,
    first: int,
    lam_start: int,
    observation: np.ndarray,
    innovations: np.ndarray,
    delta: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Smoother pass of ``smoother.grid_statistics``: ``‖d − Q X̂‖²`` and ``Σ (Q M_j)ᵀ Q M_j``.

    The backward recursion of :func:`smoothed_means` (``r_{j−1} = Qᵀ F_j⁻¹ v_j + L_jᵀ r_j``;
    ``inverse``, ``closed``, ``observed``: ``F_j⁻¹``, ``L_j`` and ``Q P_j`` of
    :func:`filter_gains`, λ last, stationary from ``first``, the λ run ``lam_start ..
    lam_start + n_lam``) on the innovations of :func:`grid_filter` (``innovations``, as
    written there; the stationary steps first, with the stationary quantities gathered λ last
    once, then the time-varying ones; λ innermost throughout), with the fit formed from the
    innovations: ``d_j − Q ẑ⁰_j = v_j − Q P_j r_{j−1}`` for the data and
    ``Q M_j = Q P_j r_{j−1} − v_j`` for each diffuse column, so that ``d_j − Q X̂_j =
    (v_j − Q P_j r_{j−1}) − Q M_j δ̂`` (``delta`` (n_δ, n_lam)). Returns the residual sums of
    squares (n_lam,) and the Gram matrices ``Σ_j (Q M_j)ᵀ (Q M_j)`` (n_δ, n_δ, n_lam), each
    summed from the last sample back.
    """
    n_samples, n_rhs, m, n_lam = innovations.shape
    n_z = observation.shape[1]
    # the λ columns of the gains, unsigned (module docstring)
    offset, lanes = np.uintp(lam_start), np.uintp(n_lam)
    n_diffuse = n_rhs - 1
    r = np.zeros((n_rhs, n_z, n_lam))
    residual_sq = np.zeros(n_lam)
    gram = np.zeros((n_diffuse, n_diffuse, n_lam))
    L = np.empty((n_z, n_z, n_lam))  # the stationary quantities, λ last
    F_s = np.empty((m, m, n_lam))
    QP_s = np.empty((m, n_z, n_lam))
    for index in range(lanes):
        column = offset + index
        for b in range(n_z):
            for e in range(n_z):
                L[b, e, index] = closed[first, b, e, column]
        for c in range(m):
            for e in range(m):
                F_s[c, e, index] = inverse[first, c, e, column]
            for b in range(n_z):
                QP_s[c, b, index] = observed[first, c, b, column]
    total = np.empty(n_lam)
    value = np.empty(n_lam)
    weighted = np.empty((m, n_lam))
    r_next = np.empty((n_z, n_lam))
    fit = np.empty((n_rhs, m, n_lam))  # v − Q P r (data), Q P r − v (diffuse columns)
    for j in range(n_samples - 1, first - 1, -1):  # stationary steps n_samples − 1 .. first
        v = innovations[j]
        for rhs in range(n_rhs):
            later = r[rhs]
            for c in range(m):  # F⁻¹ v_j (the first term assigned: no pass of zeros)
                for index in range(n_lam):
                    weighted[c, index] = F_s[c, 0, index] * v[rhs, 0, index]
                for e in range(1, m):
                    for index in range(n_lam):
                        weighted[c, index] += F_s[c, e, index] * v[rhs, e, index]
            for b in range(n_z):  # L_jᵀ r_j
                for index in range(n_lam):
                    r_next[b, index] = L[0, b, index] * later[0, index]
            for e in range(1, n_z):
                for b in range(n_z):
                    for index in range(n_lam):
                        r_next[b, index] += L[e, b, index] * later[e, index]
            # r_{j−1} = Qᵀ F⁻¹ v_j + Lᵀ r_j
            _backward_information(observation, weighted, r_next, total, later)
            for c in range(m):  # Q P r_{j−1}
                for index in range(n_lam):
                    total[index] = QP_s[c, 0, index] * later[0, index]
                for b in range(1, n_z):
                    for index in range(n_lam):
                        total[index] += QP_s[c, b, index] * later[b, index]
                if rhs == 0:
                    for index in range(n_lam):
                        fit[rhs, c, index] = v[rhs, c, index] - total[index]
                else:
                    for index in range(n_lam):
                        fit[rhs, c, index] = total[index] - v[rhs, c, index]
        for c in range(m):  # d_j − Q X̂_j = (d_j − Q ẑ⁰_j) − Q M_j δ̂
            if n_diffuse == 0:  # d_j − Q X̂_j = d_j − Q ẑ⁰_j
                for index in range(n_lam):
                    residual_sq[index] += fit[0, c, index] * fit[0, c, index]
                continue
            for index in range(n_lam):
                value[index] = fit[0, c, index]
            for p in range(n_diffuse):
                for index in range(n_lam):
                    value[index] -= fit[1 + p, c, index] * delta[p, index]
            for index in range(n_lam):
                residual_sq[index] += value[index] * value[index]
            for p in range(n_diffuse):
                for q in range(n_diffuse):
                    for index in range(n_lam):
                        gram[p, q, index] += fit[1 + p, c, index] * fit[1 + q, c, index]
    for j in range(first - 1, -1, -1):  # time-varying steps first − 1 .. 0, λ innermost
        F_inv = inverse[j]
        L_j = closed[j]
        QP = observed[j]
        for rhs in range(n_rhs):
            later_all = r[rhs]
            v_all = innovations[j, rhs]
            for c in range(m):  # F_j⁻¹ v_j (the first term assigned: no pass of zeros)
                for index in range(lanes):
                    weighted[c, index] = F_inv[c, 0, offset + index] * v_all[0, index]
                for e in range(1, m):
                    for index in range(lanes):
                        weighted[c, index] += F_inv[c, e, offset + index] * v_all[e, index]
            for b in range(n_z):  # L_jᵀ r_j
                for index in range(lanes):
                    r_next[b, index] = L_j[0, b, offset + index] * later_all[0, index]
            for e in range(1, n_z):
                for b in range(n_z):
                    for index in range(lanes):
                        r_next[b, index] += L_j[e, b, offset + index] * later_all[e, index]
            # r_{j−1} = Qᵀ F_j⁻¹ v_j + L_jᵀ r_j
            _backward_information(observation, weighted, r_next, total, later_all)
            for c in range(m):  # Q P_j r_{j−1}
                for index in range(lanes):
                    total[index] = QP[c, 0, offset + index] * later_all[0, index]
                for b in range(1, n_z):
                    for index in range(lanes):
                        total[index] += QP[c, b, offset + index] * later_all[b, index]
                if rhs == 0:
                    for index in range(n_lam):
                        fit[rhs, c, index] = v_all[c, index] - total[index]
                else:
                    for index in range(n_lam):
                        fit[rhs, c, index] = total[index] - v_all[c, index]
        for c in range(m):  # d_j − Q X̂_j = (d_j − Q ẑ⁰_j) − Q M_j δ̂
            for index in range(n_lam):
                total[index] = fit[0, c, index]
            for p in range(n_diffuse):
                for index in range(n_lam):
                    total[index] -= fit[1 + p, c, index] * delta[p, index]
            for index in range(n_lam):
                residual_sq[index] += total[index] * total[index]
            for p in range(n_diffuse):
                for q in range(n_diffuse):
                    for index in range(n_lam):
                        gram[p, q, index] += fit[1 + p, c, index] * fit[1 + q, c, index]
    return residual_sq, gram


def rigid_gain(
    rigid_transition: np.ndarray,
    coupling: np.ndarray,
    predicted: np.ndarray,
    closed: np.ndarray,
    first: int,
    n_samples: int,
) -> np.ndarray:
    """``G_{j+1} = (T_u G_j + T_uz P_j) L_jᵀ`` from ``G_1 = 0`` of ``smoother._rigid_covariance``.

    ``predicted`` and ``closed`` (n_stored, n_z, n_z) are ``P_j`` and ``L_j`` of one λ
    (stationary from ``first``). Returns ``G`` (n_samples, n_u, n_z), stepped directly (the numpy
    path runs its stationary range mode by mode).
    """
    n_u, n_z = coupling.shape
    G = np.zeros((n_samples, n_u, n_z))
    driven = np.empty((n_u, n_z))
    left = np.empty((n_u, n_z))
    for j in range(n_samples - 1):
        step = min(j, first)
        _matmul(coupling, predicted[step], driven)  # T_uz P_j
        _matmul(rigid_transition, G[j], left)  # T_u G_j
        for a in range(n_u):
            for b in range(n_z):
                left[a, b] += driven[a, b]
        _matmul_nt(left, closed[step], G[j + 1])  # (T_u G_j + T_uz P_j) L_jᵀ
    return G


def posterior_covariance(
    predicted: np.ndarray,
    first: int,
    information: np.ndarray,
    gain: np.ndarray,
    rigid_transition: np.ndarray,
    coupling: np.ndarray,
    time_step: float,
) -> np.ndarray:
    """``Cov((z_j, u_j))`` given δ and ``u_1`` of ``smoother.smooth`` (σ² = 1), one λ.

    ``predicted`` (first + 1, n_z, n_z) holds ``P_j`` (stationary from ``first``),
    ``information`` (n_samples, n_z, n_z) ``N_{j−1}``, ``gain`` (n_samples, n_u, n_z) ``G_j``
    of :func:`rigid_gain` (n_u = 0: no rigid-body part). Per sample: ``V_j = P_j − P_j N_{j−1}
    P_j`` (symmetrised), ``C_j = G_j (I − N_{j−1} P_j)``, and ``Cov(u_j)`` stepped by
    ``smoother._rigid_from_gain``'s recursion (``T_u = [[I, h I], [0, I]]``): ``W_j = T_uz V_j
    T_uzᵀ + T_u C_j T_uzᵀ + (…)ᵀ``, ``Σ_vv' = Σ_vv + W_vv``, ``Σ_pv' = Σ_pv + (W_pv + h Σ_vv)``,
    ``Σ_pp' = Σ_pp + (W_pp + h (Σ_pv + Σ_vp) + h² Σ_vv)``. Returns the joint covariance
    (n_samples, n_z + n_u, n_z + n_u), ``z`` first.
    """
    n_samples, n_z = information.shape[0], information.shape[1]
    n_u = coupling.shape[0]
    n_rigid = n_u // 2
    joint = np.zeros((n_samples, n_z + n_u, n_z + n_u))
    NP = np.empty((n_z, n_z))
    PNP = np.empty((n_z, n_z))
    V = np.empty((n_z, n_z))
    cross = np.empty((n_u, n_z))
    GNP = np.empty((n_u, n_z))
    left = np.empty((n_u, n_z))
    mixed = np.empty((n_u, n_u))
    driven = np.empty((n_u, n_z))
    W = np.empty((n_u, n_u))
    rigid = np.zeros((n_u, n_u))  # Cov(u_1) = 0
    previous = np.empty((n_u, n_u))
    for j in range(n_samples):
        P = predicted[min(j, first)]
        _matmul(information[j], P, NP)  # N_{j−1} P_j
        _matmul(P, NP, PNP)
        for a in range(n_z):
            for b in range(n_z):
                V[a, b] = P[a, b] - PNP[a, b]
        _symmetrise(V)
        out = joint[j]
        for a in range(n_z):
            for b in range(n_z):
                out[a, b] = V[a, b]
        if n_u == 0:
            continue
        _matmul(gain[j], NP, GNP)  # C_j = G_j − G_j N_{j−1} P_j
        for a in range(n_u):
            for b in range(n_z):
                cross[a, b] = gain[j, a, b] - GNP[a, b]
                out[n_z + a, b] = cross[a, b]
                out[b, n_z + a] = cross[a, b]
            for b in range(n_u):
                out[n_z + a, n_z + b] = rigid[a, b]
        if j == n_samples - 1:
            break
        _matmul(rigid_transition, cross, left)  # T_u C_j, then (T_u C_j) T_uzᵀ
        _matmul_nt(left, coupling, mixed)
        _matmul(coupling, V, driven)  # T_uz V_j, then (T_uz V_j) T_uzᵀ
        _matmul_nt(driven, coupling, W)
        for a in range(n_u):
            for b in range(n_u):
                W[a, b] += mixed[a, b] + mixed[b, a]
        _copy(rigid, previous)
        for a in range(n_rigid):  # Σ_u at j + 1 from Σ_u at j
            for b in range(n_rigid):
                pv, vv = previous[a, n_rigid + b], previous[n_rigid + a, n_rigid + b]
                rigid[a, b] = previous[a, b] + (
                    W[a, b] + time_step * (pv + previous[b, n_rigid + a]) + time_step**2 * vv)
                rigid[a, n_rigid + b] = pv + (W[a, n_rigid + b] + time_step * vv)
                rigid[n_rigid + a, n_rigid + b] = vv + W[n_rigid + a, n_rigid + b]
        for a in range(n_rigid):  # Σ_vp = Σ_pvᵀ
            for b in range(n_rigid):
                rigid[n_rigid + a, b] = rigid[b, n_rigid + a]
    return joint
