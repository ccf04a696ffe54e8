"""Running study cases through a :class:`concurrent.futures.Executor`, with the result cache.

Three executors, one interface:

* ``workers=1``: :class:`SerialExecutor`, every case in this process (for debugging);
* ``workers=N`` (default ``os.cpu_count()``): a local :class:`~concurrent.futures.
  ProcessPoolExecutor`;
* ``scheduler="tcp://host:8786"``: a Dask distributed cluster,
  ``distributed.Client(address).get_executor()`` (optional extra ``vbi[dask]``).

Cases are small frozen dataclasses; :func:`run_case` (top level, so picklable) computes one.
Each case derives its random seeds from its own parameters, so the numbers do not depend on
the executor, the number of workers or the order of completion. Results are stored in the
cache by the calling process as each one arrives, so an interrupted run keeps what it finished.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import logging
import multiprocessing
import os
import re
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol

from vbi._checks import positive_int
from vbi.errors import MissingDependencyError, ParameterError, ParameterTypeError
from vbi.study.cache import CaseResult, ResultCache, case_parameters, wants_arrays

__all__ = ["SerialExecutor", "one_thread_per_process", "open_executor", "run_cases", "run_sharing",
           "scheduler_address"]

logger = logging.getLogger(__name__)


class SerialExecutor(cf.Executor):
    """An executor that runs each submitted call at once, in the calling thread."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._shutdown = False

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future:
        with self._lock:
            if self._shutdown:
                raise RuntimeError("cannot submit after shutdown")
        future: cf.Future = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - handed to the caller through the future
            future.set_exception(exc)
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            self._shutdown = True


@contextlib.contextmanager
def open_executor(workers: int | None = None, scheduler: str | None = None
                  ) -> Iterator[cf.Executor]:
    """An executor for study cases, closed on exit.

    Parameters
    ----------
    workers : int, optional
        Local worker processes; default ``os.cpu_count()``; 1 runs serially in this process.
        Must not be given with ``scheduler``.
    scheduler : str, optional
        Address of a Dask distributed scheduler (``"tcp://host:8786"``).
    """
    if scheduler is not None:
        scheduler = scheduler_address(scheduler)
        if workers is not None:
            raise ParameterTypeError(
                f"give workers or scheduler, not both (got workers={workers!r}, "
                f"scheduler={scheduler!r}): the cluster decides how many workers run"
            )
        try:
            import distributed
        except ImportError as exc:
            raise MissingDependencyError(
                "scheduler needs Dask distributed: pip install 'vbi[dask]'"
            ) from exc
        with distributed.Client(scheduler) as client:
            yield client.get_executor()
        return
    if workers is None:
        count = os.cpu_count() or 1
    else:
        count = positive_int("workers", workers)
    if count == 1:
        yield SerialExecutor()
        return
    with one_thread_per_process():
        context = multiprocessing.get_context("spawn")
        parent = logging.getLogger("vbi").getEffectiveLevel()
        level = parent if parent <= logging.INFO else logging.ERROR
        with cf.ProcessPoolExecutor(max_workers=count, mp_context=context,
                                    initializer=_worker_start,
                                    initargs=(level, os.getpid())) as pool:
            yield pool


#: Scheme of a Dask scheduler address (``distributed.comm``'s transports).
_ADDRESS = re.compile(r"^(?:(?:tcp|tls|ws|wss|ucx)://)?\[?[\w.\-:]+?\]?:\d{1,5}$|^inproc://\S+$")


def scheduler_address(address: Any) -> str:
    """``address`` if it has the form of a Dask scheduler address, else ParameterError.

    Accepted: ``[tcp|tls|ws|wss|ucx://]host:port`` (``host`` a name, IPv4 or ``[IPv6]``) and
    ``inproc://...``. Whether a scheduler answers there is found out on connecting.
    """
    if not isinstance(address, str) or not _ADDRESS.match(address.strip()):
        raise ParameterError(
            f"scheduler must be the address of a Dask scheduler, as tcp://HOST:PORT (e.g. "
            f"tcp://127.0.0.1:8786, printed by dask-scheduler), got {address!r}"
        )
    return address.strip()


