"""Figures written by the ``vbi`` commands (matplotlib imported lazily, Agg backend)."""

from __future__ import annotations

import math
import os
import pickle
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vbi import io
from vbi.cli.common import lcurve_fallback
from vbi.cli.report import lam_text


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (files only, never a window)."""
    import matplotlib

    matplotlib.use("Agg")  # files only, never a window
    import matplotlib.pyplot as plt

    return plt


#: Bytes of a child's error report that :func:`render` reads (a pickled exception).
_REPORT_BYTES = 1 << 20


def _single_threaded() -> bool:
    """True if this process runs one thread (Linux: ``/proc/self/status``), so that a fork
    copies no lock another thread may hold; False where that cannot be read."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Threads:"):
                    return int(line.split()[1]) == 1
    except (OSError, ValueError):
        pass
    return False


def forking_pays() -> bool:
    """True where :class:`Background` forks: Linux, two or more cores, and this process
    running one thread (a fork would copy the locks other threads hold)."""
    return (sys.platform.startswith("linux") and hasattr(os, "fork")
            and (os.cpu_count() or 1) > 1 and _single_threaded())


class Background:
    """Figure jobs run by one forked child while this process goes on, or later, here.

    matplotlib draws in one thread (the GIL is held while Agg renders), and a figure of
    ``vbi run`` takes 0.3–0.9 s to draw, so on a machine with two or more cores jobs that
    need only what exists already are given to a child: it runs them, writes their files
    (atomically, as every job does) and exits. :meth:`wait` waits for it and raises the first
    failure of its jobs; where the child was not forked (``parallel`` false, see
    :func:`forking_pays`), :meth:`wait` runs the jobs here instead, in order.

    Parameters
    ----------
    jobs : sequence of callables
        Each takes no argument and writes its figure.
    parallel : bool, optional
        Fork (True, where ``os.fork`` exists) or not (False); default :func:`forking_pays`.
    """

    def __init__(self, jobs: Sequence[Callable[[], None]], *,
                 parallel: bool | None = None) -> None:
        self._jobs = list(jobs)
        self._pid: int | None = None
        if parallel is None:
            parallel = forking_pays()
        if not (parallel and hasattr(os, "fork") and self._jobs):
            return
        read_end, write_end = os.pipe()
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:  # the child: its jobs, a report of the first failure, and out (no cleanup)
            os.close(read_end)
            status = 0
            try:
                for job in self._jobs:
                    job()
            except BaseException as error:  # reported to the parent, which raises it
                status = 1
                try:
                    report = pickle.dumps(error)
                except Exception:
                    report = pickle.dumps(RuntimeError(f"{type(error).__name__}: {error}"))
                os.write(write_end, report[:_REPORT_BYTES])
            finally:
                os._exit(status)
        os.close(write_end)
        self._pid, self._reader, self._jobs = pid, read_end, []

    @property
    def forked(self) -> bool:
        """Whether a child runs the jobs (until :meth:`wait` or :meth:`abandon`)."""
        return self._pid is not None

    def _reap(self) -> BaseException | None:
        """Wait for the child; its failure, if any."""
        if self._pid is None:
            return None
        with os.fdopen(self._reader, "rb") as reader:
            report = reader.read(_REPORT_BYTES)
        _, status = os.waitpid(self._pid, 0)
        self._pid = None
        if status == 0:
            return None
        try:
            return pickle.loads(report)
        except Exception:
            return RuntimeError(f"a figure process failed (exit status {status})")

    def wait(self) -> None:
        """Finish the jobs: wait for the child (and raise its failure) or run them here."""
        jobs, self._jobs = self._jobs, []
        for job in jobs:
            job()
        error = self._reap()
        if error is not None:
            raise error

    def abandon(self) -> None:
        """Wait for the child, ignoring its outcome, and drop jobs not run (on a failure
        elsewhere: the child must not write into a folder that is being removed)."""
        self._jobs = []
        self._reap()


def render(jobs: Sequence[Callable[[], None]], *, parallel: bool | None = None) -> None:
    """Run the figure jobs, each drawing and writing one figure, on two processes if it pays.

    Every other job from the second on goes to a forked child (:class:`Background`), the
    others (the first, the largest by the caller's order, among them) run here; a job that
    fails in the child raises its exception here, after both have finished. Serially, in
    order, where :func:`forking_pays` is false or for fewer than two jobs.

    Parameters
    ----------
    jobs : sequence of callables
        Each takes no argument and writes its figure.
    parallel : bool, optional
        Force (True) or forbid (False) the child; default decide as above. True still
        runs serially where ``os.fork`` does not exist.
    """
    jobs = list(jobs)
    if parallel is None:
        parallel = len(jobs) > 1 and forking_pays()
    if not parallel or not hasattr(os, "fork") or len(jobs) < 2:
        for job in jobs:
            job()
        return
    background = Background(jobs[1::2], parallel=True)
    try:
        for job in jobs[0::2]:
            job()
    except BaseException:
        background.abandon()
        raise
    background.wait()


