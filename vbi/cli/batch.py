"""``vbi identify FILES... --workers N | --scheduler ADDRESS``: a fleet of records.

Each record is identified as a single ``vbi identify FILE`` would do it (the same options,
:func:`vbi.cli.identify.command_identify`), through the executors of the studies
(:func:`vbi.study.executor.open_executor`: one process, a local pool of worker processes, or a
Dask cluster; ``--scheduler local`` starts a ``distributed.LocalCluster`` on this machine). Every
record gets its own output folder under ``--out`` (:func:`folder_names`), written all at once
or not at all (:class:`vbi.cli.common.Outputs`), and one row of ``summary.csv`` (:func:`fields`).

Resuming: each record's ``summary.json`` stores a key (:func:`record_key`: the SHA-256 of the
record file's bytes, of the options that change its results, of the vehicle file and of vbi's
version and code), so a re-run skips every record whose folder holds a complete result of the
same key (status ``cached``); ``--force`` identifies every record again. A folder that holds the
outputs of another key (a changed record, other options, another vbi) is not overwritten
without ``--force``: that record fails and says so.

A record that fails (a malformed file, a check of :mod:`vbi.records`, an internal error) is
reported with its message in ``summary.csv`` and on stderr; the others go on. The command then
exits with status 3 (:data:`vbi.cli.common.EXIT_PARTIAL`). Options that are wrong for every
record (``--workers 0``, a scheduler that is not an address, an unknown vehicle, a missing
file) stop the command with status 2 before any record starts.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import contextlib
import copy
import hashlib
import json
import logging
import os
import re
import sys
import threading
import time
import warnings
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import vbi
from vbi import io
from vbi.cli import identify
from vbi.cli.common import InputError, PartialFailure, check_folder, execute
from vbi.cli.options import positive_integer, text_option
from vbi.cli.progress import ProgressBar, Stages
from vbi.errors import (
    MissingDependencyError,
    ModelNotFoundError,
    ParameterError,
    ParameterTypeError,
)

__all__ = ["RecordOutcome", "RecordTask", "add_parser", "command", "fields", "folder_names",
           "identify_record", "record_key"]

logger = logging.getLogger("vbi.cli")

#: ``--scheduler`` value that starts a Dask ``LocalCluster`` on this machine.
LOCAL_SCHEDULER = "local"
#: Name of the fleet's summary table in ``--out``.
SUMMARY_TABLE = "summary.csv"
#: Options that do not change a record's results (left out of :func:`record_key`).
_NOT_IN_KEY = frozenset({"files", "file", "out", "force", "quiet", "verbose", "workers",
                         "scheduler", "handler", "outputs", "command"})


def add_parser(commands: argparse._SubParsersAction) -> None:
    """Add ``identify`` (:func:`vbi.cli.identify.add_parser`) with the fleet options."""
    ident = identify.add_parser(commands)
    ident.add_argument("--workers", type=positive_integer, metavar="N",
                       help="several records: identify them in N worker processes (1: one "
                            "after the other in this process); with --scheduler local, the "
                            "number of Dask workers")
    ident.add_argument("--scheduler", type=text_option, metavar="ADDRESS",
                       help="several records: run them on the dask.distributed scheduler at "
                            "ADDRESS (tcp://HOST:PORT), or on a LocalCluster started here "
                            f"('{LOCAL_SCHEDULER}')")
    ident.set_defaults(handler=command)


def is_fleet(args: argparse.Namespace) -> bool:
    """True for a fleet: several files, or ``--workers`` / ``--scheduler`` given."""
    return len(args.files) > 1 or args.workers is not None or args.scheduler is not None


def command(args: argparse.Namespace, stages: Stages) -> dict[str, Any] | None:
    """``vbi identify FILES...``: one record as before, or a fleet of records."""
    if not is_fleet(args):
        args.file = args.files[0]
        return identify.command_identify(args, stages)
    tasks, rows, n_axles = _plan(args)
    started = time.perf_counter()
    outcomes = _run(tasks, args, stages)
    wall = time.perf_counter() - started
    for task in tasks:
        rows[task.name] = summary_row(task, outcomes[task.name])
    table = args.out / SUMMARY_TABLE
    io.write_table_csv(table, fields(n_axles), list(rows.values()), force=True)
    failed = [row for row in rows.values() if row["status"] == "failed"]
    if not args.quiet:
        print_fleet(list(rows.values()), wall, table)
    if failed:
        raise PartialFailure(f"{len(failed)} of {len(rows)} records failed (first: "
                             f"{failed[0]['record']}: {failed[0]['error']}); the others are "
                             f"written; see {table}")
    return None


# ----------------------------------------------------------------------------- plan
@dataclass(frozen=True)
class RecordTask:
    """One record of a fleet: what a worker needs to identify it.

    Attributes
    ----------
    name : str
        Its output folder's name under ``--out`` (:func:`folder_names`).
    file : Path
        The record file (absolute).
    out : Path
        Its output folder (absolute).
    key : str
        :func:`record_key` of the record and its options.
    args : argparse.Namespace
        The options of ``vbi identify`` (every record gets the same).
    """

    name: str
    file: Path
    out: Path
    key: str
    args: argparse.Namespace


def _plan(args: argparse.Namespace
          ) -> tuple[list[RecordTask], dict[str, dict[str, Any] | None], int]:
    """Check every option and file (before any work), name the folders, find what is done.

    Returns the records to identify, a row per record in the order given (filled for those
    already done, status ``cached``, or refused, ``failed``; None for the others) and the
    vehicle's number of axles.
    """
    _check_scheduler(args.workers, args.scheduler)
    check_folder(args.out)
    vehicle = vbi.load_vehicle(args.vehicle)  # an unknown one stops the fleet, not each record
    identify.check_options(args)
    files = [Path(path) for path in args.files]
    for path in files:
        io.check_record_file(path)
    resolved = [path.resolve() for path in files]
    repeated = sorted(str(path) for path, count in Counter(resolved).items() if count > 1)
    if repeated:
        raise InputError(f"record file(s) given more than once: {', '.join(repeated)}")
    out = args.out.resolve()
    base = copy.copy(args)
    for name in ("outputs", "handler", "files"):
        base.__dict__.pop(name, None)
    vehicle_file = Path(args.vehicle)
    vehicle_digest = ""
    if vehicle_file.is_file():  # a TOML file: the workers may run elsewhere (absolute path)
        base.vehicle = str(vehicle_file.resolve())
        vehicle_digest = _file_digest(vehicle_file)
    options = {name: value for name, value in vars(base).items() if name not in _NOT_IN_KEY}
    if vehicle_digest:  # the file's content, wherever it is
        options["vehicle"] = f"file with SHA-256 {vehicle_digest}"
    version = _code_version()
    tasks, rows = [], {}
    for path, name in zip(resolved, folder_names(resolved), strict=True):
        key = record_key(_file_digest(path), options, vehicle_digest, version)
        task = RecordTask(name, path, out / name, key, base)
        rows[name] = None
        done = _stored_summary(task.out)
        if done is not None and not args.force:
            if done.get("batch", {}).get("key") == key:
                rows[name] = summary_row(task, RecordOutcome(name, "cached", done))
                continue
            rows[name] = summary_row(task, RecordOutcome(
                name, "failed", error=f"{task.out} holds the outputs of another run (another "
                "record file, other options or another vbi version); --force replaces them"))
            continue
        tasks.append(task)
    return tasks, rows, vehicle.n_axles


def _check_scheduler(workers: int | None, scheduler: str | None) -> None:
    """Refuse a scheduler that is not an address, or one given with ``--workers``."""
    if scheduler is None:
        return
    if scheduler != LOCAL_SCHEDULER:
        from vbi.study.executor import scheduler_address

        scheduler_address(scheduler)
        if workers is not None:
            raise InputError(f"give --workers or --scheduler {scheduler}, not both: the cluster "
                             f"decides how many workers run (--workers N sets the size of "
                             f"--scheduler {LOCAL_SCHEDULER})")
    try:
        import distributed  # noqa: F401 - only checked here, used by the executor
    except ImportError as exc:
        raise MissingDependencyError(
            "--scheduler needs Dask distributed: pip install 'vbi[dask]'") from exc


def folder_names(paths: Sequence[Path]) -> list[str]:
    """Output folder name of each record file (the paths absolute): its name without the
    extension.

    Where several records would get the same folder (compared case-insensitively, for file
    systems that are), each of them gets its file name with the extension instead
    (``run.csv`` -> ``run_csv``), then, while that still collides, the names of its parent
    folders in front, one more at a time (``a/run.csv`` -> ``a_run_csv``). Characters other
    than letters, digits, ``-``, ``_`` and ``.`` become ``_``. The names depend only on the set
    of files given, not on their order. No record is named like the summary table.
    """
    parts = [[part for part in Path(path).parts if part not in ("/", "\\")] for path in paths]
    level = [0] * len(paths)

    def name(i: int) -> str:
        file_name = Path(parts[i][-1])
        if level[i] == 0:
            return _safe(file_name.stem)
        parents = parts[i][max(0, len(parts[i]) - level[i]):-1]
        return _safe("_".join([*parents, f"{file_name.stem}_{file_name.suffix.lstrip('.')}"]))

    names = [name(i) for i in range(len(paths))]
    while True:
        folded = [text.lower() for text in names]
        counts = Counter(folded)
        clashing = [i for i, text in enumerate(folded)
                    if counts[text] > 1 or text == SUMMARY_TABLE]
        if not clashing:
            return names
        for i in clashing:
            if level[i] >= len(parts[i]):
                raise InputError(f"cannot give {paths[i]} an output folder of its own")
            level[i] += 1
            names[i] = name(i)


def _safe(text: str) -> str:
    """``text`` with every character but letters, digits, ``-``, ``_``, ``.`` as ``_``."""
    return re.sub(r"[^\w.\-]", "_", text).strip(".") or "record"


def record_key(record: str, options: dict[str, Any], vehicle: str, version: str) -> str:
    """SHA-256 hex key of a record file's SHA-256 (hex), the options that change its results
    (JSON, sorted), the vehicle file's SHA-256 (empty for a shipped vehicle) and vbi's version
    text."""
    digest = hashlib.sha256()
    for part in (record, json.dumps(options, sort_keys=True, default=str), vehicle, version):
        digest.update(part.encode("utf-8") + b"\0")
    return digest.hexdigest()


def _file_digest(path: Path) -> str:
    """SHA-256 hex digest of a file's bytes (read in 1 MiB blocks)."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _code_version() -> str:
    """vbi's version and the fingerprint of its code and shipped models."""
    import vbi.models
    from vbi.study.cache import source_fingerprint

    code = source_fingerprint(Path(vbi.__file__).parent)
    models = source_fingerprint(Path(vbi.models.__file__).parent)
    return f"{vbi.__version__}+{code}.{models}"


