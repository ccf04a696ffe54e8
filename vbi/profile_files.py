"""Reading wheel-track profiles from any supported file: multi-column CSV, ERD, NPZ.

* **CSV** (``.csv``, ``.txt``): a header row, then one row per sample: a distance column
  (``x`` by default) and one column per wheel track (``left``, ``right`` or any names). A
  column may declare its unit in its name, ``left [mm]`` or ``left (mm)``; columns that do not
  take the unit given by ``units`` / ``x_units`` (default metres). A unit declared in the file
  and a different one given by the caller is an error, not a silent choice.
* **ERD** (``.erd``): :func:`vbi.erd.read_erd`.
* **NPZ**: arrays ``x`` and ``z`` [m], or other names (:func:`vbi.io.read_profile`).

Units: ``m``, ``mm``, ``in``, ``ft`` (:data:`vbi.units.LENGTH_UNITS`); everything returned is
in metres.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from vbi import io
from vbi.errors import ParameterError
from vbi.profiles import Profile
from vbi.units import length_factor

__all__ = ["read_tracks"]

_UNIT_IN_NAME = re.compile(r"^(?P<name>.*?)\s*[\[(](?P<unit>[^\])]*)[\])]\s*$")


def _split_unit(column: str) -> tuple[str, str | None]:
    """``"left [mm]"`` -> ``("left", "mm")``; a name without brackets -> ``(name, None)``."""
    match = _UNIT_IN_NAME.match(column)
    if match is None:
        return column.strip(), None
    return match["name"].strip(), match["unit"].strip()


def _factor(declared: str | None, given: str | None, column: str, option: str,
            source: str) -> float:
    if declared is not None and given is not None and (
        length_factor(declared, name=f"{source} column {column!r}") != length_factor(given)
    ):
        raise ParameterError(
            f"{source}: column {column!r} declares {declared!r} but {option} {given!r} was "
            "given; remove the option or rename the column"
        )
    if declared is not None:
        return length_factor(declared, name=f"{source} column {column!r} unit")
    return length_factor("m" if given is None else given, name=option)


def read_tracks(
    path: str | os.PathLike,
    *,
    x_column: str = "x",
    tracks: Sequence[str] | None = None,
    units: str | None = None,
    x_units: str | None = None,
    delimiter: str = ",",
) -> list[Profile]:
    """Read one or several wheel-track profiles [m] from a CSV, ERD or NPZ file.

    Parameters
    ----------
    path : path-like
        ``.csv``/``.txt``, ``.erd`` or ``.npz``.
    x_column : str, default "x"
        CSV and NPZ: name of the distance column (CSV: without its unit).
    tracks : sequence of str, optional
        CSV: names of the track columns (without units); ERD: channel names; NPZ: array
        names. Default: every column other than ``x_column`` (every channel; NPZ: ``z``).
    units, x_units : str, optional
        Unit of heights and distances where the file does not declare it (CSV default ``m``).
    delimiter : str, default ","
        CSV only.

    Returns
    -------
    list of Profile
        Named after the columns (channels), on one grid.

    Raises
    ------
    ParameterError
        Malformed file, unknown unit or column, conflicting units, distances not increasing.
    """
    path = Path(path)
    source = repr(str(path))
    suffix = path.suffix.lower()
    if suffix == ".erd":
        from vbi.erd import read_erd

        profiles = list(read_erd(path, units=units, x_units=x_units).profiles)
        return _select(profiles, tracks, source, "channel")
    if suffix == ".npz":
        if units not in (None, "m") or x_units not in (None, "m"):
            raise ParameterError(f"{source}: NPZ profiles are in metres; do not give units")
        names = ["z"] if tracks is None else list(tracks)
        return [io.read_profile(path, x_column=x_column, z_column=name) for name in names]
    if suffix not in (".csv", ".txt"):
        raise ParameterError(
            f"{source}: unknown file type {path.suffix!r}; accepted: .csv (or .txt), .erd, .npz"
        )
    header, rows, numbers = io._csv_table(path, delimiter)
    columns = [_split_unit(column) for column in header]
    bases = [name for name, _ in columns]
    if x_column not in bases:
        raise ParameterError(
            f"{source}: no column {x_column!r}; the columns are {', '.join(header)} "
            "(choose another with --x-column)"
        )
    ix = bases.index(x_column)
    wanted = [name for name in bases if name != x_column] if tracks is None else list(tracks)
    if not wanted:
        raise ParameterError(f"{source}: no track column beside {x_column!r}")
    for name in wanted:
        if name not in bases or name == x_column:
            raise ParameterError(
                f"{source}: no column {name!r}; the columns are {', '.join(header)} "
                "(choose others with --z-column)"
            )
    # Only the columns used are read as numbers: others may hold anything (notes, dates).
    used = sorted({ix, *(bases.index(name) for name in wanted)})
    read = io._csv_numbers(path, header, rows, numbers, used)
    values = np.full((len(rows), len(header)), np.nan)
    values[:, used] = read
    x = values[:, ix] * _factor(columns[ix][1], x_units, header[ix], "x_units", source)
    steps = np.diff(x)
    if steps.size and not (steps > 0.0).all():
        i = int(np.argmax(steps <= 0.0))
        raise ParameterError(
            f"{source} line {numbers[i + 1]}: {x_column} = {float(values[i + 1, ix])!r} does "
            f"not increase (previous row {float(values[i, ix])!r}); distances must increase "
            "strictly"
        )
    if x.size < 2:
        raise ParameterError(f"{source}: a profile needs at least 2 samples, got {x.size}")
    profiles = []
    for name in wanted:
        c = bases.index(name)
        factor = _factor(columns[c][1], units, header[c], "units", source)
        profiles.append(Profile(x, values[:, c] * factor,
                                name=name if len(wanted) > 1 else path.stem))
    return profiles


def _select(profiles: list[Profile], tracks: Sequence[str] | None, source: str,
            what: str) -> list[Profile]:
    if tracks is None:
        return profiles
    names = [profile.name for profile in profiles]
    chosen = []
    for name in tracks:
        if name not in names:
            raise ParameterError(
                f"{source}: no {what} {name!r}; the {what}s are {', '.join(map(str, names))}"
            )
        chosen.append(profiles[names.index(name)])
    return chosen
