"""Argument types and the option groups shared by the ``vbi`` commands."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from vbi.cli.common import EXIT_INPUT
from vbi.identification.registry import LAM_RULES, METHODS, describe

#: Default λ rule and identification method (``vbi run`` and ``vbi identify``): None, those of
#: :func:`vbi.identify` (``DEFAULT_LAM_RULE`` of vbi.identification.orchestrator, the
#: measured best, with its own method; GCV for a vehicle with statically indeterminate forces).
DEFAULT_LAM = None
DEFAULT_METHOD = None
#: How the defaults read in ``--help``.
_DEFAULT_LAM_TEXT = ("matern-ml (the Matern-3/2 force prior), or gcv for a vehicle with "
                     "statically indeterminate axle forces")
_DEFAULT_METHOD_TEXT = "the rule's own: matern for matern-ml, road for road-ml, ..., else dp"
#: Default length of the IRI segments [m].
SEGMENT_LENGTH = 10.0


# ----------------------------------------------------------------------------- converters
def _converter(check: Callable[[float], bool], accepted: str) -> Callable[[Any], float]:
    """An argparse ``type`` (also used on scenario-file values): a finite float passing
    ``check``, else ``ArgumentTypeError`` saying ``must be {accepted}``."""
    def convert(text: Any) -> float:
        try:
            value = math.nan if isinstance(text, bool) else float(text)
        except (TypeError, ValueError):
            value = math.nan
        if not (math.isfinite(value) and check(value)):
            raise argparse.ArgumentTypeError(f"must be {accepted}, got {text!r}")
        return value

    convert.__name__ = accepted  # argparse names the type in its message
    return convert


#: Plausible vehicle speeds [m/s]: below 0.1 m/s a record is a standstill, above 60 m/s
#: (216 km/h) no road vehicle measures a road; outside, a unit slip (km/h, mm/s) is likelier.
SPEED_RANGE = (0.1, 60.0)
#: Accepted signal-to-noise ratios [dB]: below -10 dB the noise is 3 times the signal and no
#: identification is meaningful, above 80 dB it is below the rounding of a 16-bit logger.
SNR_RANGE = (-10.0, 80.0)

positive = _converter(lambda value: value > 0.0, "a number > 0")
speed = _converter(lambda value: SPEED_RANGE[0] <= value <= SPEED_RANGE[1],
                   f"a speed in [{SPEED_RANGE[0]:g}, {SPEED_RANGE[1]:g}] m/s")
snr_db = _converter(lambda value: SNR_RANGE[0] <= value <= SNR_RANGE[1],
                    f"a signal-to-noise ratio in [{SNR_RANGE[0]:g}, {SNR_RANGE[1]:g}] dB")
non_negative = _converter(lambda value: value >= 0.0, "a number >= 0")
real = _converter(lambda value: True, "a finite number")


def integer(text: Any) -> int:
    """An integer given as text or number."""
    if isinstance(text, bool):
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}")
    try:
        value = int(text) if not isinstance(text, float) else None
    except (TypeError, ValueError):
        value = None
    if value is None:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}")
    return value


def non_negative_integer(text: Any) -> int:
    """An integer >= 0 (a seed)."""
    value = integer(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {text!r}")
    return value


def positive_integer(text: Any) -> int:
    """An integer >= 1."""
    value = integer(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return value


def lam_option(text: Any) -> str | float:
    """A λ rule name or a positive number."""
    if isinstance(text, str) and text.lower() in LAM_RULES:
        return text.lower()
    try:
        value = float(text)
    except (TypeError, ValueError):
        value = math.nan
    if isinstance(text, bool) or not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(
            f"must be one of {', '.join(LAM_RULES)} or a number > 0, got {text!r}"
        )
    return value


def text_option(text: Any) -> str:
    """A non-empty string."""
    if not isinstance(text, str) or not text.strip():
        raise argparse.ArgumentTypeError(f"must be a non-empty text, got {text!r}")
    return text


def column_mapping(text: str) -> tuple[str, str]:
    """``SENSOR=COLUMN`` -> (sensor, column)."""
    sensor, sep, column = text.partition("=")
    if not sep or not sensor.strip() or not column.strip():
        raise argparse.ArgumentTypeError(f"must be SENSOR=COLUMN (e.g. body1=acc_front), got "
                                         f"{text!r}")
    return sensor.strip(), column.strip()


# ----------------------------------------------------------------------------- parser
class Parser(argparse.ArgumentParser):
    """Argument parser whose usage errors are one line (and exit status 2)."""

    def error(self, message: str) -> None:  # noqa: D401 - argparse API
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def add_verbosity(parser: argparse.ArgumentParser) -> None:
    """Add the mutually exclusive ``--quiet`` and ``--verbose``."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("-q", "--quiet", action="store_true",
                       help="print errors only: no progress, no table, no warnings")
    group.add_argument("-v", "--verbose", action="store_true",
                       help="log details, and show the traceback of an internal failure")


def add_outputs(parser: argparse.ArgumentParser, default: str) -> None:
    """Add ``--out`` (default ``./{default}``) and ``--force``."""
    parser.add_argument("-o", "--out", type=Path, default=Path(default), metavar="DIR",
                        help=f"output folder, created if missing (default: ./{default})")
    parser.add_argument("--force", action="store_true",
                        help="overwrite files that exist in the output folder")


def add_identification_options(parser: argparse.ArgumentParser, defaults: bool) -> None:
    """Add the options of :func:`vbi.identify`; ``defaults=False`` leaves ``--lam`` and
    ``--method`` at None (``vbi run`` merges them with its scenario file)."""
    parser.add_argument(
        "--lam", type=lam_option, default=None if not defaults else DEFAULT_LAM,
        metavar="RULE_OR_VALUE",
        help="regularisation parameter λ [(m/s²)²/N²]: a number, or the rule that chooses it: "
             f"{describe(LAM_RULES)} (default: {_DEFAULT_LAM_TEXT})")
    parser.add_argument(
        "--method", choices=tuple(METHODS), default=None if not defaults else DEFAULT_METHOD,
        help=f"{describe(METHODS)} (default: {_DEFAULT_METHOD_TEXT})")
    parser.add_argument(
        "--initial-state", choices=("rest", "unknown"), default="rest",
        help="rest: the vehicle is at static equilibrium at the first sample; unknown: "
             "estimate it (default: rest)")
    parser.add_argument(
        "--drift-correction", type=real, nargs=2, metavar=("XA", "XB"), default=None,
        help="remove the linear drift of the identified profile between the road "
             "coordinates XA < XB [m] (e.g. the bridge ends, paper §3.2)")
