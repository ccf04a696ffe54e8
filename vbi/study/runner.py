"""The study registry and :func:`run_study`: cases -> executor -> cache -> tables and report.

Layout of an output folder ``out``::

    out/.cache/              per-case results, shared by every study (so Table 5 and the
                             accuracy study reuse the Table 4 runs)
    out/<study>/report.md    the study's report, our numbers beside the paper's
    out/<study>/*.csv, *.md  its tables; runs.csv: every case, parameters and numbers
    out/<study>/*.png        its figures
    out/report.md            (study "all") links to every study's report
"""

from __future__ import annotations

import logging
import os
import platform
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

from vbi import _checks
from vbi.errors import ParameterTypeError
from vbi.study import (
    driveby,
    figures,
    grid,
    lab,
    lambda_rules,
    sweeps,
    trucks,
    trucks_report,
    uncertainty,
)
from vbi.study.cache import CaseResult, ResultCache, source_fingerprint
from vbi.study.executor import ProgressFactory, open_executor, run_case, run_cases
from vbi.study.report import runs_csv, write_text

__all__ = ["GROUPS", "STUDIES", "Study", "run_study"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Study:
    """One study: its cases and the report written from their results.

    Attributes
    ----------
    name : str
    title : str
    cases : callable
        ``cases(quick: bool) -> list`` of case dataclasses (:mod:`vbi.study.cases`).
    report : callable
        ``report(results: dict, folder: Path, quick: bool) -> str``: writes the tables and
        figures into ``folder`` and returns the Markdown body of the report.
    function : callable
        ``function(case) -> CaseResult`` (picklable); default the dispatch of
        :mod:`vbi.study.cases`.
    """

    name: str
    title: str
    cases: Callable[[bool], list]
    report: Callable[[Mapping[Any, CaseResult], Path, bool], str]
    function: Callable[[Any], CaseResult] = run_case


#: The studies, by name (``vbi study NAME``; ``"all"`` runs every one of them).
STUDIES: Mapping[str, Study] = MappingProxyType({
    study.name: study for study in (
        Study("table4", "Table 4: force RMSE per axle, 3 spans × 5 classes",
              grid.table4_cases, grid.table4_report),
        Study("table5", "Table 5: IRI of the true and identified profile under wheel 2",
              grid.table5_cases, grid.table5_report),
        Study("identify_accuracy", "Identification accuracy over the Table 4 grid (issue 4)",
              grid.table4_cases, grid.accuracy_report),
        Study("figures", "Figures 5–11: accelerations, forces, profiles and PSDs",
              figures.figures_cases, figures.figures_report),
        Study("lab", "Laboratory experiment, simulated (Figures 12–15)",
              lab.lab_cases, lab.lab_report),
        Study("speed", "Speed sweep, 10–30 m/s (beyond the paper)",
              sweeps.speed_cases, sweeps.speed_report),
        Study("vehicles", "Vehicles: tyre-stiffness mismatch, V1 / V2 and sampling rate",
              sweeps.vehicles_cases, sweeps.vehicles_report),
        Study("lambda_rules",
              "λ rules: L-curve, GCV and marginal likelihood, with ±2σ coverage (issue 8)",
              lambda_rules.lambda_rules_cases, lambda_rules.lambda_rules_report),
        Study("driveby", "Drive-by: bridge frequency per estimator, coverage, damage (issue 14)",
              driveby.driveby_cases, driveby.driveby_report, driveby.compute_driveby),
        Study("uncertainty",
              "Uncertainty: priors and λ rules, calibration of force, profile and IRI bands "
              "(issue 16)", uncertainty.uncertainty_cases, uncertainty.uncertainty_report),
        Study("uncertainty_subset",
              "Uncertainty, a subset: GCV, the road and the Matérn-3/2 prior on the Table 4 "
              "grid and the speed sweep, 3 seeds", uncertainty.subset_cases,
              uncertainty.subset_report),
        Study("trucks", "Trucks: the Table 4 grid for truck3 and truck5, and braking (issue 12)",
              trucks.trucks_cases, trucks_report.trucks_report, trucks.compute_truck),
    )
})


#: Named groups of studies (``vbi study NAME`` runs the group's studies in one pass).
#: ``core``: the paper's studies and the sweeps beyond it, minutes on two cores; ``all`` adds
#: the long studies (drive-by, uncertainty, trucks: tens of minutes to hours each).
GROUPS: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "core": ("table4", "table5", "identify_accuracy", "figures", "lab", "speed", "vehicles",
             "lambda_rules"),
})


def _machine() -> str:
    return (f"{platform.machine()}, {os.cpu_count()} logical CPUs, {platform.system()} "
            f"{platform.release()}, Python {platform.python_version()}")


class _Count:
    """Counts cached cases when no progress display is asked for."""

    def __init__(self) -> None:
        self.cached = 0

    def update(self, *, cached: bool = False) -> None:
        self.cached += int(cached)

    def close(self) -> None:
        pass


