"""Exit-status policy, output-folder checks and the steps shared by the ``vbi`` commands.

Light to import (no numpy: :mod:`vbi.io` is imported where files are written), so that
:func:`vbi.cli.main` can set the BLAS threads before a command loads numpy.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import vbi
from vbi.errors import ParameterError

#: Exit status of a usage or input error.
EXIT_INPUT = 2
#: Exit status of an internal failure.
EXIT_INTERNAL = 1
#: Exit status of a fleet of records (``vbi identify FILES...``) of which some failed.
EXIT_PARTIAL = 3

#: Units of the quantities in the JSON summaries (written into each summary).
SUMMARY_UNITS = {
    "speed": "m/s", "fs": "Hz", "approach": "m", "snr_db": "dB", "noise_std": "m/s^2",
    "lam": "(m/s^2)^2/N^2", "force_rmse_percent": "% of the peak true dynamic force",
    "iri": "m/km", "iri_true": "m/km", "iri_identified": "m/km", "iri_error_percent": "%",
    "iri_range": "m", "range": "m", "spacing": "m", "start": "m", "end": "m", "segment_length": "m",
    "gd_n0": "m^3", "times": "s", "duration": "s", "distance": "m",
}


class InputError(Exception):
    """A usage or input problem found by the command line itself (exit status 2)."""


class PartialFailure(Exception):
    """Some records of a fleet failed; the others were written (exit status 3)."""


def check_folder(out: Path) -> None:
    """Refuse an output folder that is an existing file or that cannot be written."""
    if out.exists() and not out.is_dir():
        raise InputError(f"output folder {str(out)!r} exists and is not a folder")
    if out.is_dir() and not os.access(out, os.W_OK | os.X_OK):
        raise InputError(f"output folder {str(out)!r} is not writable")


class Outputs:
    """All the files of one command: written to a staging folder, moved into ``out`` together.

    :meth:`plan` checks the names against ``out`` (an existing file stops the command unless
    ``force``) and creates a hidden staging folder beside ``out``, in its parent, where the
    command writes everything. :meth:`commit` moves the files into ``out`` (a rename of the
    whole folder when ``out`` does not exist yet, else one ``os.replace`` per file, all on one
    file system); :meth:`discard` removes the staging folder. A command that fails therefore
    leaves nothing in ``out``: no half-written file and no subset of its outputs.

    Parameters
    ----------
    out : Path
        The output folder (``--out``).
    force : bool
        Replace existing files (``--force``).
    """

    def __init__(self, out: Path, force: bool) -> None:
        self.out = Path(out)
        self.force = force
        self.staging: Path | None = None
        self.names: list[str] = []

    def plan(self, names: Sequence[str]) -> dict[str, Path]:
        """Paths in the staging folder by name, after checking ``out`` for each name."""
        from vbi import io

        check_folder(self.out)
        io.check_new([self.out / name for name in names], force=self.force)
        if self.staging is None:
            parent = self.out.parent
            parent.mkdir(parents=True, exist_ok=True)
            if not os.access(parent, os.W_OK | os.X_OK):
                raise InputError(f"folder {str(parent)!r} (of --out) is not writable")
            self.staging = Path(tempfile.mkdtemp(prefix=f".{self.out.name}.",
                                                 suffix=".partial", dir=parent))
            self.staging.chmod(0o777 & ~_umask())  # mkdtemp makes it private (0700)
        self.names += [name for name in names if name not in self.names]
        return {name: self.staging / name for name in names}

    def path(self, name: str) -> Path:
        """The staging path of one more output ``name``."""
        return self.plan([name])[name]

    def commit(self) -> None:
        """Move every written file into ``out`` (nothing happens if nothing was planned)."""
        from vbi import io

        if self.staging is None:
            return
        written = [name for name in self.names if (self.staging / name).exists()]
        io.check_new([self.out / name for name in written], force=self.force)
        if not self.out.exists():
            os.rename(self.staging, self.out)
        else:
            for name in written:
                os.replace(self.staging / name, self.out / name)
            shutil.rmtree(self.staging, ignore_errors=True)
        self.staging = None

    def discard(self) -> None:
        """Remove the staging folder and whatever was written into it."""
        if self.staging is not None:
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging = None


def execute(args: argparse.Namespace, stages) -> tuple[dict[str, Any] | None, float]:
    """Run ``args.handler`` with all its outputs staged in ``args.outputs``, then commit them.

    The handler's summary (if it returns one) is written as ``summary.json`` with the total
    time and :data:`SUMMARY_UNITS`; every output is then moved into ``args.out`` together, or,
    if anything failed, none is.

    Returns
    -------
    summary : dict or None
    total : float [s]
        Wall time of the command.
    """
    started = time.perf_counter()
    args.outputs = Outputs(args.out, args.force)
    summary = None
    try:
        summary = args.handler(args, stages)
        total = time.perf_counter() - started
        if summary is not None:
            from vbi import io

            summary["times"]["total"] = total
            summary["units"] = SUMMARY_UNITS
            io.write_json(args.outputs.path("summary.json"), summary, force=args.force)
        args.outputs.commit()  # every output at once, or (on any error) none
    finally:
        args.outputs.discard()
    return summary, total


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def metric(function: Callable[..., Any], *args: Any, **kwargs: Any) -> tuple[Any, str | None]:
    """``(function(...), None)``, or ``(None, reason)`` if the input does not allow it."""
    try:
        return function(*args, **kwargs), None
    except ParameterError as exc:
        return None, str(exc)


def identify(measurement, vehicle, args: argparse.Namespace, lam, method):
    """:func:`vbi.identify` with the ``--initial-state`` and ``--drift-correction`` options,
    and with :data:`~vbi.identification.registry.DEFAULT_DRAWS` posterior draws when
    ``--iri-threshold`` asks for IRI intervals and the method draws them."""
    from vbi.identification import registry
    from vbi.identification.orchestrator import method_for

    options = {}
    if (getattr(args, "iri_threshold", None)
            and method_for(lam, method, vehicle) in registry.draw_users()):
        options["draws"] = registry.DEFAULT_DRAWS
    return vbi.identify(
        measurement, vehicle, lam=lam, method=method, initial_state=args.initial_state,
        drift_correction=None if args.drift_correction is None else tuple(args.drift_correction),
        **options)


def lcurve_fallback(identification) -> str | None:
    """Why the L-curve had no clear corner, or None (also if there is no L-curve)."""
    lcurve = identification.lcurve
    return None if lcurve is None else lcurve.fallback


def profile_summary(profile, segment_length: float) -> dict[str, Any]:
    """IRI (overall and per segment) and ISO class of one profile, with reasons for gaps."""
    overall, why_iri = metric(vbi.iri, profile)
    segments, why_segments = metric(vbi.iri_segments, profile, segment_length)
    fit, why_class = metric(vbi.iso_class, profile)
    return {
        "range": [profile.start, profile.end],
        "iri": overall, "iri_note": why_iri,
        "segments": None if segments is None else segments,
        "segments_note": why_segments,
        "iso_class": None if fit is None else fit.letter,
        "gd_n0": None if fit is None else fit.gd_n0,
        "iso_class_note": why_class,
    }


def segments_json(segments) -> list[dict[str, float]] | None:
    """IRI segments as JSON rows ``{"start", "end", "iri"}``, or None."""
    if segments is None:
        return None
    return [{"start": float(a), "end": float(b), "iri": float(v)}
            for a, b, v in zip(segments.starts, segments.ends, segments.values, strict=True)]


#: Work per λ-sample of a latent-force prior (its 13 corner models, no posterior draws) in the
#: units of :data:`vbi.identification._kernels.BREAK_EVEN_WORK` (λ-samples of GCV): the
#: Matérn-3/2 default of ``vbi run --no-plots`` breaks even at ≈ 6 800 samples × 41 λ, GCV at
#: ≈ 10 000, so 10 000 / 6 800 ≈ 1.5 (measured, session 10, machine shared, load 1.7–2.4,
#: fresh processes alternating, numpy path / compiled: 2.28–2.77 / 2.78–2.89 s at 5 682
#: samples, 4.88–5.63 / 3.43–3.51 s at 14 773).
LATENT_WORK_FACTOR = 1.5
#: Work per sample of each shared-road model (``matern-shared``: one at a given λ, its rule
#: about :data:`SHARED_ROAD_MODELS`), in the same units: with the delay line's nodes 0.1 m
#: apart its compiled kernels save about 4.3 s of the default record's ``vbi run --lam
#: matern-shared-ml --no-plots`` (idle development machine, session 14: 6.9 s with
#: ``VBI_NUMBA=0`` against 2.6 s compiled, numba's import and cache load, about 1 s,
#: included), so they pay from about 1 300 samples: 400 000 / (1 300 × 4) ≈ 75.
SHARED_ROAD_WORK_FACTOR = 75.0
#: Shared-road models' work in a rule and its method (three λ; the method's smoothers about
#: one more), for the work above.
SHARED_ROAD_MODELS = 4


def identification_work(n_samples: int, lam: str | float | None, method: str | None) -> int:
    """Work of one identification in the units of
    :data:`vbi.identification._kernels.BREAK_EVEN_WORK` (samples × λ values of the random-walk
    rules), for :func:`vbi.identification._kernels.numpy_unless_it_pays`: a rule runs the
    default grid (41 λ), a given λ one; the latent-force priors count
    :data:`LATENT_WORK_FACTOR` per λ-sample, and the shared-road prior
    :data:`SHARED_ROAD_WORK_FACTOR` per sample of each model it runs. ``lam`` None is the
    default rule on the default grid, ``method`` None the rule's own method."""
    from vbi.identification.orchestrator import GRID_POINTS, method_for

    given = isinstance(lam, (int, float))
    chosen = method_for(lam, method)
    if chosen == "matern-shared":
        return int(n_samples * (1 if given else SHARED_ROAD_MODELS) * SHARED_ROAD_WORK_FACTOR)
    factor = LATENT_WORK_FACTOR if chosen in ("latent", "matern", "matern-tail") else 1.0
    return int(n_samples * (1 if given else GRID_POINTS) * factor)