#: How often a worker checks that the process that started it is alive [s].
PARENT_POLL = 0.5


def _worker_start(level: int, parent: int) -> None:
    """Set up a worker process: its logging (:func:`_worker_logging`) and its end with its
    parent (:func:`_exit_with_parent`)."""
    _worker_logging(level)
    _exit_with_parent(parent)


def _exit_with_parent(parent: int) -> None:
    """End this process as soon as the process ``parent`` (its creator) is gone.

    A pool's workers wait for work from their parent; if the parent is killed (SIGKILL, a
    crash) nobody tells them to stop and a worker in the middle of a long case would run on
    for ever. A daemon thread polls the parent id every :data:`PARENT_POLL` seconds: when the
    parent dies the worker is re-parented, ``os.getppid()`` changes and the thread ends the
    process with ``os._exit`` (no clean-up is owed to a dead parent). (Linux's
    ``prctl(PR_SET_PDEATHSIG)`` is not used: it fires when the *thread* that started the
    worker ends, which in a pool need not be the end of the parent.)
    """

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL)
        os._exit(1)

    threading.Thread(target=watch, name="vbi-parent-watch", daemon=True).start()


def _worker_logging(level: int) -> None:
    """Log vbi's records of a worker process to stderr at ``level``.

    Per-case warnings (an L-curve without a clear corner, ...) are counted in every study
    report, so workers log errors only unless the caller logs at INFO or below (``--verbose``).
    """
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("%(levelname)s: %(message)s"))
    log = logging.getLogger("vbi")
    log.handlers[:] = [handler]
    log.setLevel(level)
    log.propagate = False


#: Environment variables that set the thread count of the BLAS / OpenMP libraries, and that
#: of the identification (:mod:`vbi.identification._parallel`).
_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                     "VBI_THREADS")


@contextlib.contextmanager
def one_thread_per_process() -> Iterator[None]:
    """Let worker processes started in this context use one BLAS thread each, and one
    identification thread (``VBI_THREADS``: the workers fill the cores already).

    N worker processes each running a multi-threaded BLAS oversubscribe N cores (measured on
    2 cores: ``vbi study table4 --quick --workers 2`` 55 s with the default threads, 39 s with
    one). The libraries read these variables when they are loaded, so the workers are spawned
    (not forked from this process, whose BLAS is already loaded). A variable the user has set
    is left alone; the environment is restored on exit.
    """
    saved = {name: os.environ.get(name) for name in _THREAD_VARIABLES}
    for name, value in saved.items():
        if value is None:
            os.environ[name] = "1"
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)


class Progress(Protocol):
    """What :func:`run_cases` reports to: one ``update`` per finished case, then ``close``."""

    cached: int

    def update(self, *, cached: bool = False) -> None:
        """Count one finished case (``cached``: it came from the cache)."""

    def close(self) -> None:
        """The last case is done."""


#: Makes the progress display of a study: ``factory(total_cases, label)``.
ProgressFactory = Callable[[int, str], Progress]


def run_case(case: Any) -> CaseResult:
    """Compute one case (the registry of case functions lives in :mod:`vbi.study.cases`)."""
    from vbi.study.cases import compute

    return compute(case)


def run_sharing(cases: tuple) -> list[CaseResult]:
    """Compute cases that share one forward simulation, in order
    (:func:`vbi.study.cases.compute_sharing`)."""
    from vbi.study.cases import compute_sharing

    return compute_sharing(cases)


def _numbers(case: Any) -> tuple[str, str]:
    """What a case's numbers depend on: its type and key parameters (no output flags)."""
    return type(case).__name__, repr(sorted(case_parameters(case, keys_only=True).items()))


def _tasks(pending: list[Any], share: bool) -> list[tuple[Any, ...]]:
    """``pending`` as tasks: cases of one simulation key together (if ``share``), the largest
    tasks first (so that the long ones do not start last and leave a worker idle)."""
    if not share:
        return [(case,) for case in pending]
    from vbi.study.cases import simulation_key

    groups: dict[Any, list[Any]] = {}
    for case in pending:
        key = simulation_key(case)
        groups.setdefault(id(case) if key is None else key, []).append(case)
    return sorted((tuple(group) for group in groups.values()), key=len, reverse=True)


