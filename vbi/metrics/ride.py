"""Ride statistics of wheel tracks: HRI and MRI, fixed-interval, continuous and localized IRI.

What a profile analyst reports beside the overall IRI (ASTM E1926; ProVAL's ride statistics):

* **MRI** (mean roughness index): the mean of the IRIs of the left and right wheel tracks.
* **HRI** (half-car roughness index): the IRI of the point-by-point average of the two tracks.
  The golden car is linear, so its response to the average profile is the average of its
  responses to the tracks, and ``|a + b| / 2 <= (|a| + |b|) / 2`` step by step: HRI <= MRI
  always, with equality for identical tracks, and HRI = 0 for antisymmetric ones.
* **Fixed intervals** with a start offset and a chainage, and the **continuous IRI**: the IRI
  of a window of ``base_length`` sliding sample by sample (ProVAL's defaults 25 ft = 7.62 m
  and 528 ft = 160.9 m), and the **localized roughness**: the stretches where that
  continuous IRI exceeds a threshold.

One pass, and what is exact
---------------------------
The golden car runs once over the whole profile, initialised once from the slope of its first
11 m (the rule of :func:`vbi.iri` and :func:`vbi.iri_segments`, as ProVAL does). Each step's
rectified slope ``|z_s' - z_u'|`` is booked to the window holding the middle of its 250 mm
smoothing base, exactly as :func:`vbi.iri_segments` books it, and a window's IRI is the mean
over its steps, taken from one cumulative sum (O(n) for all windows together). Therefore:

* *exact* (to rounding, 1e-13 relative): the continuous and interval IRIs are the window means
  of the single run; at windows that coincide with the segments of :func:`vbi.iri_segments`
  they equal its values. The cumulative sum is taken of the deviations from the mean
  rectified slope, so its partial sums stay small and a window's sum loses no digits however
  long the profile is.
* *not exact*: a window's value is not the IRI that :func:`vbi.iri` returns for the window cut
  out on its own. That re-initialises the golden car at the window's start from the window's
  own first 11 m (impossible for windows shorter than 11.25 m, such as 7.62 m), so the two
  differ by the initial transient, which decays over some tens of metres.
* Windows at the very ends hold fewer steps: the first step's base middle lies 125 mm after
  the profile's start and the last one 125 mm before its end (as in the first and last
  segments of :func:`vbi.iri_segments`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vbi._checks import non_negative, positive, real
from vbi.errors import ParameterError, ParameterTypeError
from vbi.metrics.iri import IRI_BASE_LENGTH, IRISegments, _rectified_slopes, iri
from vbi.profiles import Profile, uniform_profile

__all__ = [
    "ContinuousIRI",
    "LocalizedRoughness",
    "RideStatistics",
    "RoughStretch",
    "check_tracks",
    "continuous_iri",
    "hri",
    "interval_iri",
    "localized_roughness",
    "mri",
    "ride_statistics",
]

# Two tracks share a grid when their coordinates agree to this fraction of a spacing.
_GRID_RTOL = 1e-9


def _track_name(track: Profile, index: int) -> str:
    return repr(track.name) if track.name is not None else f"track {index + 1}"


def check_tracks(tracks: Sequence[Profile]) -> list[Profile]:
    """The wheel tracks as a list, after checking that they share one sample grid.

    Parameters
    ----------
    tracks : sequence of Profile
        At least one; all with the same number of samples at the same coordinates (to 1e-9 of
        a spacing): the same start, length and spacing.

    Returns
    -------
    list of Profile

    Raises
    ------
    TypeError
        If an entry is not a Profile.
    ParameterError
        If there is none, or two tracks differ in length, start or spacing.
    """
    if isinstance(tracks, Profile):
        tracks = [tracks]
    tracks = list(tracks)
    if not tracks:
        raise ParameterError("tracks must hold at least one Profile, got none")
    for i, track in enumerate(tracks):
        if not isinstance(track, Profile):
            raise ParameterTypeError(
                f"tracks[{i}] must be a vbi.Profile, got {type(track).__name__}"
            )
    first = tracks[0]
    step = float(np.min(np.diff(first.x)))
    for i, track in enumerate(tracks[1:], start=1):
        if len(track) != len(first) or abs(track.start - first.start) > _GRID_RTOL * step:
            what = "equal lengths" if len(track) != len(first) else "the same start"
            raise ParameterError(
                f"tracks must have {what}: {_track_name(first, 0)} has {len(first)} "
                f"samples over [{first.start:g}, {first.end:g}] m, {_track_name(track, i)} has "
                f"{len(track)} over [{track.start:g}, {track.end:g}] m"
            )
        if np.max(np.abs(track.x - first.x)) > _GRID_RTOL * step:
            spacing = [
                "non-uniform" if p.spacing is None else f"{p.spacing:g} m" for p in (first, track)
            ]
            raise ParameterError(
                f"tracks must have equal spacings: {_track_name(first, 0)} has {spacing[0]}, "
                f"{_track_name(track, i)} has {spacing[1]} (resample one onto the other's grid)"
            )
    return tracks


def _average_track(tracks: Sequence[Profile]) -> Profile:
    """The point-by-point average of tracks on one grid (the HRI's profile)."""
    heights = np.mean([track.z for track in tracks], axis=0)
    return Profile(tracks[0].x, heights, name="average")


def hri(left: Profile, right: Profile) -> float:
    """Half-car roughness index [m/km]: the IRI of the average of the two tracks.

    Parameters
    ----------
    left, right : Profile
        The two wheel tracks on one grid (:func:`check_tracks`).

    Returns
    -------
    float [m/km]
    """
    tracks = check_tracks([left, right])
    return iri(_average_track(tracks))


def mri(left: Profile, right: Profile) -> float:
    """Mean roughness index [m/km]: the mean of the IRIs of the two tracks.

    Parameters
    ----------
    left, right : Profile
        The two wheel tracks on one grid (:func:`check_tracks`).

    Returns
    -------
    float [m/km]
    """
    tracks = check_tracks([left, right])
    return float(np.mean([iri(track) for track in tracks]))


@dataclass(frozen=True)
class RideStatistics:
    """IRI of each track, MRI and HRI.

    Attributes
    ----------
    names : tuple of str
        Track names, in the order given.
    iri : ndarray, shape (n_tracks,) [m/km]
    mri : float [m/km]
        Mean of ``iri``.
    hri : float [m/km]
        IRI of the average of the tracks.
    """

    names: tuple[str, ...]
    iri: np.ndarray
    mri: float
    hri: float


def ride_statistics(tracks: Sequence[Profile]) -> RideStatistics:
    """IRI per track, MRI and HRI of wheel tracks on one grid.

    For the usual two tracks (left, right) these are the statistics of ASTM E1926 and ProVAL;
    with more tracks MRI is the mean over all of them and HRI the IRI of their average.

    Parameters
    ----------
    tracks : sequence of Profile
        On one grid (:func:`check_tracks`), each at least 11.25 m long.

    Returns
    -------
    RideStatistics
    """
    tracks = check_tracks(tracks)
    values = np.array([iri(track) for track in tracks])
    names = tuple(t.name if t.name is not None else f"track {i + 1}" for i, t in enumerate(tracks))
    return RideStatistics(names=names, iri=values, mri=float(np.mean(values)),
                          hri=iri(_average_track(tracks)))


# ------------------------------------------------------------------- windows of one run
def _check_base(name: str, base_length: float, profile: Profile) -> float:
    base_length = positive(name, base_length)
    minimum = max(IRI_BASE_LENGTH, profile.spacing)
    if base_length < minimum * (1.0 - 1e-9):
        raise ParameterError(
            f"{name} must be at least {minimum!r} m (the IRI's 250 mm slope base, and at least "
            f"one sample spacing), got {base_length!r} m"
        )
    if base_length > profile.length * (1.0 + 1e-12):
        raise ParameterError(
            f"{name} {base_length!r} m is longer than the profile ({profile.length!r} m)"
        )
    return base_length


def _window_means(profile: Profile, lows: np.ndarray, highs: np.ndarray) -> np.ndarray:
    """IRI [m/km] of the windows ``[lows, highs)`` [m] from one golden-car run over ``profile``.

    A step belongs to the window holding the middle of its smoothing base (the rule of
    :func:`vbi.iri_segments`). Window sums come from one cumulative sum of the deviations of
    the rectified slope from its mean, whose partial sums stay small (a random walk instead
    of a ramp), so a window's sum keeps full precision on any profile length.
    """
    rectified, where = _rectified_slopes(profile)
    mean = float(np.mean(rectified))
    walk = np.concatenate(([0.0], np.cumsum(rectified - mean)))
    lo = np.searchsorted(where, lows, side="left")
    hi = np.searchsorted(where, highs, side="left")
    steps = hi - lo
    # Eq.: mean over window = (C[hi] - C[lo]) / steps + mean, C the cumulative deviation.
    return 1000.0 * ((walk[hi] - walk[lo]) / steps + mean)


def interval_iri(
    profile: Profile,
    interval_length: float,
    *,
    offset: float = 0.0,
    chainage: float | None = None,
) -> IRISegments:
    """IRI [m/km] of consecutive fixed intervals, from a start offset, reported in chainage.

    The intervals are ``[start + offset + k L, start + offset + (k+1) L)`` for every whole
    interval inside the profile (a trailing remainder is left out), scored from one golden-car
    run over the whole profile (see the module notes). With ``offset = 0`` the values equal
    those of :func:`vbi.iri_segments`.

    Parameters
    ----------
    profile : Profile
        At least 11.25 m long; non-uniform profiles are resampled at their median spacing.
    interval_length : float [m]
        ``L``, at least 250 mm and one spacing.
    offset : float, default 0 [m]
        Distance from the profile's start to the first interval, >= 0.
    chainage : float, optional [m]
        Chainage (station) of the profile's first sample; the reported ``starts`` and ``ends``
        are ``chainage + (x - start)``. By default the profile's own coordinates.

    Returns
    -------
    IRISegments
        ``starts``, ``ends`` in chainage [m], ``values`` [m/km], ``segment_length = L``.

    Raises
    ------
    ParameterError
        If ``interval_length`` is below the minimum, ``offset < 0``, or no whole interval fits.
    """
    profile = uniform_profile(profile)
    interval_length = _check_base("interval_length", interval_length, profile)
    offset = non_negative("offset", offset)
    origin = profile.start if chainage is None else real("chainage", chainage)
    count = int(math.floor((profile.length - offset) / interval_length * (1.0 + 1e-12)))
    if count < 1:
        raise ParameterError(
            f"no whole interval of {interval_length!r} m fits after the offset {offset!r} m in "
            f"the profile ({profile.length!r} m)"
        )
    lows = profile.start + offset + interval_length * np.arange(count)
    values = _window_means(profile, lows, lows + interval_length)
    starts = origin + (lows - profile.start)
    return IRISegments(starts=starts, ends=starts + interval_length, values=values,
                       segment_length=interval_length)


@dataclass(frozen=True)
class ContinuousIRI:
    """IRI of a window sliding sample by sample (ProVAL's continuous IRI).

    Attributes
    ----------
    starts, ends : ndarray, shape (n_windows,) [m]
        Window ``[start, start + base_length)`` for every sample ``start`` whose window lies
        inside the profile.
    values : ndarray, shape (n_windows,) [m/km]
    base_length : float [m]
    step : float [m]
        The sample spacing (the windows' stride).
    """

    starts: np.ndarray
    ends: np.ndarray
    values: np.ndarray
    base_length: float
    step: float

    @property
    def centres(self) -> np.ndarray:
        """Window middles [m], where the continuous IRI is plotted and located."""
        return self.starts + 0.5 * self.base_length

    def __len__(self) -> int:
        return self.values.size


def continuous_iri(profile: Profile, base_length: float) -> ContinuousIRI:
    """Continuous IRI [m/km]: the IRI of every window of ``base_length`` along the profile.

    One golden-car run and one cumulative sum for all windows (cost linear in the profile
    length, independent of the base length); see the module notes for what is exact.

    Parameters
    ----------
    profile : Profile
        At least 11.25 m and ``base_length`` long; non-uniform profiles are resampled.
    base_length : float [m]
        Window length, at least 250 mm (the IRI's slope base) and one spacing; ProVAL's
        defaults are 7.62 m (25 ft) and 160.9 m (528 ft).

    Returns
    -------
    ContinuousIRI
    """
    profile = uniform_profile(profile)
    base_length = _check_base("base_length", base_length, profile)
    tolerance = 1e-9 * profile.spacing
    starts = profile.x[profile.x + base_length <= profile.end + tolerance]
    values = _window_means(profile, starts, starts + base_length)
    return ContinuousIRI(starts=starts.copy(), ends=starts + base_length, values=values,
                         base_length=base_length, step=profile.spacing)


@dataclass(frozen=True)
class RoughStretch:
    """One stretch of localized roughness.

    Attributes
    ----------
    start, end, length : float [m]
        The run of window centres whose continuous IRI exceeds the threshold, widened by half
        a step at both ends (so ``k`` windows make ``k`` steps).
    peak : float [m/km]
        Highest continuous IRI in the stretch.
    peak_position : float [m]
        Centre of the window with the peak.
    """

    start: float
    end: float
    length: float
    peak: float
    peak_position: float


@dataclass(frozen=True)
class LocalizedRoughness:
    """Stretches where the continuous IRI exceeds a threshold.

    Attributes
    ----------
    stretches : tuple of RoughStretch
        In order along the road.
    threshold : float [m/km]
    continuous : ContinuousIRI
        The continuous IRI they come from.
    """

    stretches: tuple[RoughStretch, ...]
    threshold: float
    continuous: ContinuousIRI

    def __len__(self) -> int:
        return len(self.stretches)


def localized_roughness(
    profile: Profile, base_length: float, threshold: float
) -> LocalizedRoughness:
    """Stretches whose continuous IRI over ``base_length`` exceeds ``threshold``.

    Parameters
    ----------
    profile : Profile
    base_length : float [m]
        As for :func:`continuous_iri` (ProVAL: 7.62 m).
    threshold : float [m/km]
        > 0.

    Returns
    -------
    LocalizedRoughness

    Raises
    ------
    ParameterError
        If ``threshold <= 0`` or the base length is not accepted.
    """
    threshold = positive("threshold", threshold)
    continuous = continuous_iri(profile, base_length)
    above = np.concatenate(([False], continuous.values > threshold, [False]))
    edges = np.flatnonzero(np.diff(above.astype(np.int8)))
    first, last = edges[0::2], edges[1::2] - 1  # index runs [first, last] above threshold
    centres = continuous.centres
    half = 0.5 * continuous.step
    stretches = []
    for a, b in zip(first, last, strict=True):
        peak = a + int(np.argmax(continuous.values[a : b + 1]))
        start, end = float(centres[a] - half), float(centres[b] + half)
        stretches.append(RoughStretch(start=start, end=end, length=end - start,
                                      peak=float(continuous.values[peak]),
                                      peak_position=float(centres[peak])))
    return LocalizedRoughness(stretches=tuple(stretches), threshold=threshold,
                              continuous=continuous)
