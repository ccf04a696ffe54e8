"""International Roughness Index (ASTM E1926; Sayers 1995, TRR 1501).

The IRI is the average rectified suspension slope of the *golden car*, a quarter-car per unit
sprung mass (k1 = 653 s⁻², k2 = 63.3 s⁻², c = 6.0 s⁻¹, µ = 0.15) driven along the profile at
80 km/h. Sayers' slope form is used: the model is driven by the profile slope smoothed by a
250 mm moving average, so its "displacement" states are slopes and
``IRI = mean |z_s' - z_u'|`` [m/m], reported in m/km. The state is initialised from the
average slope over the first 11 m. The discrete model is exact for any uniform spacing dx: its
transition matrix is the matrix exponential ``ST = exp(A dx/v)`` and its input matrix
``PR = ∫_0^{dx/v} exp(A s) ds B`` (input held constant over each step), as in Sayers' program,
which writes it ``A⁻¹ (ST - I) B``; both come from one exponential of a block matrix
(:func:`vbi._lti.zero_order_hold`), which does not lose digits to the cancellation in
``ST - I``.

Non-uniform profiles are resampled to a uniform grid at their median spacing (linear
interpolation, logged). Arrays are accepted as ``iri(x, z)`` or a pair ``(x, z)`` and wrapped
as ``Profile(x, z)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vbi import _lti
from vbi._checks import positive
from vbi.errors import ParameterError, ParameterTypeError
from vbi.profiles import Profile, uniform_profile

__all__ = ["IRISegments", "iri", "iri_segments", "golden_car_matrices"]


#: Golden-car parameters per unit sprung mass (Sayers 1995): tyre k1 [1/s²], suspension
#: k2 [1/s²], suspension damping c [1/s], unsprung/sprung mass ratio mu [-].
GOLDEN_CAR = {"k1": 653.0, "k2": 63.3, "c": 6.0, "mu": 0.15}
#: Simulated speed [m/s] (80 km/h).
IRI_SPEED = 80.0 / 3.6
#: Base length of the moving average applied to the profile slope [m].
IRI_BASE_LENGTH = 0.25
#: The initial state is the average slope over this distance [m].
IRI_INITIAL_LENGTH = 11.0


def golden_car_matrices(spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discrete golden-car matrices for a profile spacing ``spacing`` [m].

    State ``Z = [z_s, ż_s, z_u, ż_u]`` (sprung and unsprung "displacements", in the slope form
    slopes [-], and their rates [1/s]); input: the smoothed profile slope [-].

    Returns
    -------
    ST : ndarray, shape (4, 4)
        ``exp(A dt)``, ``dt = spacing / v``.
    PR : ndarray, shape (4,)
        ``∫_0^dt exp(A s) ds B`` (zero-order hold of the input over a step; Sayers writes it
        ``A⁻¹ (ST - I) B``).
    """
    spacing = positive("spacing", spacing)
    k1, k2, c, mu = (GOLDEN_CAR[key] for key in ("k1", "k2", "c", "mu"))
    # z_s'' = -k2 (z_s - z_u) - c (z_s' - z_u');  mu z_u'' = -(sprung force) - k1 (z_u - y)
    a = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-k2, -c, k2, c],
            [0.0, 0.0, 0.0, 1.0],
            [k2 / mu, c / mu, -(k1 + k2) / mu, -c / mu],
        ]
    )
    b = np.array([0.0, 0.0, 0.0, k1 / mu])
    st, pr = _lti.zero_order_hold(a, b[:, None], spacing / IRI_SPEED)
    return st, pr[:, 0]


@dataclass(frozen=True)
class IRISegments:
    """IRI per fixed-length segment, like ProVAL's fixed-interval report.

    Attributes
    ----------
    starts, ends : ndarray, shape (n_segments,) [m]
        Road coordinates of each segment's ends.
    values : ndarray, shape (n_segments,) [m/km]
        IRI of each segment.
    segment_length : float [m]
    """

    starts: np.ndarray
    ends: np.ndarray
    values: np.ndarray
    segment_length: float

    def __len__(self) -> int:
        return self.values.size


def _golden_car_response(spacing: float, slope: np.ndarray, initial: float) -> np.ndarray:
    """``z_s' - z_u'`` after each step of ``Z_{j+1} = ST Z_j + PR u_j``, ``Z_0 = [s0, 0, s0, 0]``.

    Run in the golden car's modal coordinates by :func:`vbi._lti.stationary_recursion` (four
    first-order recurrences in compiled code). Same result as iterating with ST and PR, to
    rounding.
    """
    st, pr = golden_car_matrices(spacing)
    start = np.array([initial, 0.0, initial, 0.0])
    forcing = slope[:, None, None] * pr  # PR u_j, shape (n_steps, 1, 4)
    output = np.array([[1.0, 0.0, -1.0, 0.0]])  # z_s' - z_u' = C Z
    return _lti.stationary_recursion(st[None], forcing, start[None], output)[:, 0, 0]


