"""Threads for the independent pieces of one identification.

Some of an identification's work splits into pieces that do not depend on each other: the
likelihoods of the prior models on a λ grid (each (model, λ) pair is its own filter,
:func:`vbi.identification.road.log_likelihoods`), the shared-road likelihood at the λ that its
rule evaluates first (:func:`vbi.identification.shared_road.choose`), and its smoother's means
beside its force variances. Their compiled kernels release the GIL (``nogil``), so on a machine
with more than one core these pieces run at the same time in threads of one process; each
piece computes what it computes alone, so the results are bit-identical to one thread's
(``tests/test_parallel.py``).

The number of threads, by the environment variable ``VBI_THREADS``: unset, the CPUs this
process may run on (``os.sched_getaffinity``); ``1``, no threads. The study executors give
their worker processes one thread each (the workers already fill the cores). A piece of work
that runs in a thread of :func:`ordered_map` maps its own pieces in that thread, one after
the other (no threads within threads). The numpy paths run in the calling thread
(``threaded=False``: their many small calls hold the GIL). A process forked after the pool
started makes a pool of its own.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

from vbi.errors import ParameterError

__all__ = ["ENVIRONMENT_VARIABLE", "ordered_map", "split", "threads"]

#: The environment variable that sets the number of threads (a positive integer).
ENVIRONMENT_VARIABLE = "VBI_THREADS"

_Item = TypeVar("_Item")
_Result = TypeVar("_Result")
_local = threading.local()  # .inside: this thread runs a piece of ordered_map
_pool: ThreadPoolExecutor | None = None
_pool_size = 0
_pool_lock = threading.Lock()


def threads() -> int:
    """The number of threads an identification may run (``VBI_THREADS``, module docstring).

    Raises
    ------
    ParameterError
        If ``VBI_THREADS`` is set to something other than a positive integer.
    """
    value = os.environ.get(ENVIRONMENT_VARIABLE)
    if value is None or value.strip() == "":
        try:
            return max(1, len(os.sched_getaffinity(0)))
        except AttributeError:  # not on Linux
            return max(1, os.cpu_count() or 1)
    try:
        count = int(value)
    except ValueError:
        count = 0
    if count < 1:
        raise ParameterError(f"the environment variable {ENVIRONMENT_VARIABLE} must be a "
                             f"positive integer (the identification's threads), got {value!r}")
    return count


def _executor(size: int) -> ThreadPoolExecutor:
    """The process's thread pool of ``size`` threads (a new one when the size changes)."""
    global _pool, _pool_size
    with _pool_lock:
        if _pool is None or _pool_size != size:
            if _pool is not None:
                _pool.shutdown(wait=False)
            _pool = ThreadPoolExecutor(max_workers=size, thread_name_prefix="vbi-identify")
            _pool_size = size
        return _pool


def _forget_pool() -> None:
    """In a forked child: the parent's pool threads do not exist there (a pool that believes
    it has them would never run a piece), so the child makes its own."""
    global _pool, _pool_size, _pool_lock
    _pool, _pool_size, _pool_lock = None, 0, threading.Lock()
    _local.inside = False


os.register_at_fork(after_in_child=_forget_pool)


def _inside(function: Callable[[_Item], _Result], item: _Item) -> _Result:
    _local.inside = True
    try:
        return function(item)
    finally:
        _local.inside = False


def ordered_map(function: Callable[[_Item], _Result], items: Iterable[_Item], *,
                threaded: bool = True) -> list[_Result]:
    """``[function(item) for item in items]``, the items in threads (:func:`threads` of them
    at most) when ``threaded``, there are more than one of each and this is not itself a piece
    of work of a thread; the results in the items' order. An exception of a piece is raised
    here (that of the first item in order that raised), after every piece has ended.

    ``threaded`` False for work that holds the GIL: the numpy paths of the recursions (many
    small calls) ran slower in two threads than in one (the shared-road rule on the default
    record: 5.0 s against 3.5 s, session 15, measured while that path was threaded).
    """
    items = list(items)
    count = min(threads(), len(items))
    if not threaded or count < 2 or getattr(_local, "inside", False):
        return [function(item) for item in items]
    futures = [_executor(count).submit(_inside, function, item) for item in items]
    errors = [future.exception() for future in futures]  # waits for every piece
    for error in errors:
        if error is not None:
            raise error
    return [future.result() for future in futures]


def split(n_items: int, minimum: int = 1) -> list[slice]:
    """Contiguous slices of ``range(n_items)``, one per thread of :func:`threads` (fewer when
    a slice would hold fewer than ``minimum`` items, one when in a piece of work of a thread),
    their lengths as equal as they can be."""
    count = 1 if getattr(_local, "inside", False) else min(threads(), n_items // max(minimum, 1))
    count = max(count, 1)
    edges = [round(k * n_items / count) for k in range(count + 1)]
    return [slice(edges[k], edges[k + 1]) for k in range(count)]