def _stored_summary(folder: Path) -> dict[str, Any] | None:
    """The ``summary.json`` in ``folder`` (a record done earlier), or None."""
    try:
        return json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


# ----------------------------------------------------------------------------- run
@dataclass(frozen=True)
class RecordOutcome:
    """What became of one record.

    Attributes
    ----------
    name : str
        Its folder name.
    status : {"ok", "cached", "failed"}
    summary : dict, optional
        Its ``summary.json`` (status ok or cached).
    error : str, optional
        Why it failed, as the single command would print it.
    messages : list of str
        Warnings logged while it ran.
    cpu : float [s]
        CPU time of the process that ran it, during the record.
    """

    name: str
    status: str
    summary: dict[str, Any] | None = None
    error: str | None = None
    messages: list[str] = field(default_factory=list)
    cpu: float = 0.0


#: One record at a time in a process: pyplot's state and the capture of the log are global to
#: the process (a Dask worker with several threads runs its records one after the other).
_ONE_RECORD = threading.Lock()


def identify_record(task: RecordTask) -> RecordOutcome:
    """Identify one record into its folder (top level: runs in a worker process).

    Never raises for a problem of the record: the outcome says what went wrong.
    """
    with _ONE_RECORD:
        return _identify_record(task)


def _identify_record(task: RecordTask) -> RecordOutcome:
    args = copy.copy(task.args)
    args.file, args.out = task.file, task.out
    args.quiet = True  # the fleet prints one table; warnings are collected below

    def handler(namespace: argparse.Namespace, stages: Stages) -> dict[str, Any]:
        summary = identify.command_identify(namespace, stages)
        summary["batch"] = {"key": task.key, "record": task.name}
        return summary

    args.handler = handler
    started = time.process_time()
    with _collected() as messages:
        try:
            summary, _ = execute(args, Stages(enabled=False))
        except (InputError, ParameterError, ParameterTypeError, ModelNotFoundError,
                MissingDependencyError) as exc:
            return RecordOutcome(task.name, "failed", error=" ".join(str(exc).split()),
                                 messages=messages, cpu=time.process_time() - started)
        except OSError as exc:
            where = f"{str(exc.filename)!r}: " if exc.filename else ""
            return RecordOutcome(task.name, "failed", error=f"{where}{exc.strerror or exc}",
                                 messages=messages, cpu=time.process_time() - started)
        except Exception as exc:  # noqa: BLE001 - reported as the record's failure
            first = str(exc).splitlines()[0] if str(exc) else ""
            return RecordOutcome(task.name, "failed",
                                 error=f"internal error: {type(exc).__name__}: {first}",
                                 messages=messages, cpu=time.process_time() - started)
    return RecordOutcome(task.name, "ok", _plain(summary), messages=messages,
                         cpu=time.process_time() - started)


