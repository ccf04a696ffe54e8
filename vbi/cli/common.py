"""Exit-status policy, output-folder checks and the steps shared by the ``vbi`` commands."""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import vbi
from vbi import io
from vbi.errors import ParameterError

#: Exit status of a usage or input error.
EXIT_INPUT = 2
#: Exit status of an internal failure.
EXIT_INTERNAL = 1


class InputError(Exception):
    """A usage or input problem found by the command line itself (exit status 2)."""


def check_folder(out: Path) -> None:
    """Refuse an output folder that is an existing file or that cannot be written."""
    if out.exists() and not out.is_dir():
        raise InputError(f"output folder {str(out)!r} exists and is not a folder")
    if out.is_dir() and not os.access(out, os.W_OK | os.X_OK):
        raise InputError(f"output folder {str(out)!r} is not writable")


def planned(out: Path, names: Sequence[str], force: bool) -> dict[str, Path]:
    """Output paths by name, after checking that none exists (unless ``force``) and creating
    the folder (so that an unusable folder stops the command before its work)."""
    check_folder(out)
    out.mkdir(parents=True, exist_ok=True)
    if not os.access(out, os.W_OK | os.X_OK):
        raise InputError(f"output folder {str(out)!r} is not writable")
    paths = {name: out / name for name in names}
    io.check_new(list(paths.values()), force=force)
    return paths


def metric(function: Callable[..., Any], *args: Any, **kwargs: Any) -> tuple[Any, str | None]:
    """``(function(...), None)``, or ``(None, reason)`` if the input does not allow it."""
    try:
        return function(*args, **kwargs), None
    except ParameterError as exc:
        return None, str(exc)


def identify(measurement, vehicle, args: argparse.Namespace, lam, method):
    """:func:`vbi.identify` with the ``--initial-state`` and ``--drift-correction`` options."""
    return vbi.identify(
        measurement, vehicle, lam=lam, method=method, initial_state=args.initial_state,
        drift_correction=None if args.drift_correction is None else tuple(args.drift_correction),
    )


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