#: Margins [inch] of the fixed layout: room for the tick labels, an axis label and a title.
FIXED_MARGINS = {"left": 0.9, "right": 0.25, "bottom": 0.6, "top": 0.4, "gap": 0.65}


def fixed_layout(figure) -> None:
    """Place a figure's grid of axes with :data:`FIXED_MARGINS`.

    A fixed layout costs nothing to compute, where ``tight_layout`` measures every tick label
    of every axes first, about as long as drawing the figure (``benchmarks/bench_run.py``).
    """
    width, height = figure.get_size_inches()
    n_rows = figure.axes[0].get_subplotspec().get_gridspec().nrows
    m = FIXED_MARGINS
    axes_height = (height - m["bottom"] - m["top"] - (n_rows - 1) * m["gap"]) / n_rows
    figure.subplots_adjust(left=m["left"] / width, right=1.0 - m["right"] / width,
                           bottom=m["bottom"] / height, top=1.0 - m["top"] / height,
                           hspace=m["gap"] / axes_height)


def save(plt, figure, path: Path, force: bool, *, layout: str = "tight") -> None:
    """Write ``figure`` to ``path`` atomically, then close it.

    ``layout`` is ``"tight"`` (``figure.tight_layout()``) or ``"fixed"`` (:func:`fixed_layout`).
    """
    if layout == "tight":
        figure.tight_layout()
    else:
        fixed_layout(figure)
    try:
        io.write_figure(path, figure, force=force)
    finally:
        plt.close(figure)


def lcurve_figure(plt, identification, path: Path, force: bool) -> None:
    """Write the L-curve plot if the identification has one."""
    lcurve = identification.lcurve
    if lcurve is None or not (np.asarray(lcurve.residual_norm) > 0.0).all():
        return  # no L-curve, or one that a log-log plot cannot show (a record of zeros)
    from vbi.plotting import plot_lcurve

    lam = np.asarray(lcurve.lam, dtype=float)
    chosen = int(np.argmin(np.abs(np.log(lam) - math.log(identification.lam))))
    figure, ax = plt.subplots(figsize=(5.5, 4.5))
    plot_lcurve(lcurve.residual_norm, lcurve.solution_norm, corner=int(lcurve.corner),
                chosen=chosen if chosen != int(lcurve.corner) else None, ax=ax)
    text = lam_text(identification.lam, identification.lam_rule,
                    lcurve_fallback(identification))
    ax.set_title(f"L-curve, {lam.size} values of λ; {text}", fontsize=8)
    save(plt, figure, path, force, layout="fixed")


def force_figure(plt, identification, path: Path, force: bool, true=None) -> None:
    """Identified axle forces [N] (with ±2σ if known, and ``true`` if given), one per axle."""
    from vbi.plotting import plot_force

    n_axles = identification.forces.shape[1]
    figure, axes = plt.subplots(n_axles, 1, sharex=True, figsize=(8, 2.6 * n_axles),
                                squeeze=False)
    std = identification.force_std
    for i, ax in enumerate(axes[:, 0]):
        plot_force(identification.time, identification.forces[:, i],
                   None if true is None else true[:, i],
                   None if std is None else std[:, i], axle=i + 1, ax=ax)
    save(plt, figure, path, force, layout="fixed")


def profile_psd_figure(plt, pairs: Sequence[tuple[Any, str]], path: Path, force: bool,
                       raw: bool = False) -> None:
    """Profiles against distance (top, drift corrected unless ``raw``) and their PSD with the
    ISO class limits (bottom).

    Accelerations do not determine the vehicle's rigid-body motion, so an identified profile
    carries a drift (paper §3.2); each profile is drawn relative to its chord between its ends
    (:meth:`vbi.Profile.drift_corrected`, vbi's one drift reference). The PSD detrends
    linearly anyway and the IRI does not respond to a constant grade.
    """
    from vbi.plotting import plot_profiles, plot_psd

    profiles = [profile for profile, _ in pairs]
    labels = [label for _, label in pairs]
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(8, 8))
    if raw:
        plot_profiles(profiles, labels, ax=top)
        top.set_title("each profile as identified (raw: with its drift)", fontsize=9)
    else:
        plot_profiles([profile.drift_corrected() for profile in profiles], labels, ax=top)
        top.set_title("each profile relative to its chord between its ends", fontsize=9)
    plot_psd(profiles, labels, ax=bottom)
    save(plt, figure, path, force, layout="fixed")