def _plain(summary: dict[str, Any]) -> dict[str, Any]:
    """The summary as its JSON file holds it (plain values, picklable anywhere)."""
    return json.loads(json.dumps(io._jsonable(summary)))


class _ListHandler(logging.Handler):
    def __init__(self, messages: list[str]) -> None:
        super().__init__(logging.WARNING)
        self.messages = messages

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


@contextlib.contextmanager
def _collected() -> Iterator[list[str]]:
    """Collect vbi's warnings (log records and Python warnings) of one record in a list."""
    messages: list[str] = []
    log = logging.getLogger("vbi")
    saved = log.handlers[:], log.level, log.propagate
    log.handlers[:] = [_ListHandler(messages)]
    log.setLevel(logging.WARNING)
    log.propagate = False
    try:
        with warnings.catch_warnings(record=True) as caught:
            yield messages
        for warning in caught:
            if issubclass(warning.category, RuntimeWarning):
                messages.append(f"numerical problem in the computation ({warning.message})")
            else:
                messages.append(str(warning.message))
    finally:
        log.handlers[:], level, log.propagate = saved
        log.setLevel(level)


def _run(tasks: Sequence[RecordTask], args: argparse.Namespace,
         stages: Stages) -> dict[str, RecordOutcome]:
    """Identify ``tasks`` on the executor of ``--workers`` / ``--scheduler``."""
    outcomes: dict[str, RecordOutcome] = {}
    if not tasks:
        return outcomes
    bar = ProgressBar(len(tasks), "records", stream=stages.stream, enabled=stages.live)
    with _executor(args.workers, args.scheduler) as executor:
        futures = {executor.submit(identify_record, task): task for task in tasks}
        try:
            for future in cf.as_completed(futures):
                task = futures[future]
                try:
                    outcome = future.result()
                except Exception as exc:  # noqa: BLE001 - a worker lost, a pickling failure
                    outcome = RecordOutcome(task.name, "failed", error=(
                        f"internal error: {type(exc).__name__}: {exc}"))
                outcomes[task.name] = outcome
                _report(task, outcome)
                bar.update()
        except BaseException:
            for future in futures:
                future.cancel()
            raise
        finally:
            bar.close()
    return outcomes