def _compute(studies: list[Study], quick: bool, executor, cache: ResultCache, force: bool,
             progress: ProgressFactory | None, label: str
             ) -> tuple[dict[str, dict], set, float]:
    """The results of every case of ``studies``, by study; the cases computed; the wall time.

    The studies whose cases run with the default case function are computed in one pass
    (:func:`run_cases` with ``share=True``): a crossing that several of them score (the Table 4
    grid: Table 4, the λ rules, the uncertainty study, the tyre mismatch) is simulated once,
    every case is computed once, and no study waits for the last case of the one before. The
    others run study by study with their own functions.
    """
    start = time.perf_counter()
    cases = {study.name: list(dict.fromkeys(study.cases(quick))) for study in studies}
    computed: set = set()
    results: dict[str, dict] = {}
    passes = [[s for s in studies if s.function is run_case]]
    passes += [[s] for s in studies if s.function is not run_case]
    for group in passes:
        if not group:
            continue
        every = list(dict.fromkeys(case for s in group for case in cases[s.name]))
        name = group[0].name if len(group) == 1 else label
        bar = _Count() if progress is None else progress(len(every), name)
        found = run_cases(every, executor, cache, progress=bar, force=force,
                          function=group[0].function, share=group[0].function is run_case,
                          computed=computed)
        bar.close()
        for s in group:
            results[s.name] = {case: found[case] for case in cases[s.name]}
    return results, computed, time.perf_counter() - start


def _report(study: Study, results: dict, computed: set, out: Path, quick: bool,
            compute_time: float, shared: bool) -> Path:
    """Write the tables, figures, runs.csv and report of one study; return the report."""
    import vbi

    start = time.perf_counter()
    folder = out / study.name
    folder.mkdir(parents=True, exist_ok=True)
    body = study.report(results, folder, quick)
    write_text(folder / "runs.csv", runs_csv(results))
    fresh = sum(case in computed for case in results)
    where = " (one pass shared by the studies of this run)" if shared else ""
    header = [
        f"# {study.title}", "",
        f"- size: {'quick' if quick else 'full'}; {len(results)} cases, "
        f"{len(results) - fresh} from the cache, {fresh} computed in this run",
        f"- wall time: {compute_time:.1f} s for the cases{where}, "
        f"{time.perf_counter() - start:.1f} s for the report",
        f"- vbi {vbi.__version__}; {_machine()}",
        f"- command: `vbi study {study.name}{' --quick' if quick else ''}`",
        "- every run's parameters and numbers: [runs.csv](runs.csv)", "",
    ]
    logger.info("study %s: %d cases, report in %.1f s", study.name, len(results),
                time.perf_counter() - start)
    return write_text(folder / "report.md", "\n".join(header) + "\n" + body + "\n")


def run_study(name: str, out: str | os.PathLike, *, quick: bool = False,
              workers: int | None = None, scheduler: str | None = None, force: bool = False,
              progress: ProgressFactory | None = None) -> Path:
    """Run a study (or a group of them: ``"all"``, :data:`GROUPS`) and write the reports.

    Parameters
    ----------
    name : str
        A key of :data:`STUDIES` or of :data:`GROUPS`, or ``"all"`` (every study).
    out : path
        Output folder (created); the case cache is ``out/.cache``.
    quick : bool
        The small size (CI): few seeds per cell.
    workers : int, optional
        Local worker processes (default ``os.cpu_count()``; 1: serial, in this process).
    scheduler : str, optional
        Address of a Dask distributed scheduler instead of local processes (``vbi[dask]``).
    force : bool
        Recompute every case, ignoring (and overwriting) cached results.
    progress : callable, optional
        ``progress(n_cases, label)`` makes the object that each finished case is
        reported to (``update(cached=...)``, ``close()``), e.g.
        :class:`vbi.cli.progress.ProgressBar`; default none. The label is the study's name,
        or the group's for the cases that the studies of a group compute together.

    Returns
    -------
    Path
        The report (``out/<name>/report.md``; ``out/report.md`` for a group or ``"all"``).
    """
    _checks.choice("name", name, (*STUDIES, *GROUPS, "all"))
    if not isinstance(quick, bool):
        raise ParameterTypeError(f"quick must be a bool, got {quick!r}")
    out = Path(out)
    cache = ResultCache(out / ".cache", version=_version())
    names = list(STUDIES) if name == "all" else list(GROUPS.get(name, (name,)))
    studies = [STUDIES[n] for n in names]
    with open_executor(workers, scheduler) as executor:
        start = time.perf_counter()
        results, computed, compute_time = _compute(studies, quick, executor, cache, force,
                                                   progress, name)
        reports = [_report(s, results[s.name], computed, out, quick, compute_time,
                           len(studies) > 1) for s in studies]
        elapsed = time.perf_counter() - start
    if name in STUDIES:
        return reports[0]
    lines = [f"# vbi study {name} ({'quick' if quick else 'full'} size)", "",
             f"{len(names)} studies in {elapsed:.1f} s on {_machine()}.", ""]
    lines += [f"- [{STUDIES[n].title}]({n}/report.md)" for n in names]
    return write_text(out / "report.md", "\n".join(lines) + "\n")


#: Modules that only report or serve the command line (they do not change a case's numbers):
#: left out of the source fingerprint, so that editing them does not recompute the cases.
_REPORT_ONLY = tuple(f"study/{name}.py" for name in (
    "__init__", "executor", "figures", "grid", "lab", "lambda_rules", "paper", "report",
    "runner", "script", "sweeps", "trucks_report", "uncertainty", "driveby_figures")) + (
    "cli/", "io.py", "plotting.py")


def _version() -> str:
    """vbi version + fingerprint of the code and shipped models the cases run."""
    import vbi
    import vbi.models

    package = Path(vbi.__file__).parent
    code = source_fingerprint(package, exclude=_REPORT_ONLY)
    models = source_fingerprint(Path(vbi.models.__file__).parent)
    return f"{vbi.__version__}+{code}.{models}"
