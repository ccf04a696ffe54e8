"""ERD profile files (University of Michigan Transportation Research Institute, UMTRI).

ERD is the text format of UMTRI's RoadRuf and of ProVAL's import. What vbi relies on, and
where it was checked:

* UMTRI's published description ("The ERD File Specification", UMTRI Engineering Research
  Division): a file is a text **header** followed by the **data**; the header has at least
  three lines: the first identifies the file as ERD, the second describes how the numbers
  are stored, and an ``END`` line closes it; keyword lines may come between. The data are
  text in the same file, or binary in a companion file ``NAME.bin`` (not supported here).
* The header of a published LTPP profile file (FHWA's LTPP program, section 06B410), which
  shows the layout in use::

      ERDFILEV2.00
            3,   6295,     -1,      1,      5,       0.0250,     -1,
      TITLE   LTPP SPS Section 06B410SF: Run 1
      UNITSNAMmm      mm      mm
      XUNITS  m
      DATE    11/Apr/1997

      END

  Keywords fill the first 8 columns and their values follow from column 9; per-channel
  values (``UNITSNAM``) take one 8-column field per channel. In the second line, field 1 is
  the number of channels (3: three ``UNITSNAM`` entries), field 2 the number of samples per
  channel and field 6 the sample interval in ``XUNITS``; two independent public readers of
  LTPP ERD files take fields 2 and 6 the same way. The data block holds one row per sample,
  one number per channel.

Supported keywords: ``TITLE`` (kept), ``UNITSNAM`` (height unit per channel), ``XUNITS``
(distance unit), ``DATE`` (kept), and ``SHORTNAM`` (channel names, one 8-column field per
channel; a keyword of UMTRI files that the LTPP sample above does not show, read when present
and written by :func:`write_erd`). Other keyword lines are kept in ``keywords`` and otherwise
ignored. The second line's fields 3, 4, 5 and 7 are kept as read; :func:`write_erd` writes
them as in the LTPP file above (-1, 1, 5, -1), without vbi assigning them a meaning. The
header does not carry the coordinate of the first sample: :func:`read_erd` starts the
profiles at ``start`` (default 0).

Units: heights in ``m``, ``mm``, ``in`` or ``ft`` (:data:`vbi.units.LENGTH_UNITS`), converted
to metres on reading. A file without ``UNITSNAM`` or ``XUNITS`` needs the unit from the caller
(``units`` / ``x_units``); a unit given both ways must agree.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vbi._checks import real
from vbi.errors import ParameterError
from vbi.io import _read_text, write_text
from vbi.profiles import Profile
from vbi.units import length_factor

__all__ = ["ErdData", "read_erd", "write_erd"]

logger = logging.getLogger(__name__)

#: First characters of an ERD file's first line, and the version vbi writes.
ERD_SIGNATURE = "ERDFILE"
ERD_VERSION = "ERDFILEV2.00"
#: Width of the keyword field and of each per-channel value field [characters].
_FIELD = 8
#: Second-line fields 3, 4, 5 and 7 as in a published LTPP file (see the module notes).
_LTPP_FORMAT_FIELDS = ("-1", "1", "5", "-1")


@dataclass(frozen=True)
class ErdData:
    """What :func:`read_erd` read from an ERD file.

    Attributes
    ----------
    profiles : tuple of Profile
        One per channel, heights [m] against distance [m], all on one uniform grid.
    title : str or None
        The ``TITLE`` line.
    keywords : dict of str to str
        Every keyword line of the header (keyword -> the rest of the line).
    format_fields : tuple of str
        The second header line's fields, as read.
    """

    profiles: tuple[Profile, ...]
    title: str | None
    keywords: Mapping[str, str] = field(default_factory=dict)
    format_fields: tuple[str, ...] = ()


def _fields(value: str) -> list[str]:
    """Per-channel values of a keyword line: 8-column fields, blanks stripped."""
    fields = [value[i : i + _FIELD].strip() for i in range(0, len(value.rstrip()), _FIELD)]
    return [item for item in fields if item]


def _unit(declared: str | None, given: str | None, what: str, keyword: str, option: str,
          source: str) -> float:
    if declared is None and given is None:
        raise ParameterError(
            f"{source}: the ERD header has no {keyword} keyword: give the {what} unit "
            "(units / --units for heights, x_units / --x-units for distances)"
        )
    if declared is not None and given is not None and (
        length_factor(declared, name=f"{source} {keyword}") != length_factor(given, name=option)
    ):
        raise ParameterError(
            f"{source}: the header declares {what} in {declared!r} ({keyword}) but "
            f"{given!r} was given; remove the option or correct the file"
        )
    unit = declared if declared is not None else given
    return length_factor(unit, name=f"{source} {keyword}" if declared is not None else option)


def read_erd(
    path: str | os.PathLike,
    *,
    units: str | None = None,
    x_units: str | None = None,
    start: float = 0.0,
) -> ErdData:
    """Read the profiles of a text ERD file.

    Parameters
    ----------
    path : path-like
    units, x_units : str, optional
        Unit of the heights and of the sample interval (``m``, ``mm``, ``in``, ``ft``) if the
        header lacks ``UNITSNAM`` / ``XUNITS``; if it has them, a given unit must agree.
    start : float, default 0 [m]
        Road coordinate of the first sample.

    Returns
    -------
    ErdData

    Raises
    ------
    ParameterError
        Naming the file and line: not an ERD file, a second line that is not
        ``channels, samples, ..., interval, ...``, no ``END`` line, a missing unit keyword,
        per-channel keywords whose count differs from the channels, an unknown unit, binary
        data, or a data block whose rows or columns disagree with the header.
    """
    path = Path(path)
    source = repr(str(path))
    start = real("start", start)
    lines = _read_text(path).splitlines()
    if not lines or not lines[0].strip().upper().startswith(ERD_SIGNATURE):
        first = lines[0].strip() if lines else ""
        raise ParameterError(
            f"{source} line 1: {first[:40]!r} is not an ERD header (the first line must start "
            f"with {ERD_SIGNATURE!r}, e.g. {ERD_VERSION!r})"
        )
    if len(lines) < 2:
        raise ParameterError(f"{source}: the ERD header ends after line 1 (no format line)")
    format_fields = tuple(item.strip() for item in lines[1].split(","))
    format_fields = format_fields[:-1] if format_fields and not format_fields[-1] else format_fields
    try:
        channels, samples = int(format_fields[0]), int(format_fields[1])
        interval = float(format_fields[5])
    except (IndexError, ValueError):
        raise ParameterError(
            f"{source} line 2: {lines[1].strip()!r} is not an ERD format line "
            "(comma-separated: channels, samples, ..., sample interval as field 6, ...)"
        ) from None
    if channels < 1 or samples < 2 or not (math.isfinite(interval) and interval > 0.0):
        raise ParameterError(
            f"{source} line 2: needs at least 1 channel, 2 samples and an interval > 0; got "
            f"{channels} channel(s), {samples} sample(s), interval {interval!r}"
        )
    keywords: dict[str, str] = {}
    end = None
    for number in range(2, len(lines)):
        line = lines[number]
        keyword = line[:_FIELD].strip().upper()
        if keyword == "END":
            end = number
            break
        if keyword:
            keywords[keyword] = line[_FIELD:]
    if end is None:
        raise ParameterError(f"{source}: the ERD header has no END line")

    def per_channel(keyword: str) -> list[str] | None:
        if keyword not in keywords:
            return None
        values = _fields(keywords[keyword])
        if len(values) != channels:
            raise ParameterError(
                f"{source}: {keyword} lists {len(values)} value(s) ({', '.join(values)}) but "
                f"line 2 declares {channels} channel(s)"
            )
        return values

    declared_units = per_channel("UNITSNAM")
    names = per_channel("SHORTNAM")
    declared_x = keywords["XUNITS"].strip() if "XUNITS" in keywords else None
    x_factor = _unit(declared_x, x_units, "distance", "XUNITS", "x_units", source)
    if declared_units is None:
        factors = [_unit(None, units, "height", "UNITSNAM", "units", source)] * channels
    else:
        factors = [_unit(unit, units, "height", "UNITSNAM", "units", source)
                   for unit in declared_units]

    rows = [(number + 1, line) for number, line in enumerate(lines[end + 1 :], start=end + 1)
            if line.strip()]
    if not rows and path.with_name(path.name + ".bin").exists():
        raise ParameterError(
            f"{source}: the data are in the binary file {path.name + '.bin'!r}; binary ERD "
            "data are not supported (export the profile as a text ERD file)"
        )
    if len(rows) != samples:
        raise ParameterError(
            f"{source}: the data block has {len(rows)} row(s) but line 2 declares {samples} "
            "sample(s)"
        )
    values = np.empty((samples, channels))
    for r, (number, line) in enumerate(rows):
        items = line.replace(",", " ").split()
        if len(items) != channels:
            raise ParameterError(
                f"{source} line {number}: {len(items)} value(s) but line 2 declares "
                f"{channels} channel(s)"
            )
        for c, item in enumerate(items):
            try:
                value = float(item)
            except ValueError:
                raise ParameterError(
                    f"{source} line {number}, channel {c + 1}: {item!r} is not a number"
                ) from None
            if not math.isfinite(value):
                raise ParameterError(
                    f"{source} line {number}, channel {c + 1}: {item!r} is not finite"
                )
            values[r, c] = value
    spacing = interval * x_factor
    x = start + spacing * np.arange(samples)
    if names is None:
        names = [f"{path.stem} channel {c + 1}" for c in range(channels)] if channels > 1 else [
            path.stem]
    profiles = tuple(
        Profile(x, values[:, c] * factors[c], name=names[c]) for c in range(channels)
    )
    title = keywords["TITLE"].strip() if "TITLE" in keywords else None
    return ErdData(profiles=profiles, title=title, keywords=keywords,
                   format_fields=format_fields)


def _interval(profiles: Sequence[Profile]) -> float:
    """A sample interval that reproduces the tracks' coordinates exactly if one exists.

    ``x0 + dx k`` with the profile's mean spacing can differ from the coordinates in the last
    bit; the shortest decimal of the spacing (12 significant digits) usually reproduces
    coordinates made as ``x0 + dx k``, so it is tried first.
    """
    x = profiles[0].x
    spacing = profiles[0].spacing
    index = np.arange(x.size)
    for candidate in (float(f"{spacing:.12g}"), spacing, float(x[1] - x[0])):
        if np.array_equal(x[0] + candidate * index, x):
            return candidate
    logger.info("ERD: the coordinates are reproduced by the interval to rounding only")
    return spacing


def write_erd(
    path: str | os.PathLike,
    profiles: Sequence[Profile],
    *,
    title: str | None = None,
    units: str = "m",
    x_units: str = "m",
    force: bool = False,
) -> None:
    """Write wheel tracks as a text ERD file (atomically; see :mod:`vbi.io`).

    The header is the layout of the module notes: ``ERDFILEV2.00``, the format line, ``TITLE``,
    ``SHORTNAM`` (the tracks' names, cut to 8 characters), ``UNITSNAM``, ``XUNITS``, ``END``;
    then one row per sample, each height with 17 significant digits (so a file written in
    metres reads back bit for bit).

    Parameters
    ----------
    path : path-like
    profiles : sequence of Profile
        The channels: uniform, on one grid (:func:`vbi.metrics.ride.check_tracks`).
    title : str, optional
        Default: the first track's name.
    units, x_units : str, default "m"
        Units written for the heights and the interval (``m``, ``mm``, ``in``, ``ft``).
    force : bool
        Replace an existing file.
    """
    from vbi.metrics.ride import check_tracks

    tracks = check_tracks(profiles)
    if tracks[0].spacing is None:
        raise ParameterError("profiles must be uniformly spaced to be written as ERD")
    factor = length_factor(units, name="units")
    x_factor = length_factor(x_units, name="x_units")
    names = []
    for i, track in enumerate(tracks):
        name = (track.name or f"track{i + 1}").replace(" ", "_")
        if len(name) > _FIELD - 1:
            logger.info("ERD: track name %r cut to %d characters", name, _FIELD - 1)
        names.append(name[: _FIELD - 1])
    title = title if title is not None else (tracks[0].name or "vbi profile")
    interval = _interval(tracks) / x_factor
    a, b, c, d = _LTPP_FORMAT_FIELDS
    lines = [
        ERD_VERSION,
        f"{len(tracks):7d},{len(tracks[0]):7d},{a:>7},{b:>7},{c:>7},{interval!r:>13},{d:>7},",
        f"{'TITLE':<{_FIELD}}{title}",
        f"{'SHORTNAM':<{_FIELD}}" + "".join(f"{name:<{_FIELD}}" for name in names).rstrip(),
        f"{'UNITSNAM':<{_FIELD}}" + "".join(f"{units:<{_FIELD}}" for _ in tracks).rstrip(),
        f"{'XUNITS':<{_FIELD}}{x_units}",
        "END",
    ]
    heights = np.column_stack([track.z / factor for track in tracks])
    lines.extend(" ".join(f"{value:.17g}" for value in row) for row in heights)
    write_text(path, "\n".join(lines) + "\n", force=force)
