"""Road profiles: the :class:`Profile` container, ISO 8608 random profiles and the tyre patch.

A profile is a set of heights ``z`` [m] (y up) at strictly increasing road coordinates ``x`` [m]
(the vehicle travels in +x), read between samples by linear interpolation.

Random profiles follow ISO 8608 (1995): a one-sided displacement PSD
``G_d(n) = G_d(n0) (n / n0)^-w`` [m³] over spatial frequency ``n`` [cycle/m], with
``n0 = 0.1 cycle/m``, realised by random-phase superposition of cosines (Agostinacchio, Ciampa &
Olita 2014, Eq. 8), evaluated with one inverse real FFT. The paper then applies a 0.24 m moving
average for the tyre contact patch (after Harris et al. 2007).

Deterministic inputs (VBI-2D's road options): :func:`step_profile`, :func:`ramp_profile`,
:func:`bump_profile` (half-sine or cosine), :func:`sine_profile`; a measured profile is read by
:func:`vbi.io.read_profile`. None of them is smoothed: apply :func:`moving_average` for the tyre
patch explicitly.
"""

from __future__ import annotations

import logging
import math
from types import MappingProxyType

import numpy as np

from vbi._checks import finite_array, frequency_band, positive, random_seed, real
from vbi.errors import ParameterError, ParameterTypeError

__all__ = [
    "BUMP_SHAPES",
    "ISO8608_CLASSES",
    "ISO8608_REFERENCE_FREQUENCY",
    "Profile",
    "bump_profile",
    "iso8608_profile",
    "moving_average",
    "remove_chord",
    "ramp_profile",
    "sine_profile",
    "step_profile",
    "uniform_profile",
]

logger = logging.getLogger(__name__)

#: ISO 8608 reference spatial frequency n0 [cycle/m].
ISO8608_REFERENCE_FREQUENCY = 0.1

#: ISO 8608 roughness classes: letter -> (lower limit, geometric mean, upper limit) of
#: G_d(n0) [m³]. Mean of class k (A = 0) is 16·4^k e-6, limits 2^(2k+3) e-6 and 2^(2k+5) e-6.
#: ISO 8608 leaves A's lower and H's upper limit open; the classifier
#: (:func:`vbi.metrics.iso_class`) therefore gives A below 32e-6 and H above 131072e-6.
ISO8608_CLASSES = MappingProxyType(
    {
        letter: (2.0 ** (2 * k + 3) * 1e-6, 2.0 ** (2 * k + 4) * 1e-6, 2.0 ** (2 * k + 5) * 1e-6)
        for k, letter in enumerate("ABCDEFGH")
    }
)

# Two spacings count as equal when they differ by less than this fraction (plus the rounding
# floor of the coordinates themselves, see Profile.spacing).
_UNIFORM_RTOL = 1e-9
# Query points may lie this fraction of the profile length outside [start, end].
_RANGE_RTOL = 1e-9
# The FFT period is at least this many wavelengths of the band's lower limit, so that the
# lowest octave of the band holds several frequency lines.
_LINES_PER_LOWEST_FREQUENCY = 8


#: Smallest sample step [m] for which :func:`numpy.gradient`'s formula is used: it divides by
#: products of two steps, which underflow (lose digits, then reach zero) below about 1e-154.
_GRADIENT_MIN_STEP = 1e-150


