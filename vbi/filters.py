"""Profile filters in wavelength: zero-phase Butterworth high-, low- and band-pass, and the
band-limited comparison of two profiles.

A Butterworth filter of order ``N`` is designed digitally (``scipy.signal.butter``, bilinear
transform, second-order sections) at the normalised cut-off ``W = (1/λ_c) / n_Nyquist`` with
``n_Nyquist = 1 / (2 Δx)`` [cycle/m], and run forward and backward (``sosfiltfilt``). The
result has zero phase (no shift of any wavelength) and the gain ``|H(e^{iω})|²`` at
``ω = 2π Δx / λ``: the square of the single pass, so 0.5 (−6 dB) at a cut-off wavelength and
a roll-off of ``4N`` dB per octave (:func:`butterworth_gain` evaluates it).

Wavelength vocabulary (as in profile analysis): a **high-pass** at ``λ_c`` keeps wavelengths
*shorter* than ``λ_c`` (removes grade and long undulations), a **low-pass** keeps the *longer*
ones (removes texture and noise), a **band-pass** ``(λ_short, λ_long)`` keeps those between.
The 250 mm moving average of the IRI is :func:`vbi.moving_average` with ``window=0.25``.

Edges: the profile is extended at both ends by odd reflection over one longest cut-off
wavelength (at most the profile less one sample) before filtering; within about that
distance of the ends the output still carries some of the start-up transient.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.signal

from vbi._checks import choice, positive, positive_int
from vbi.errors import ParameterError, ParameterTypeError
from vbi.profiles import Profile, uniform_profile

__all__ = [
    "FILTER_KINDS",
    "ProfileComparison",
    "butterworth_filter",
    "butterworth_gain",
    "compare_profiles",
]

#: Filter kinds of :func:`butterworth_filter`, with scipy's name for each.
FILTER_KINDS = {"highpass": "highpass", "lowpass": "lowpass", "bandpass": "bandpass"}


def _design(kind: str, cutoff, spacing: float, order: int):
    """Second-order sections and the cut-off wavelengths [m] as a tuple."""
    kind = choice("kind", kind, FILTER_KINDS)
    order = positive_int("order", order)
    if kind == "bandpass":
        try:
            short, long = cutoff
        except (TypeError, ValueError) as exc:
            raise ParameterTypeError(
                f"cutoff of a bandpass must be a pair (short, long) of wavelengths in m, "
                f"got {cutoff!r}"
            ) from exc
        short, long = positive("cutoff[0]", short), positive("cutoff[1]", long)
        if not short < long:
            raise ParameterError(
                f"cutoff of a bandpass must be (short, long) with short < long, got {cutoff!r}"
            )
        wavelengths = (short, long)
    else:
        wavelengths = (positive("cutoff", cutoff),)
    shortest = min(wavelengths)
    if not shortest > 2.0 * spacing:
        raise ParameterError(
            f"cutoff wavelength {shortest!r} m must be longer than two spacings "
            f"(2 × {spacing!r} m, the Nyquist wavelength)"
        )
    # W = (1/λ) / (1/(2Δx)) = 2Δx/λ; a band-pass takes [W_long, W_short].
    normalised = sorted(2.0 * spacing / wavelength for wavelength in wavelengths)
    sos = scipy.signal.butter(order, normalised if kind == "bandpass" else normalised[0],
                              btype=FILTER_KINDS[kind], output="sos")
    return sos, wavelengths


def butterworth_gain(
    wavelengths, kind: str, cutoff, spacing: float, *, order: int = 2
) -> np.ndarray:
    """Designed gain [-] of :func:`butterworth_filter` at ``wavelengths`` [m].

    ``|H(e^{iω})|²`` of the digital filter at ``ω = 2π spacing / λ`` (forward and backward
    passes); the phase is zero.

    Parameters
    ----------
    wavelengths : array_like [m]
    kind, cutoff, order
        As for :func:`butterworth_filter`.
    spacing : float [m]
        Sample spacing of the profile.

    Returns
    -------
    ndarray, shape of ``wavelengths`` [-]
    """
    spacing = positive("spacing", spacing)
    sos, _ = _design(kind, cutoff, spacing, order)
    wavelengths = np.asarray(wavelengths, dtype=float)
    omega = 2.0 * np.pi * spacing / wavelengths
    _, response = scipy.signal.sosfreqz(sos, worN=np.atleast_1d(omega).ravel())
    return (np.abs(response) ** 2).reshape(wavelengths.shape)


def butterworth_filter(profile: Profile, kind: str, cutoff, *, order: int = 2) -> Profile:
    """Zero-phase Butterworth filter of a profile, with cut-offs given as wavelengths.

    Parameters
    ----------
    profile : Profile
        Non-uniform profiles are resampled at their median spacing.
    kind : {"highpass", "lowpass", "bandpass"}
        High-pass keeps wavelengths shorter than ``cutoff``, low-pass the longer ones,
        band-pass those between ``cutoff = (short, long)``.
    cutoff : float, or (float, float) for a band-pass [m]
        Cut-off wavelength(s), each longer than two spacings; the gain there is 0.5.
    order : int, default 2
        Order of the single pass (the forward-backward filter has twice its roll-off).

    Returns
    -------
    Profile
        Same coordinates and name, filtered heights.
    """
    profile = uniform_profile(profile)
    sos, wavelengths = _design(kind, cutoff, profile.spacing, order)
    padding = min(len(profile) - 1, int(math.ceil(max(wavelengths) / profile.spacing)))
    heights = scipy.signal.sosfiltfilt(sos, profile.z, padtype="odd", padlen=padding)
    return Profile(profile.x, heights, name=profile.name)


@dataclass(frozen=True)
class ProfileComparison:
    """An estimated profile against a reference, raw and in a waveband.

    Attributes
    ----------
    rmse : float [m]
        Root-mean-square of ``estimate - reference`` over the common range.
    band_rmse : float [m]
        The same after a zero-phase Butterworth band-pass of the difference over ``band``.
    band : (float, float) [m]
        Shortest and longest wavelength kept.
    start, end : float [m]
        The common range compared.
    """

    rmse: float
    band_rmse: float
    band: tuple[float, float]
    start: float
    end: float


def compare_profiles(
    estimate: Profile,
    reference: Profile,
    *,
    band: tuple[float, float] = (0.5, 50.0),
    order: int = 2,
) -> ProfileComparison:
    """RMSE of a profile against a reference, raw and in the waveband ``band``.

    The default band 0.5–50 m is the one the IRI responds to, where profile accuracy is
    usually stated beside the raw error. The estimate is read (linear interpolation) at the
    reference's samples inside the range both cover; the filter is linear, so filtering the
    difference equals the difference of the filtered profiles.

    Parameters
    ----------
    estimate, reference : Profile
    band : (float, float), default (0.5, 50.0) [m]
        Shortest and longest wavelength of the band-pass.
    order : int, default 2

    Returns
    -------
    ProfileComparison
    """
    for name, value in (("estimate", estimate), ("reference", reference)):
        if not isinstance(value, Profile):
            raise ParameterTypeError(f"{name} must be a vbi.Profile, got {type(value).__name__}")
    reference = uniform_profile(reference)
    start, end = max(estimate.start, reference.start), min(estimate.end, reference.end)
    if not end > start:
        raise ParameterError(
            f"estimate [{estimate.start:g}, {estimate.end:g}] m and reference "
            f"[{reference.start:g}, {reference.end:g}] m do not overlap"
        )
    tolerance = 1e-9 * reference.spacing
    inside = (reference.x >= start - tolerance) & (reference.x <= end + tolerance)
    x = reference.x[inside]
    if x.size < 3:
        raise ParameterError(
            f"the common range [{start:g}, {end:g}] m holds {x.size} reference samples; "
            "at least 3 are needed"
        )
    query = np.clip(x, estimate.start, estimate.end)  # ends within rounding of the range
    difference = Profile(x, estimate.height(query) - reference.z[inside])
    banded = butterworth_filter(difference, "bandpass", band, order=order)
    return ProfileComparison(
        rmse=float(np.sqrt(np.mean(difference.z**2))),
        band_rmse=float(np.sqrt(np.mean(banded.z**2))),
        band=(float(band[0]), float(band[1])),
        start=float(x[0]),
        end=float(x[-1]),
    )