def run_cases(
    cases: Sequence[Any],
    executor: cf.Executor,
    cache: ResultCache | None = None,
    *,
    progress: Progress | None = None,
    function: Callable[[Any], CaseResult] = run_case,
    force: bool = False,
    share: bool = False,
    computed: set | None = None,
) -> dict[Any, CaseResult]:
    """Results of ``cases``: from the cache where stored, else computed on ``executor``.

    Duplicate cases are computed once, and so are cases that differ only in output flags
    (``keep_arrays``): the one that asks for arrays serves the others. Each new result is
    written to ``cache`` as soon as it arrives. If a case fails, the cases not yet started are
    cancelled, those that finished are still stored, and the first error is raised.
    ``function`` must be a top-level (picklable) callable ``case -> CaseResult``.
    ``force`` recomputes every case (and overwrites its cache entry).
    ``share`` (only with the default ``function``) computes the cases of one
    :func:`vbi.study.cases.simulation_key` as one task, from one forward simulation
    (:func:`run_sharing`): the same numbers, one simulation instead of several.
    ``computed``, if given, receives the cases computed here (not served by the cache).

    Returns
    -------
    dict
        Case -> :class:`~vbi.study.cache.CaseResult`, for every case given.
    """
    if share and function is not run_case:
        raise ParameterTypeError(
            f"share=True computes cases with vbi.study.cases.compute_sharing; it cannot be "
            f"combined with another function ({getattr(function, '__name__', function)!r})")
    unique = list(dict.fromkeys(cases))
    serves: dict[tuple[str, str], Any] = {}
    for case in unique:  # the case that computes each set of numbers (arrays if any asks)
        numbers = _numbers(case)
        if numbers not in serves or (wants_arrays(case) and not wants_arrays(serves[numbers])):
            serves[numbers] = case
    results: dict[Any, CaseResult] = {}
    pending = []
    for case in serves.values():
        stored = cache.get(case) if cache is not None and not force else None
        if stored is None:
            pending.append(case)
        else:
            results[case] = stored
    clients: dict[Any, list[Any]] = {case: [] for case in serves.values()}
    for case in unique:
        clients[serves[_numbers(case)]].append(case)

    def finish(case: Any, *, cached: bool) -> None:  # the result of every case it serves
        for other in clients[case]:
            results[other] = results[case]
            if progress is not None:
                progress.update(cached=cached)

    for case in list(results):
        finish(case, cached=True)
    logger.info("%d cases: %d cached, %d to compute", len(unique), len(unique) - len(pending),
                len(pending))
    tasks = _tasks(pending, share)
    failure: BaseException | None = None

    def collect(future: cf.Future, task: tuple) -> None:  # store a task's results, or its error
        nonlocal failure
        try:
            value = future.result()
        except BaseException as exc:  # noqa: BLE001 - re-raised once the others are stored
            failure = failure or exc
            return
        for case, result in zip(task, value if len(task) > 1 else [value], strict=True):
            if cache is not None:
                cache.put(case, result)
            results[case] = result
            if computed is not None:
                computed.update(clients[case])
            finish(case, cached=False)

    def submit(task: tuple) -> cf.Future:
        return (executor.submit(run_sharing, task) if len(task) > 1
                else executor.submit(function, task[0]))

    if isinstance(executor, SerialExecutor):
        # it computes at submit: one task at a time, each stored before the next starts (an
        # interrupted serial study keeps what it finished), none started after a failure
        for task in tasks:
            collect(submit(task), task)
            if failure is not None:
                break
    else:
        futures = {submit(task): task for task in tasks}
        try:
            for future in cf.as_completed(futures):
                collect(future, futures[future])
                if failure is not None:
                    for other in futures:
                        other.cancel()
        except BaseException:
            for future in futures:
                future.cancel()
            raise
    if failure is not None:
        # Every case that finished is stored: a rerun resumes from the ones still missing.
        raise failure
    return results
