"""Units of profile files and roughness reports: one table each, SI inside vbi.

Lengths are stored in metres; a file's heights or distances in another unit are converted on
reading (``value_si = value * factor``) and back on writing. The IRI is computed in m/km and
shown in m/km or in/mi: 1 m/km = 1e-3 m/m and 1 in/mi = 0.0254 m / 1609.344 m, so
1 m/km = 1609.344 / 0.0254 / 1000 = 63.36 in/mi exactly.
"""

from __future__ import annotations

from types import MappingProxyType

from vbi.errors import ParameterError

__all__ = ["LENGTH_UNITS", "ROUGHNESS_UNITS", "length_factor", "roughness_factor"]

#: Length unit -> metres per unit (international inch and foot, exact by definition).
LENGTH_UNITS = MappingProxyType({"m": 1.0, "mm": 1e-3, "in": 0.0254, "ft": 0.3048})

#: Roughness unit -> its value for 1 m/km.
ROUGHNESS_UNITS = MappingProxyType({"m/km": 1.0, "in/mi": 1609.344 / 0.0254 / 1000.0})


def length_factor(unit: str, *, name: str = "unit") -> float:
    """Metres per ``unit`` (one of :data:`LENGTH_UNITS`; case-insensitive, spaces ignored).

    Raises
    ------
    ParameterError
        Naming ``name``, the unit received and the accepted ones.
    """
    key = unit.strip().lower() if isinstance(unit, str) else unit
    if key not in LENGTH_UNITS:
        raise ParameterError(
            f"{name} must be one of {', '.join(LENGTH_UNITS)}; got {unit!r}"
        )
    return LENGTH_UNITS[key]


def roughness_factor(unit: str, *, name: str = "iri_units") -> float:
    """Value in ``unit`` of 1 m/km (``unit`` one of :data:`ROUGHNESS_UNITS`).

    Raises
    ------
    ParameterError
        Naming ``name``, the unit received and the accepted ones.
    """
    if unit not in ROUGHNESS_UNITS:
        raise ParameterError(
            f"{name} must be one of {', '.join(ROUGHNESS_UNITS)}; got {unit!r}"
        )
    return ROUGHNESS_UNITS[unit]