def _sample_slopes(steps: np.ndarray, z: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Slopes dz/dx [-] at the samples: ``np.gradient(z, x)`` (second-order central differences
    inside, first-order one-sided differences at the ends).

    For steps ``h = diff(x)`` [m] below :data:`_GRADIENT_MIN_STEP` the same formulas are
    evaluated as the steps' weighted mean of the neighbouring secants ``s_i = Δz_i / h_i``:
    ``(h_{i+1} s_i + h_i s_{i+1}) / (h_i + h_{i+1})`` inside, ``s_0`` and ``s_{n−2}`` at the
    ends (algebraically equal, without products of steps); elsewhere ``np.gradient`` itself,
    so that the slopes of every ordinary profile are those vbi always had, bit for bit.
    """
    if steps.min() >= _GRADIENT_MIN_STEP:
        return np.gradient(z, x)
    secant = np.diff(z) / steps
    slope = np.empty_like(z)
    slope[0], slope[-1] = secant[0], secant[-1]
    before, after = steps[:-1], steps[1:]
    slope[1:-1] = (after * secant[:-1] + before * secant[1:]) / (before + after)
    return slope


class Profile:
    """Road profile: heights z [m] at strictly increasing road coordinates x [m].

    Heights between samples are read by linear interpolation.

    Parameters
    ----------
    x : array_like, shape (n_samples,) [m]
        Road coordinates, strictly increasing, at least two, finite.
    z : array_like, shape (n_samples,) [m]
        Heights, y up, finite.
    name : str, optional
        Label used in plots and reports.

    Attributes
    ----------
    x, z : ndarray, shape (n_samples,) [m]
        Read-only copies of the coordinates and heights.
    name : str or None
    start, end, length : float [m]
    spacing : float or None [m]
        The sample spacing if the samples are uniform (every interval within 1e-9 of the mean
        interval, relative, plus the rounding floor 8·eps·max|x| of the coordinates), else None.
    """

    def __init__(self, x, z, *, name: str | None = None) -> None:
        x = finite_array("x", x, ndim=1).copy()
        z = finite_array("z", z, ndim=1).copy()
        if x.size < 2:
            raise ParameterError(f"x must hold at least 2 samples, got {x.size}")
        if z.shape != x.shape:
            raise ParameterError(f"z must have the shape of x {x.shape}, got {z.shape}")
        steps = np.diff(x)
        if not (steps > 0.0).all():
            i = int(np.argmax(steps <= 0.0))
            raise ParameterError(
                f"x must be strictly increasing, but x[{i}] = {x[i]!r} >= x[{i + 1}] = {x[i + 1]!r}"
            )
        if name is not None and not isinstance(name, str):
            raise ParameterTypeError(f"name must be a str or None, got {type(name).__name__}")
        x.flags.writeable = False
        z.flags.writeable = False
        self._x = x
        self._z = z
        self.name = name
        mean_step = (x[-1] - x[0]) / (x.size - 1)
        floor = 8.0 * np.finfo(float).eps * max(abs(x[0]), abs(x[-1]))
        uniform = np.abs(steps - mean_step).max() <= _UNIFORM_RTOL * mean_step + floor
        self._spacing = float(mean_step) if uniform else None
        # Slope at the samples (second-order central differences inside, one-sided first-order
        # differences at both ends), read between samples by linear interpolation.
        self._slope = _sample_slopes(steps, z, x)

    @property
    def x(self) -> np.ndarray:
        """Road coordinates [m], shape (n_samples,), read-only."""
        return self._x

    @property
    def z(self) -> np.ndarray:
        """Heights [m], shape (n_samples,), read-only."""
        return self._z

    @property
    def start(self) -> float:
        """First road coordinate [m]."""
        return float(self._x[0])

    @property
    def end(self) -> float:
        """Last road coordinate [m]."""
        return float(self._x[-1])

    @property
    def length(self) -> float:
        """``end - start`` [m]."""
        return self.end - self.start

    @property
    def spacing(self) -> float | None:
        """Uniform sample spacing [m], or None if the samples are not uniform."""
        return self._spacing

    def __len__(self) -> int:
        return self._x.size

    def __repr__(self) -> str:
        spacing = "non-uniform" if self._spacing is None else f"spacing={self._spacing:g} m"
        name = "" if self.name is None else f"{self.name!r}, "
        return f"Profile({name}{self.start:g}..{self.end:g} m, {self._x.size} samples, {spacing})"

    def _query(self, x) -> np.ndarray:
        query = finite_array("x", x)
        tolerance = _RANGE_RTOL * self.length
        outside = (query < self.start - tolerance) | (query > self.end + tolerance)
        if outside.any():
            bad = query[outside]
            raise ParameterError(
                f"x must lie in the profile's range [{self.start!r}, {self.end!r}] m; "
                f"{bad.size} value(s) outside, from {bad.min()!r} to {bad.max()!r} m"
            )
        return query

    def height(self, x) -> np.ndarray:
        """Height [m] at road coordinates ``x`` [m] by linear interpolation.

        Parameters
        ----------
        x : float or array_like [m]
            Coordinates in ``[start, end]`` (up to 1e-9·length outside, read as the end value).

        Returns
        -------
        ndarray, shape of ``x`` [m]
        """
        query = self._query(x)
        return np.interp(query, self._x, self._z)

    def slope(self, x) -> np.ndarray:
        """Slope dz/dx [-] at road coordinates ``x`` [m].

        The slope at the samples is that of ``np.gradient(z, x)`` (second-order central
        differences inside, first-order one-sided differences at the two ends); between samples
        it is interpolated linearly. It is therefore continuous, but it is not the derivative of
        the piecewise-linear :meth:`height` (which jumps at the samples).

        Parameters
        ----------
        x : float or array_like [m]
            Coordinates in ``[start, end]``.

        Returns
        -------
        ndarray, shape of ``x`` [-]
        """
        query = self._query(x)
        return np.interp(query, self._x, self._slope)

    def covers(self, low: float, high: float) -> bool:
        """True if ``[low, high]`` [m] lies inside ``[start, end]`` (to 1e-9·length)."""
        low, high = _interval(low, high)
        tolerance = _RANGE_RTOL * self.length
        return self.start - tolerance <= low and high <= self.end + tolerance

    def segment(self, low: float, high: float) -> Profile:
        """The samples with ``low <= x <= high`` [m], as a new Profile with the same name.

        No points are interpolated, so a uniform profile stays uniform on the same grid; the
        segment's ends are the first and last samples inside ``[low, high]`` (a sample within
        1e-9 of a spacing outside counts as inside).

        Raises
        ------
        ParameterError
            If ``[low, high]`` is not covered by the profile, or holds fewer than 2 samples.
        """
        low, high = _interval(low, high)
        if not self.covers(low, high):
            raise ParameterError(
                f"segment [{low!r}, {high!r}] m is not inside the profile's range "
                f"[{self.start!r}, {self.end!r}] m"
            )
        tolerance = _RANGE_RTOL * float(np.diff(self._x).min())
        inside = (self._x >= low - tolerance) & (self._x <= high + tolerance)
        if inside.sum() < 2:
            raise ParameterError(
                f"segment [{low!r}, {high!r}] m holds {int(inside.sum())} sample(s); "
                "at least 2 are needed"
            )
        return Profile(self._x[inside], self._z[inside], name=self.name)

    def drift_corrected(self, x_a: float | None = None, x_b: float | None = None) -> Profile:
        """The profile minus its chord between ``x_a`` and ``x_b`` (:func:`remove_chord`).

        ``x_a``, ``x_b`` [m] default to the profile's ends. This is vbi's one drift reference,
        used by scoring, plots and the command line.
        """
        x_a = self.start if x_a is None else x_a
        x_b = self.end if x_b is None else x_b
        return Profile(self._x, remove_chord(self._x, self._z, x_a, x_b), name=self.name)

    def resampled(self, spacing: float) -> Profile:
        """The profile on the uniform grid ``start + k·spacing`` [m] up to ``end``.

        Heights come from linear interpolation. The last grid point is the last one not beyond
        ``end`` (to 1e-9 of a spacing), so the range can shrink by less than one spacing.
        """
        spacing = positive("spacing", spacing)
        count = int(math.floor(self.length / spacing * (1.0 + 1e-12) + 1e-9)) + 1
        if count < 2:
            raise ParameterError(
                f"spacing must be <= the profile length {self.length!r} m, got {spacing!r}"
            )
        x = self.start + spacing * np.arange(count)
        return Profile(x, np.interp(x, self._x, self._z), name=self.name)


def remove_chord(x: np.ndarray, z: np.ndarray, x_a: float, x_b: float) -> np.ndarray:
    """``z`` minus the straight line through its values at ``x_a`` and ``x_b`` (the chord).

    The drift correction of vbi (paper §3.2.1: the identified elevations at the start and end
    of the bridge are made equal; here between any two positions). Accelerations cannot observe
    a vehicle's rigid-body position and velocity, so a profile identified from them carries an
    offset and a linear drift; after this correction the profile is zero at ``x_a`` and ``x_b``
    and a true and an identified profile corrected alike compare on the same reference. IRI is
    unchanged by it (a constant grade gives IRI 0); a PSD changes only at the longest
    wavelengths.

    Parameters
    ----------
    x : ndarray, shape (n,) [m]
        Increasing positions.
    z : ndarray, shape (n,) or (n, k) [m]
        Heights (several columns share ``x``).
    x_a, x_b : float [m]
        ``x_a < x_b``; values at them come from linear interpolation (clamped to the ends).

    Returns
    -------
    ndarray, same shape as ``z`` [m]
    """
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    if not x_a < x_b:
        raise ParameterError(f"the chord needs x_a < x_b, got x_a={x_a!r}, x_b={x_b!r}")
    columns = z.reshape(z.shape[0], -1)
    ends = np.array([np.interp([x_a, x_b], x, column) for column in columns.T]).T  # (2, k)
    fraction = ((x - x_a) / (x_b - x_a))[:, None]
    chord = ends[0] + (ends[1] - ends[0]) * fraction
    return (columns - chord).reshape(z.shape)


def uniform_profile(profile: Profile) -> Profile:
    """``profile`` itself if its samples are uniform, else resampled at its median spacing.

    The analyses that need a uniform spacing (IRI, PSD) call this, so a non-uniform profile is
    resampled (and the resampling logged), never rejected.

    Raises
    ------
    TypeError
        If ``profile`` is not a :class:`Profile`.
    """
    if not isinstance(profile, Profile):
        raise ParameterTypeError(
            f"profile must be a vbi.profiles.Profile, got {type(profile).__name__}; "
            "wrap arrays as Profile(x, z)"
        )
    if profile.spacing is not None:
        return profile
    spacing = float(np.median(np.diff(profile.x)))
    logger.info("non-uniform profile resampled at its median spacing %.6g m", spacing)
    return profile.resampled(spacing)


def _interval(low, high) -> tuple[float, float]:
    low = real("low", low)
    high = real("high", high)
    if not low < high:
        raise ParameterError(f"low must be < high, got low={low!r}, high={high!r}")
    return low, high


def _cumulative_integral(x: np.ndarray, z: np.ndarray, at: np.ndarray) -> np.ndarray:
    """∫_{x[0]}^{at} z(s) ds of the piecewise-linear z, exactly, for ``at`` in [x[0], x[-1]]."""
    nodes = np.concatenate(([0.0], np.cumsum(0.5 * (z[1:] + z[:-1]) * np.diff(x))))
    i = np.clip(np.searchsorted(x, at, side="right") - 1, 0, x.size - 2)
    d = at - x[i]
    rate = (z[i + 1] - z[i]) / (x[i + 1] - x[i])
    return nodes[i] + z[i] * d + 0.5 * rate * d * d


def moving_average(profile: Profile, window: float = 0.24) -> Profile:
    """Centred moving average of a profile over ``window`` [m] (the tyre contact patch).

    The paper averages the heights over 0.24 m to model the tyre patch (Harris et al. 2007).
    Here the average is the exact mean of the piecewise-linear profile over
    ``[x - window/2, x + window/2]`` at every sample ``x``, so any spacing (uniform or not) and
    any window (not only a whole number of samples) is accepted and the result is centred
    (no phase shift). On a uniform grid whose spacing divides the window it equals the
    trapezoidal average of the samples in the window.

    Edges: the range does not shrink. Within ``window/2`` of either end the window shrinks
    *symmetrically* to twice the distance to that end, so the average stays centred and the
    two end samples keep their heights. (:func:`iso8608_profile` avoids the edge zone by
    generating the profile ``window/2`` longer at both ends before averaging.)

    Parameters
    ----------
    profile : Profile
    window : float, default 0.24 [m]
        Length of the averaging window, > 0.

    Returns
    -------
    Profile
        Same coordinates and name, averaged heights.
    """
    if not isinstance(profile, Profile):
        raise ParameterTypeError(f"profile must be a Profile, got {type(profile).__name__}")
    window = positive("window", window)
    x, z = profile.x, profile.z
    half = np.minimum(0.5 * window, np.minimum(x - x[0], x[-1] - x))
    low = np.clip(x - half, x[0], x[-1])
    high = np.clip(x + half, x[0], x[-1])
    averaged = z.copy()
    wide = half > 0.0
    integral = _cumulative_integral(x, z, high[wide]) - _cumulative_integral(x, z, low[wide])
    averaged[wide] = integral / (high[wide] - low[wide])
    return Profile(x, averaged, name=profile.name)


def _band_integral(low: np.ndarray, high: np.ndarray, gd_n0: float, waviness: float):
    """∫_low^high G_d(n0) (n/n0)^-w dn [m²], elementwise."""
    n0 = ISO8608_REFERENCE_FREQUENCY
    if math.isclose(waviness, 1.0):
        return gd_n0 * n0 * np.log(high / low)
    exponent = 1.0 - waviness
    return gd_n0 * n0**waviness * (high**exponent - low**exponent) / exponent


def _next_fast_length(n: int) -> int:
    """The smallest ``2^a 3^b 5^c >= n``: a length that real FFTs transform fastest (the
    rule of ``scipy.fft.next_fast_len(n, real=True)``, without importing ``scipy.fft``)."""
    best = 1 << max(n - 1, 0).bit_length()  # the next power of two is 5-smooth
    power5 = 1
    while power5 < best:
        power35 = power5
        while power35 < best:
            candidate = power35 * (1 << max(-(-n // power35) - 1, 0).bit_length())  # times 2^a
            best = min(best, candidate)
            power35 *= 3
        power5 *= 5
    return best


def iso8608_profile(
    road_class: str,
    length: float,
    *,
    seed: int | np.random.Generator | None = None,
    spacing: float = 0.01,
    band: tuple[float, float] = (0.01, 10.0),
    gd_n0: float | None = None,
    waviness: float = 2.0,
    tyre_patch: float | None = 0.24,
    start: float = 0.0,
) -> Profile:
    """Random road profile of an ISO 8608 class.

    The profile is a sum of cosines with random phases (Agostinacchio et al. 2014, Eq. 8)
    ``r(x) = Σ_i A_i cos(2π n_i x + φ_i)``, ``φ_i ~ U(0, 2π)``, on the frequency lines
    ``n_i = i Δn`` of an inverse real FFT of period ``P = 1/Δn`` (evaluated by
    ``numpy.fft.irfft``; identical to the direct sum, and O(N log N)). ``P`` is at least the
    generated length and at least ``8 / band[0]``, so the lowest octave holds several lines.
    Each line's amplitude comes from the PSD integrated over its frequency cell
    ``[n_i - Δn/2, n_i + Δn/2] ∩ band``: ``A_i² / 2 = ∫ G_d dn``, so the variance over a period
    equals ``∫_band G_d(n) dn`` exactly (Eq. 8 uses the point value ``2 G_d(n_i) Δn``, which is
    the same to first order in Δn). Then, unless ``tyre_patch`` is None, the moving average of
    :func:`moving_average` is applied; the profile is generated ``tyre_patch/2`` longer at both
    ends first, so every sample gets the full window.

    Parameters
    ----------
    road_class : str
        ISO 8608 class letter, one of ``ISO8608_CLASSES`` (A to H). Sets ``G_d(n0)`` to the
        class's geometric mean unless ``gd_n0`` is given.
    length : float [m]
        The profile covers at least ``[start, start + length]``: it has
        ``ceil(length / spacing) + 1`` samples.
    seed : int, numpy.random.Generator or None
        Seed of ``numpy.random.default_rng`` (same seed, same profile). A Generator is used
        as is (and advanced).
    spacing : float, default 0.01 [m]
        Sample spacing; the Nyquist frequency ``1 / (2 spacing)`` must exceed ``band[1]``.
    band : (float, float), default (0.01, 10.0) [cycle/m]
        Spatial-frequency band of the PSD, ``0 < band[0] < band[1]``. ISO 8608: the lower limit
        need not be below 0.01 cycle/m on roads; tyre enveloping sets about 10 cycle/m.
    gd_n0 : float, optional [m³]
        ``G_d(n0)``, overriding the class's geometric mean.
    waviness : float, default 2.0 [-]
        ISO 8608 exponent ``w`` (> 0).
    tyre_patch : float or None, default 0.24 [m]
        Length of the tyre-patch moving average (paper: 0.24 m); None for the raw profile.
    start : float, default 0.0 [m]
        Road coordinate of the first sample.

    Returns
    -------
    Profile
        Uniform profile named like ``"ISO 8608 class A"``.
    """
    if not isinstance(road_class, str) or road_class not in ISO8608_CLASSES:
        raise ParameterError(
            f"road_class must be one of {', '.join(ISO8608_CLASSES)}; got {road_class!r}"
        )
    length = positive("length", length)
    spacing = positive("spacing", spacing)
    start = real("start", start)
    waviness = positive("waviness", waviness)
    gd_n0 = ISO8608_CLASSES[road_class][1] if gd_n0 is None else positive("gd_n0", gd_n0)
    low, high = frequency_band("band", band)
    nyquist = 0.5 / spacing
    if not high < nyquist:
        raise ParameterError(
            f"spacing {spacing!r} m is too coarse for band {band!r}: the Nyquist frequency "
            f"1/(2·spacing) = {nyquist!r} cycle/m must exceed band[1]; use spacing < "
            f"{0.5 / high!r} m"
        )
    if tyre_patch is not None:
        tyre_patch = positive("tyre_patch", tyre_patch)
    rng = np.random.default_rng(random_seed("seed", seed))

    count = int(math.ceil(length / spacing * (1.0 - 1e-12))) + 1
    pad = 0 if tyre_patch is None else int(math.ceil(0.5 * tyre_patch / spacing))
    generated = count + 2 * pad
    period_samples = max(generated, int(math.ceil(_LINES_PER_LOWEST_FREQUENCY / (low * spacing))))
    period_samples = _next_fast_length(period_samples)
    period_samples += period_samples % 2
    resolution = 1.0 / (period_samples * spacing)  # Δn [cycle/m]

    lines = np.arange(1, period_samples // 2)
    frequency = lines * resolution
    cell_low = np.clip(frequency - 0.5 * resolution, low, high)
    cell_high = np.clip(frequency + 0.5 * resolution, low, high)
    used = cell_high > cell_low
    variance = _band_integral(cell_low[used], cell_high[used], gd_n0, waviness)
    amplitude = np.sqrt(2.0 * variance)  # A_i = sqrt(2 ∫_cell G_d dn) (Eq. 8 with the cell)
    phase = rng.uniform(0.0, 2.0 * np.pi, size=amplitude.size)

    # irfft(X)[j] = (1/N) [X_0 + 2 Re Σ_k X_k e^{2πi kj/N} + ...], so X_k = (N/2) A_k e^{iφ_k}
    # gives Σ_k A_k cos(2π n_k x_j + φ_k) with x_j = j·spacing.
    spectrum = np.zeros(period_samples // 2 + 1, dtype=complex)
    spectrum[lines[used]] = 0.5 * period_samples * amplitude * np.exp(1j * phase)
    heights = np.fft.irfft(spectrum, n=period_samples)[:generated]
    logger.debug(
        "ISO 8608 class %s profile: %d lines, dn = %.3g cycle/m, G_d(n0) = %.3g m^3",
        road_class,
        int(used.sum()),
        resolution,
        gd_n0,
    )

    x = start + spacing * np.arange(-pad, count + pad)
    profile = Profile(x, heights, name=f"ISO 8608 class {road_class}")
    if tyre_patch is None:
        return profile
    smoothed = moving_average(profile, tyre_patch)
    return Profile(x[pad : pad + count], smoothed.z[pad : pad + count], name=profile.name)


# ---------------------------------------------------------------------- deterministic road inputs
#: Default sample spacing [m] of the deterministic road inputs (as iso8608_profile's default).
DEFAULT_SPACING = 0.01

#: Shapes accepted by :func:`bump_profile`.
BUMP_SHAPES = ("half-sine", "cosine")


def _grid(length: float, spacing: float) -> np.ndarray:
    """Uniform road coordinates 0 .. length [m] with about ``spacing`` between samples."""
    length = positive("length", length)
    spacing = positive("spacing", spacing)
    n = max(int(math.ceil(length / spacing - 1e-9)), 1)
    return np.linspace(0.0, length, n + 1)


def _inside(name: str, value: float, length: float) -> float:
    value = real(name, value)
    if not 0.0 <= value <= length:
        raise ParameterError(f"{name} = {value!r} m lies outside the profile [0, {length!r}] m")
    return value


def step_profile(length: float, position: float, height: float, *,
                 spacing: float = DEFAULT_SPACING) -> Profile:
    """A step of ``height`` [m] at road coordinate ``position`` [m] (VBI-2D's profile type 3).

    ``z = 0`` before the step, ``height`` after it. Sampled every ``spacing`` [m] and read by
    linear interpolation, the step rises over the one sample interval that contains
    ``position``; the tyre patch (:func:`moving_average`, 0.24 m) turns it into a ramp of the
    patch length, which is how a tyre envelops a step.

    Parameters
    ----------
    length : float [m]
        Profile covers ``[0, length]``.
    position : float [m]
        Within the profile.
    height : float [m]
        Positive up (a kerb), negative down (a pothole edge).
    spacing : float [m]
        Sample spacing (> 0).
    """
    x = _grid(length, spacing)
    position = _inside("position", position, x[-1])
    return Profile(x, np.where(x >= position, real("height", height), 0.0),
                   name=f"step {height:g} m at {position:g} m")


def ramp_profile(length: float, start: float, end: float, height: float, *,
                 spacing: float = DEFAULT_SPACING) -> Profile:
    """A ramp from 0 at ``start`` to ``height`` at ``end`` [m], level either side (VBI-2D 4).

    Parameters
    ----------
    length : float [m]
    start, end : float [m]
        ``0 <= start < end <= length``.
    height : float [m]
        Height reached at ``end`` and kept after it.
    spacing : float [m]
    """
    x = _grid(length, spacing)
    start, end = _inside("start", start, x[-1]), _inside("end", end, x[-1])
    if not start < end:
        raise ParameterError(f"ramp start = {start!r} m must be before end = {end!r} m")
    fraction = np.clip((x - start) / (end - start), 0.0, 1.0)
    return Profile(x, real("height", height) * fraction,
                   name=f"ramp {height:g} m over {start:g}-{end:g} m")


def bump_profile(length: float, position: float, bump_length: float, height: float, *,
                 shape: str = "cosine", spacing: float = DEFAULT_SPACING) -> Profile:
    """One bump of ``height`` [m] and ``bump_length`` [m] starting at ``position`` [m].

    ``shape="half-sine"``: ``z = h sin(π s / ℓ)``; ``shape="cosine"`` (a haversine, with zero
    slope at both ends): ``z = h (1 − cos(2π s / ℓ)) / 2``, for ``0 <= s = x − position <= ℓ``,
    0 elsewhere. A negative height is a dip.

    Parameters
    ----------
    length : float [m]
    position : float [m]
        Start of the bump; the whole bump must lie within ``[0, length]``.
    bump_length : float [m]
        ``ℓ`` (> 0).
    height : float [m]
    shape : {"cosine", "half-sine"}
    spacing : float [m]
    """
    if shape not in BUMP_SHAPES:
        raise ParameterError(f"shape must be one of {', '.join(BUMP_SHAPES)}, got {shape!r}")
    x = _grid(length, spacing)
    bump_length = positive("bump_length", bump_length)
    position = _inside("position", position, x[-1])
    _inside("position + bump_length", position + bump_length, x[-1])
    s = np.clip((x - position) / bump_length, 0.0, 1.0)  # 0 .. 1 over the bump
    if shape == "half-sine":
        z = np.sin(np.pi * s)
    else:
        z = 0.5 * (1.0 - np.cos(2.0 * np.pi * s))
    return Profile(x, real("height", height) * z,
                   name=f"{shape} bump {height:g} m x {bump_length:g} m at {position:g} m")


def sine_profile(length: float, wavelength: float, amplitude: float, *, phase: float = 0.0,
                 spacing: float = DEFAULT_SPACING) -> Profile:
    """A sinusoidal road ``z = A sin(2π x / λ + φ)`` (VBI-2D's profile type 5).

    Parameters
    ----------
    length : float [m]
    wavelength : float [m]
        ``λ`` (> 0); at least four samples per wavelength.
    amplitude : float [m]
        ``A``.
    phase : float [rad]
        ``φ``, the phase at x = 0.
    spacing : float [m]
    """
    wavelength = positive("wavelength", wavelength)
    if wavelength < 4.0 * spacing:
        raise ParameterError(
            f"wavelength = {wavelength!r} m needs at least 4 samples per wavelength; use a "
            f"spacing below {wavelength / 4.0:g} m (got {spacing!r} m)")
    x = _grid(length, spacing)
    z = real("amplitude", amplitude) * np.sin(2.0 * np.pi * x / wavelength + real("phase", phase))
    return Profile(x, z, name=f"sine {amplitude:g} m, wavelength {wavelength:g} m")
