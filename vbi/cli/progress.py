"""Progress on the terminal for the command line: a stage timer and a progress bar.

:class:`Stages` times the stages of a command; :class:`ProgressBar` counts the cases of a
study (the study runner takes it as its progress callback; library code itself never draws).

Library code never writes to the terminal; the ``vbi`` command wraps each stage of its work
(simulate, identify, ...) in :meth:`Stages.stage`, which records the wall time of the stage
and, when switched on and the stream is a terminal, shows a line that counts the elapsed
seconds of the running stage, redrawn in place and replaced by the stage's time when it ends.
On anything else (a log file, a pipe) nothing is drawn; every finished stage is logged (level
INFO, logger ``vbi.progress``) instead, which ``vbi --verbose`` shows.
"""

from __future__ import annotations

import logging
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

__all__ = ["ProgressBar", "Stages"]

logger = logging.getLogger(__name__)


class Stages:
    """Time named stages, and show them on ``stream`` if ``enabled`` and it is a terminal.

    Parameters
    ----------
    enabled : bool
        Show the stages (the CLI switches this off with ``--quiet``).
    stream : text stream, optional
        Default ``sys.stderr``.
    interval : float, default 0.2 [s]
        Redraw interval.

    Attributes
    ----------
    times : dict of str to float [s]
        Wall time of every finished stage, in the order they ran.
    """

    def __init__(self, enabled: bool = True, stream: TextIO | None = None,
                 interval: float = 0.2) -> None:
        self.enabled = enabled
        self.stream = sys.stderr if stream is None else stream
        self.interval = interval
        self.times: dict[str, float] = {}

    @property
    def live(self) -> bool:
        """True if the stages are drawn: enabled, and the stream is a terminal."""
        isatty = getattr(self.stream, "isatty", None)
        return self.enabled and bool(isatty and isatty())

    @contextmanager
    def stage(self, name: str, detail: str = "", *, ticking: bool = True) -> Iterator[None]:
        """Run the block as stage ``name`` (``detail`` is shown beside it) and time it.

        ``ticking=False`` shows the stage's line without counting its seconds: no drawing
        thread runs during the block, so that the block may fork (:func:`vbi.cli.figures.render`).
        """
        label = f"{name} ({detail})" if detail else name
        started = time.perf_counter()
        stop = threading.Event()
        painter = None
        if self.live:
            def paint() -> None:
                while not stop.wait(self.interval):
                    elapsed = time.perf_counter() - started
                    self.stream.write(f"\r  {label} ... {elapsed:5.1f} s")
                    self.stream.flush()

            self.stream.write(f"  {label} ...")
            self.stream.flush()
            if ticking:
                painter = threading.Thread(target=paint, daemon=True)
                painter.start()
        outcome = "failed"
        try:
            yield
            outcome = "done"
        finally:
            stop.set()
            if painter is not None:
                painter.join()
            elapsed = time.perf_counter() - started
            if outcome == "done":
                self.times[name] = elapsed
            logger.info("%s: %s, %.2f s", label, outcome, elapsed)
            if self.live:
                # \033[K clears what is left of the longer running line.
                self.stream.write(f"\r  {label} ... {outcome}, {elapsed:.2f} s\033[K\n")
                self.stream.flush()


class ProgressBar:
    """``label [#####.....] done/total (cached) elapsed`` redrawn in place.

    Parameters
    ----------
    total : int
        Number of cases.
    label : str
        Text in front of the bar.
    stream : text stream, optional
        Where to draw; default ``sys.stderr``.
    enabled : bool
        False draws nothing (``--quiet``).
    width : int
        Characters of the bar.
    """

    def __init__(self, total: int, label: str = "cases", *, stream: TextIO | None = None,
                 enabled: bool = True, width: int = 30) -> None:
        self.total = int(total)
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.width = width
        self.done = 0
        self.cached = 0
        self._start = time.perf_counter()
        self._last_draw = -1.0

    def update(self, *, cached: bool = False) -> None:
        """Count one finished case (``cached``: it came from the cache)."""
        self.done += 1
        self.cached += int(cached)
        now = time.perf_counter()
        if self.done == self.total or now - self._last_draw >= 0.2:
            self._draw(now)

    def _draw(self, now: float) -> None:
        if not self.enabled or self.total == 0:
            return
        self._last_draw = now
        filled = round(self.width * self.done / self.total)
        bar = "#" * filled + "." * (self.width - filled)
        self.stream.write(
            f"\r{self.label} [{bar}] {self.done}/{self.total} ({self.cached} cached) "
            f"{now - self._start:6.1f} s"
        )
        self.stream.flush()

    def close(self) -> None:
        """End the line of the bar."""
        if self.enabled and self.total:
            self._draw(time.perf_counter())
            self.stream.write("\n")
            self.stream.flush()
