"""Argument checks for vbi's public boundary.

Every check names the argument, the value received and what is accepted, and raises
:class:`vbi.errors.ParameterError` (a ``ValueError``) or ``TypeError``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from numbers import Real
from typing import Any

import numpy as np

from vbi.errors import ParameterError, ParameterTypeError


def real(name: str, value: Any) -> float:
    """Return ``value`` as a finite float, or raise naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (Real, np.floating, np.integer)):
        raise ParameterTypeError(
            f"{name} must be a real number, got {value!r} ({type(value).__name__})"
        )
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    return value


def positive(name: str, value: Any) -> float:
    """Return ``value`` as a float > 0, or raise naming ``name``."""
    value = real(name, value)
    if value <= 0.0:
        raise ParameterError(f"{name} must be > 0, got {value!r}")
    return value


def non_negative(name: str, value: Any) -> float:
    """Return ``value`` as a float >= 0, or raise naming ``name``."""
    value = real(name, value)
    if value < 0.0:
        raise ParameterError(f"{name} must be >= 0, got {value!r}")
    return value


def in_range(name: str, value: Any, low: float, high: float, *, high_open: bool = True) -> float:
    """Return ``value`` as a float in ``[low, high)`` (or ``[low, high]``), or raise."""
    value = real(name, value)
    ok = low <= value < high if high_open else low <= value <= high
    if not ok:
        bracket = ")" if high_open else "]"
        raise ParameterError(f"{name} must be in [{low}, {high}{bracket}, got {value!r}")
    return value


def positive_int(name: str, value: Any) -> int:
    """Return ``value`` as an int >= 1, or raise naming ``name``."""
    return _int_at_least(name, value, 1)


def non_negative_int(name: str, value: Any) -> int:
    """Return ``value`` as an int >= 0, or raise naming ``name``."""
    return _int_at_least(name, value, 0)


def _int_at_least(name: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterTypeError(
            f"{name} must be an integer, got {value!r} ({type(value).__name__})"
        )
    if value < low:
        raise ParameterError(f"{name} must be >= {low}, got {value!r}")
    return int(value)


def random_seed(name: str, value: Any) -> Any:
    """Return ``value`` if ``numpy.random.default_rng`` accepts it as a seed, or raise.

    Accepted: None (fresh entropy), an integer >= 0, a ``numpy.random.Generator`` or
    ``SeedSequence``, or a sequence of integers >= 0.
    """
    if value is None or isinstance(value, (np.random.Generator, np.random.SeedSequence,
                                           np.random.BitGenerator)):
        return value
    parts = value if isinstance(value, (list, tuple)) else [value]
    for part in parts:
        if isinstance(part, bool) or not isinstance(part, (int, np.integer)):
            raise ParameterTypeError(
                f"{name} must be an integer >= 0, a numpy Generator or None, got {value!r} "
                f"({type(value).__name__})"
            )
        if part < 0:
            raise ParameterError(
                f"{name} must be an integer >= 0 (numpy seeds cannot be negative), got {value!r}"
            )
    return value


def finite_array(name: str, value: Any, *, ndim: int | None = None) -> np.ndarray:
    """Return ``value`` as a float array with only finite entries, or raise naming ``name``."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterTypeError(
            f"{name} must be an array of numbers, got {type(value).__name__}"
        ) from exc
    if ndim is not None and array.ndim != ndim:
        raise ParameterError(f"{name} must be {ndim}-dimensional, got shape {array.shape}")
    bad = ~np.isfinite(array)
    if bad.any() and array.ndim == 0:
        raise ParameterError(f"{name} must be finite, got {float(array)!r}")
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ParameterError(
            f"{name} must be finite, but entry {index if array.ndim > 1 else index[0]} "
            f"is {array[index]!r} ({int(bad.sum())} non-finite entries)"
        )
    return array


def channel_values(name: str, value: Any, n_channels: int) -> np.ndarray:
    """``value`` (one number, or one per channel) as a float array of ``n_channels`` entries
    >= 0 and finite, or raise naming ``name``."""
    if isinstance(value, bool) or isinstance(value, (str, bytes)):
        raise ParameterTypeError(f"{name} must be a number or one per channel, got {value!r}")
    array = finite_array(name, value)
    if array.ndim > 1 or (array.ndim == 1 and array.size != n_channels):
        raise ParameterError(
            f"{name} must be one value or {n_channels} (one per channel), got shape {array.shape}")
    if np.any(array < 0.0):
        raise ParameterError(f"{name} must be >= 0, got {value!r}")
    return np.broadcast_to(array, (n_channels,)).astype(float)


def choice(name: str, value: Any, accepted: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``accepted``, else raise listing them."""
    accepted = list(accepted)
    if value not in accepted:
        raise ParameterError(
            f"{name} must be one of {', '.join(map(repr, accepted))}; got {value!r}"
        )
    return value


def frequency_band(name: str, band: Any) -> tuple[float, float]:
    """Return ``band`` as ``(low, high)`` [cycle/m] with ``0 < low < high``, or raise naming it."""
    try:
        low, high = band
    except (TypeError, ValueError) as exc:
        raise ParameterTypeError(
            f"{name} must be a pair (low, high) in cycle/m, got {band!r}"
        ) from exc
    low, high = positive(f"{name}[0]", low), positive(f"{name}[1]", high)
    if not low < high:
        raise ParameterError(
            f"{name} must be increasing ({name}[0] < {name}[1]), got {band!r}")
    return low, high


def reject_unknown_kwargs(function: str, kwargs: dict[str, Any]) -> None:
    """Raise ``TypeError`` if ``kwargs`` is not empty."""
    if kwargs:
        raise ParameterTypeError(
            f"{function}() got unexpected keyword argument(s): {', '.join(sorted(kwargs))}"
        )
