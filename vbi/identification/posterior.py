"""What the posterior draws of an identification give: profile bands and IRI with intervals.

The draws are those of the simulation smoother (Durbin & Koopman 2002) under the road or a
latent-force prior (:func:`vbi.identification.road.posterior_draws`, kept by
:func:`vbi.identify` with ``method="road"``, ``"latent"``, ``"matern"`` or ``"matern-tail"``
in ``info["contact_displacement_draws"]``, unless it was given ``draws=0``): draws of the
contact displacement ``w_v`` under each wheel, shape (n_draws, n_samples, n_axles) [m].

* **Profile bands relative to the chord.** Accelerations do not observe the vehicle's
  rigid-body position on the road (a road offset and grade cause no acceleration), so the raw
  band of ``w_v`` (relative to the start) grows with time and mostly measures that drift.
  :func:`profile_bands` references every draw and the mean to their chord between two road
  coordinates (:func:`vbi.profiles.remove_chord`, the drift correction of vbi), and gives the
  band of *that* profile, the one that is scored and reported.
* **IRI with an interval and exceedance probabilities.** :func:`iri_uncertainty` computes
  :func:`vbi.metrics.iri_segments` on every draw and gives, per segment, the posterior mean,
  a central interval and ``P(IRI > threshold)`` for each threshold (the share of draws above).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vbi import _checks
from vbi.errors import ParameterError
from vbi.profiles import Profile, remove_chord

__all__ = ["IRIUncertainty", "ProfileBands", "draws_of", "iri_uncertainty", "profile_bands"]


def draws_of(identification: Any) -> np.ndarray:
    """The posterior draws of ``w_v`` held by an identification, (n_draws, n_samples, n_axles).

    Raises
    ------
    ParameterError
        If the identification holds none (a method without draws, or ``draws=0``).
    """
    draws = identification.info.get("contact_displacement_draws")
    if draws is None:
        raise ParameterError(
            f"the identification (method={identification.method!r}) holds no posterior "
            "draws: identify with a prior that draws them (method='matern' with "
            "lam='matern-ml', or method='road' with lam='road-ml') and draws > 0 for profile "
            "bands and IRI intervals")
    return np.asarray(draws)


@dataclass(frozen=True)
class ProfileBands:
    """Posterior band of the profile under one wheel, relative to its chord.

    Attributes
    ----------
    x : ndarray, shape (n,) [m]
        Road coordinates inside ``[x_a, x_b]``.
    mean, lower, upper, std : ndarray, shape (n,) [m]
        Posterior mean (of the chord-referenced draws), central band at ``level`` and
        standard deviation.
    reference : (float, float) [m]
        ``(x_a, x_b)``: the chord's ends.
    level : float
    """

    x: np.ndarray
    mean: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    std: np.ndarray
    reference: tuple[float, float]
    level: float


def profile_bands(x: np.ndarray, draws: np.ndarray, x_a: float, x_b: float, *,
                  level: float = 0.95) -> ProfileBands:
    """Band of one wheel's profile relative to its chord between ``x_a`` and ``x_b``.

    Parameters
    ----------
    x : ndarray, shape (n_samples,) [m]
        Road coordinate of the wheel at each sample (increasing).
    draws : ndarray, shape (n_draws, n_samples) [m]
        Posterior draws of ``w_v`` under that wheel.
    x_a, x_b : float [m]
        Ends of the chord (and of the band).
    level : float
        Probability of the central band (0 < level < 1).

    Returns
    -------
    ProfileBands
    """
    x = _checks.finite_array("x", x, ndim=1)
    draws = _checks.finite_array("draws", draws, ndim=2)
    level = _checks.in_range("level", level, 0.0, 1.0)
    if draws.shape[1] != x.size:
        raise ParameterError(f"draws must have {x.size} columns (samples), got {draws.shape}")
    inside = (x >= x_a) & (x <= x_b)
    if inside.sum() < 2:
        raise ParameterError(
            f"the wheel has fewer than 2 samples in [{x_a}, {x_b}] m (it covers "
            f"{x[0]:.6g} to {x[-1]:.6g} m)")
    low, high = max(float(x_a), float(x[0])), min(float(x_b), float(x[-1]))
    referenced = remove_chord(x, draws.T, low, high).T  # every draw to its own chord
    kept = referenced[:, inside]
    tail = 0.5 * (1.0 - level)
    lower, upper = np.quantile(kept, [tail, 1.0 - tail], axis=0)
    return ProfileBands(x=x[inside], mean=kept.mean(axis=0), lower=lower, upper=upper,
                        std=kept.std(axis=0, ddof=1), reference=(low, high), level=level)


@dataclass(frozen=True)
class IRIUncertainty:
    """IRI per segment from the posterior draws.

    Attributes
    ----------
    starts, ends : ndarray, shape (n_segments,) [m]
    mean : ndarray, shape (n_segments,) [m/km]
        Posterior mean of the segment's IRI.
    lower, upper : ndarray, shape (n_segments,) [m/km]
        Central interval at ``level``.
    thresholds : ndarray, shape (n_thresholds,) [m/km]
    exceedance : ndarray, shape (n_segments, n_thresholds)
        ``P(IRI > threshold)``: share of the draws above it.
    level : float
    values : ndarray, shape (n_draws, n_segments) [m/km]
        IRI of every draw.
    """

    starts: np.ndarray
    ends: np.ndarray
    mean: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    thresholds: np.ndarray
    exceedance: np.ndarray
    level: float
    values: np.ndarray


def iri_uncertainty(x: np.ndarray, draws: np.ndarray, segment_length: float,
                    thresholds: Sequence[float] = (), *, level: float = 0.9,
                    start: float | None = None, end: float | None = None) -> IRIUncertainty:
    """IRI of each segment with its interval and exceedance probabilities, from the draws.

    Parameters
    ----------
    x : ndarray, shape (n_samples,) [m]
        Road coordinate of the wheel at each sample (increasing).
    draws : ndarray, shape (n_draws, n_samples) [m]
        Posterior draws of the profile under that wheel.
    segment_length : float [m]
        Length of the IRI segments (:func:`vbi.metrics.iri_segments`).
    thresholds : sequence of float [m/km]
        IRI values whose exceedance probability is wanted (> 0).
    level : float
        Probability of the central interval (0 < level < 1).
    start, end : float, optional [m]
        Part of the path to evaluate (default: all of it).

    Returns
    -------
    IRIUncertainty
    """
    from vbi.metrics import iri_segments

    x = _checks.finite_array("x", x, ndim=1)
    draws = _checks.finite_array("draws", draws, ndim=2)
    level = _checks.in_range("level", level, 0.0, 1.0)
    limits = np.atleast_1d(_checks.finite_array("thresholds", list(thresholds)))
    if limits.size and not (limits > 0.0).all():
        raise ParameterError(f"thresholds must be > 0 m/km, got {list(thresholds)!r}")
    if draws.shape[1] != x.size:
        raise ParameterError(f"draws must have {x.size} columns (samples), got {draws.shape}")
    keep = np.ones(x.size, dtype=bool)
    if start is not None:
        keep &= x >= start
    if end is not None:
        keep &= x <= end
    segments = [iri_segments(Profile(x[keep], draw[keep]), segment_length) for draw in draws]
    values = np.array([s.values for s in segments])  # (n_draws, n_segments)
    tail = 0.5 * (1.0 - level)
    lower, upper = np.quantile(values, [tail, 1.0 - tail], axis=0)
    exceedance = (values[:, :, None] > limits[None, None, :]).mean(axis=0)
    return IRIUncertainty(starts=segments[0].starts, ends=segments[0].ends,
                          mean=values.mean(axis=0), lower=lower, upper=upper,
                          thresholds=limits, exceedance=exceedance, level=level,
                          values=values)
