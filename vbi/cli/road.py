"""``vbi run --profile``: the road under the vehicle, from a short text or a file.

Accepted (lengths and heights in m; the road starts at x = 0, where the rear axle is at t = 0):

* ``iso`` — an ISO 8608 random profile of ``--road-class`` and ``--seed`` (the default);
* ``flat`` — a smooth road (z = 0);
* ``step:X:H`` — a step of height H at X;
* ``ramp:X1:X2:H`` — a ramp rising by H from X1 to X2, then level;
* ``bump:X:L:H[:cosine|half-sine]`` — a bump (H < 0: a dip) of length L starting at X;
* ``sine:WAVELENGTH:AMPLITUDE`` — a sinusoid;
* a file readable by :func:`vbi.io.read_profile` (CSV with columns ``x``, ``z`` [m], or NPZ).

The tyre patch (``--tyre-patch``, default 0.24 m as in the paper; 0 switches it off) is applied
to every profile by :func:`vbi.profiles.moving_average`, explicitly, as for ISO profiles.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vbi.cli.common import InputError
from vbi.profiles import (
    Profile,
    bump_profile,
    moving_average,
    ramp_profile,
    sine_profile,
    step_profile,
)

#: Number of values after the name, by profile kind (the bump's shape is optional).
_ARITY = {"flat": (0,), "step": (2,), "ramp": (3,), "bump": (3, 4), "sine": (2,)}
#: Spacing of the generated deterministic profiles [m].
_SPACING = 0.01


def is_generated(spec: str) -> bool:
    """True for ``iso`` (the profile of ``vbi.Scenario.from_names``)."""
    return spec.strip().lower() == "iso"


def road_profile(spec: str, length: float, tyre_patch: float) -> Profile:
    """The profile of ``spec`` covering at least ``[0, length]`` [m], tyre patch applied."""
    name, *fields = spec.split(":")
    kind = name.strip().lower()
    if kind not in _ARITY:
        path = Path(spec)
        if not path.exists():
            raise InputError(
                f"--profile {spec!r} is neither a profile kind ({', '.join(['iso', *_ARITY])}) "
                "nor an existing file")
        from vbi.io import read_profile

        profile = read_profile(path)
        if not profile.covers(0.0, length):
            raise InputError(
                f"--profile {spec!r} covers [{profile.start:g}, {profile.end:g}] m; the wheels "
                f"travel over [0, {length:g}] m")
    else:
        profile = _generated(kind, fields, spec, length)
    if tyre_patch > 0.0:
        profile = moving_average(profile, tyre_patch)
    return profile


def _generated(kind: str, fields: list[str], spec: str, length: float) -> Profile:
    if len(fields) not in _ARITY[kind]:
        raise InputError(f"--profile {spec!r}: {kind} takes {' or '.join(map(str, _ARITY[kind]))}"
                         f" value(s) after the name (see vbi run --help), got {len(fields)}")
    shape = None
    if kind == "bump" and len(fields) == 4:
        shape = fields.pop().strip()
    try:
        values = [float(field) for field in fields]
    except ValueError:
        raise InputError(f"--profile {spec!r}: the values must be numbers [m]") from None
    if kind == "flat":
        x = np.arange(0.0, length + _SPACING, _SPACING)
        return Profile(x, np.zeros_like(x), name="flat")
    if kind == "step":
        return step_profile(length, *values, spacing=_SPACING)
    if kind == "ramp":
        return ramp_profile(length, *values, spacing=_SPACING)
    if kind == "bump":
        return bump_profile(length, *values, shape=shape or "cosine", spacing=_SPACING)
    return sine_profile(length, *values, spacing=_SPACING)