@contextlib.contextmanager
def _executor(workers: int | None, scheduler: str | None) -> Iterator[cf.Executor]:
    """:func:`vbi.study.executor.open_executor`, or a LocalCluster for ``--scheduler local``."""
    from vbi.study.executor import one_thread_per_process, open_executor

    if scheduler != LOCAL_SCHEDULER:
        with open_executor(workers=workers, scheduler=scheduler) as executor:
            yield executor
        return
    import distributed

    # Dask's nannies start each worker with one BLAS thread (distributed's configuration
    # nanny.pre-spawn-environ sets OMP/MKL/OPENBLAS_NUM_THREADS=1); the workers inherit
    # VBI_THREADS=1 (one identification thread) from this process while the cluster runs.
    count = workers if workers is not None else (os.cpu_count() or 1)
    with one_thread_per_process(), distributed.LocalCluster(
            n_workers=count, threads_per_worker=1, processes=True,
            dashboard_address=None) as cluster:
        with open_executor(scheduler=cluster.scheduler_address) as executor:
            yield executor


def _report(task: RecordTask, outcome: RecordOutcome) -> None:
    """Log one finished record's warnings and failure."""
    for message in outcome.messages:
        logger.warning("record %s: %s", task.name, message)
    if outcome.status == "failed":
        logger.error("record %s (%s) failed: %s", task.name, task.file, outcome.error)