def _rectified_slopes(profile: Profile) -> tuple[np.ndarray, np.ndarray]:
    """Per-step |z_s' - z_u'| [-] of the golden car, and the road coordinate of each step [m]."""
    profile = uniform_profile(profile)
    dx = profile.spacing
    # 250 mm moving average of the slope (Sayers 1995); at spacings above 250 mm, none (the
    # base is one interval, as in Sayers' program). When dx does not divide 250 mm the far end
    # of the base is read by linear interpolation, so the base stays exactly 250 mm (Sayers
    # rounds it to whole samples instead).
    base = max(IRI_BASE_LENGTH, dx)
    minimum = IRI_INITIAL_LENGTH + base
    if profile.length < minimum * (1.0 - 1e-9):
        raise ParameterError(
            f"profile is too short for the IRI: length {profile.length!r} m, needs at least "
            f"{minimum!r} m (11 m for the initial slope plus the {base!r} m smoothing base)"
        )
    z = profile.z
    steps = int(np.sum(profile.x + base <= profile.end + 1e-9 * dx))
    near = profile.x[:steps]
    far = np.minimum(near + base, profile.end)
    slope = (profile.height(far) - z[:steps]) / base
    # Initial state: the average slope over the first 11 m, at rest (Sayers 1995).
    z0 = (profile.height(profile.start + IRI_INITIAL_LENGTH) - z[0]) / IRI_INITIAL_LENGTH
    rectified = np.abs(_golden_car_response(dx, slope, z0))
    # Step j uses the slope over [x_j, x_j + base]; it is located at the middle of that base.
    where = near + 0.5 * base
    return rectified, where


def _as_profile(profile: Any, z: Any = None) -> Profile:
    """``profile`` as a :class:`Profile`: one already, ``(x, z)`` arrays, or a pair of them."""
    if z is not None:
        return Profile(profile, z)
    if isinstance(profile, Profile):
        return profile
    if isinstance(profile, tuple) and len(profile) == 2:
        return Profile(*profile)
    raise ParameterTypeError(
        f"profile must be a vbi.Profile, or the arrays x [m] and z [m] (iri(x, z), "
        f"iri_segments((x, z), L)), got {type(profile).__name__}; e.g. vbi.Profile(x, z)"
    )


def _is_tracks(profile: Any) -> bool:
    """True for a list or tuple of Profiles (several wheel tracks)."""
    return (isinstance(profile, (list, tuple)) and len(profile) > 0
            and all(isinstance(track, Profile) for track in profile))


def iri(profile: Profile | Sequence[Profile] | Any, z: Any = None, *,
        segment_length: float | None = None) -> float | np.ndarray:
    """Overall International Roughness Index [m/km] of a profile, or of each of several tracks.

    Parameters
    ----------
    profile : Profile, sequence of Profile, or array_like, shape (n,) [m]
        The profile, at least 11.25 m long (11 m initialisation plus the smoothing base); or
        its distances ``x`` (strictly increasing) with the heights as ``z``, or a pair
        ``(x, z)``. Non-uniform profiles are resampled at their median spacing. A list or
        tuple of Profiles (wheel tracks) gives one IRI per track (for their HRI and MRI see
        :mod:`vbi.metrics.ride`).
    z : array_like, shape (n,), optional [m]
        Heights, when ``profile`` is the distances.
    segment_length : float, optional [m]
        If given, the IRI over the whole segments of :func:`iri_segments` only (the mean of
        their values; a trailing remainder shorter than one segment is left out). By default
        the whole profile.

    Returns
    -------
    float [m/km], or ndarray, shape (n_tracks,) [m/km] for a sequence of tracks
    """
    if z is None and _is_tracks(profile):
        return np.array([iri(track, segment_length=segment_length) for track in profile])
    profile = _as_profile(profile, z)
    if segment_length is not None:
        return float(np.mean(iri_segments(profile, segment_length).values))
    rectified, _ = _rectified_slopes(profile)
    return 1000.0 * float(np.mean(rectified))


def iri_segments(profile: Profile | tuple[Any, Any], segment_length: float) -> IRISegments:
    """IRI [m/km] of consecutive segments of ``segment_length`` [m] from the profile's start.

    ``profile`` is a :class:`Profile` or a pair of arrays ``(x, z)`` [m].

    One continuous golden-car run over the whole profile (initialised once, over the first
    11 m, as ProVAL does): each step's rectified slope is booked to the segment holding the
    middle of its smoothing base. Only whole segments are reported; a trailing remainder
    shorter than ``segment_length`` is left out.

    Raises
    ------
    ParameterError
        If ``segment_length <= 0``, or the profile holds no whole segment (empty segment list).
    """
    segment_length = positive("segment_length", segment_length)
    profile = uniform_profile(_as_profile(profile))
    count = int(math.floor(profile.length / segment_length * (1.0 + 1e-12)))
    if count < 1:
        raise ParameterError(
            f"segment_length {segment_length!r} m is longer than the profile "
            f"({profile.length!r} m): the segment list would be empty"
        )
    rectified, where = _rectified_slopes(profile)
    index = np.floor((where - profile.start) / segment_length).astype(int)
    keep = index < count
    sums = np.bincount(index[keep], weights=rectified[keep], minlength=count)
    steps = np.bincount(index[keep], minlength=count)
    starts = profile.start + segment_length * np.arange(count)
    return IRISegments(
        starts=starts,
        ends=starts + segment_length,
        values=1000.0 * sums / steps,
        segment_length=segment_length,
    )