# ----------------------------------------------------------------------------- summary
#: Columns of ``summary.csv``; ``iri_axle<i>`` etc. repeat per axle (:func:`summary_row`).
FIELDS_HEAD = ["record", "file", "status", "folder", "n_samples", "fs", "speed",
               "speed_source", "speed_factor", "speed_factor_std", "lam", "lam_rule"]
FIELDS_AXLE = ["iri_axle{i}", "iri_segments_axle{i}", "iri_segment_max_axle{i}",
               "iso_class_axle{i}"]
FIELDS_TAIL = ["seconds", "warnings", "error"]


def summary_row(task: RecordTask, outcome: RecordOutcome) -> dict[str, Any]:
    """One row of ``summary.csv``: the record, its status, λ, speed and speed check, IRI per
    axle (overall, number of segments and the largest segment IRI [m/km], ISO class),
    wall time [s], warnings and the error of a failed record."""
    row: dict[str, Any] = {"record": task.name, "file": str(task.file), "status": outcome.status,
                           "folder": str(task.out), "error": outcome.error or "",
                           "warnings": len(outcome.messages)}
    summary = outcome.summary
    if summary is None:
        return row
    check = summary.get("speed_check") or {}
    row.update({
        "n_samples": summary["n_samples"], "fs": summary["fs"], "speed": summary["speed"],
        "speed_source": summary["speed_source"], "speed_factor": check.get("factor", ""),
        "speed_factor_std": check.get("std", ""), "lam": summary["lam"],
        "lam_rule": summary["lam_rule"] or "",
        "seconds": summary["times"].get("total", ""),
    })
    for axle in summary["axles"]:
        i = axle["axle"]
        segments = axle["segments"] or []
        row[f"iri_axle{i}"] = "" if axle["iri"] is None else axle["iri"]
        row[f"iri_segments_axle{i}"] = len(segments)
        row[f"iri_segment_max_axle{i}"] = max((s["iri"] for s in segments), default="")
        row[f"iso_class_axle{i}"] = axle["iso_class"] or ""
    return row


def fields(n_axles: int) -> list[str]:
    """The columns of ``summary.csv`` for a vehicle of ``n_axles`` axles."""
    axles = [name.format(i=i) for i in range(1, n_axles + 1) for name in FIELDS_AXLE]
    return [*FIELDS_HEAD, *axles, *FIELDS_TAIL]


def print_fleet(rows: Sequence[dict[str, Any]], wall: float, table: Path) -> None:
    """Print one line per record and the counts of each status."""
    for row in rows:
        if row["status"] == "failed":
            print(f"{row['record']}: failed: {row['error']}")
            continue
        iri = ", ".join(f"{value:.3g}" for name, value in row.items()
                        if re.fullmatch(r"iri_axle\d+", name) and value != "")
        check = (f", speed check {row['speed_factor']:.4f}" if row.get("speed_factor") != ""
                 else "")
        print(f"{row['record']}: {row['status']}, λ = {row['lam']:.3g}, IRI {iri or 'n/a'} "
              f"m/km{check}")
    counts = {status: sum(row["status"] == status for row in rows)
              for status in ("ok", "cached", "failed")}
    print(f"{len(rows)} records: {counts['ok']} identified, {counts['cached']} cached, "
          f"{counts['failed']} failed in {wall:.1f} s; table {table}")
    sys.stdout.flush()
