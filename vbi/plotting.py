"""Plots of vbi results. Matplotlib is imported inside each function, only when it is used.

Every function takes an optional matplotlib ``ax`` (a new figure is made if None) and returns
the axes it drew on.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np

from vbi._checks import finite_array
from vbi.errors import ParameterError, ParameterTypeError
from vbi.profiles import ISO8608_CLASSES, ISO8608_REFERENCE_FREQUENCY, Profile

#: Decades of PSD shown below the highest value of a PSD plot.
PSD_DECADES = 9

__all__ = [
    "plot_acceleration",
    "plot_continuous_iri",
    "plot_force",
    "plot_iri_segments",
    "plot_lcurve",
    "plot_profiles",
    "plot_psd",
]


def _axes(ax):
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, ax = plt.subplots()
    return ax


#: Superscript forms of the characters of an exponent (DejaVu Sans, matplotlib's default
#: font, has them all).
_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
#: The label strings of matplotlib's log formatter: ``$\mathdefault{...}$`` around ``%g``,
#: ``b^{e}`` or ``c\times b^{e}``.
_MATHTEXT_LABEL = re.compile(
    r"^\$\\mathdefault\{(?P<sign>-?)(?:(?P<coeff>[0-9.]+)\\times)?(?P<base>[0-9.]+)"
    r"(?:\^\{(?P<exponent>-?[0-9]+)\})?\}\$$")


def _log_tick_formatter():
    """A log-axis tick formatter with matplotlib's choice of labels, as plain Unicode text.

    :class:`matplotlib.ticker.LogFormatterSciNotation` (the default of a log axis) writes its
    labels as mathtext (``10^{-3}`` in ``$...$``), whose parser costs about 0.3 s to build
    in each process and a few ms per label (``benchmarks/bench_run.py``). The labels here are
    the same ticks and the same text, ``10⁻³`` and ``2×10⁻³``, as ordinary strings; a label of
    another form is returned as mathtext, unchanged.
    """
    from matplotlib.ticker import LogFormatterSciNotation

    class UnicodeLogFormatter(LogFormatterSciNotation):
        def __call__(self, x, pos=None):
            label = super().__call__(x, pos)
            match = _MATHTEXT_LABEL.match(label)
            if match is None:
                return label
            sign, coeff, base, exponent = match.group("sign", "coeff", "base", "exponent")
            sign = "−" if sign else ""
            if exponent is None:
                return sign + base
            power = base + exponent.translate(_SUPERSCRIPT)
            return f"{sign}{coeff}×{power}" if coeff else sign + power

    return UnicodeLogFormatter


def _unicode_log_ticks(ax) -> None:
    """Label the log axes of ``ax`` by :func:`_log_tick_formatter`, major and minor ticks, with
    the settings of the formatters they replace."""
    from matplotlib.ticker import LogFormatterSciNotation

    unicode_formatter = _log_tick_formatter()
    for axis in (ax.xaxis, ax.yaxis):
        for get, set_ in ((axis.get_major_formatter, axis.set_major_formatter),
                          (axis.get_minor_formatter, axis.set_minor_formatter)):
            old = get()
            if type(old) is LogFormatterSciNotation:
                set_(unicode_formatter(base=old._base, labelOnlyBase=old.labelOnlyBase,
                                       minor_thresholds=old.minor_thresholds,
                                       linthresh=old._linthresh))


def _labelled(profiles: Sequence[Profile], labels: Sequence[str] | None):
    if isinstance(profiles, Profile):
        profiles = [profiles]
    profiles = list(profiles)
    if not profiles:
        raise ParameterError("profiles must hold at least one Profile, got none")
    for i, profile in enumerate(profiles):
        if not isinstance(profile, Profile):
            raise ParameterTypeError(
                f"profiles[{i}] must be a Profile, got {type(profile).__name__}"
            )
    if labels is None:
        labels = [
            p.name if p.name is not None else f"profile {i + 1}" for i, p in enumerate(profiles)
        ]
    labels = list(labels)
    if len(labels) != len(profiles):
        raise ParameterError(
            f"labels must hold one label per profile ({len(profiles)}), got {len(labels)}"
        )
    return profiles, labels


def plot_profiles(profiles: Sequence[Profile], labels: Sequence[str] | None = None, ax=None):
    """Plot profile heights [mm] against distance [m] (paper Figs 7–11(a)).

    Parameters
    ----------
    profiles : sequence of Profile (or one Profile)
    labels : sequence of str, optional
        One per profile; default the profiles' names.
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib Axes
    """
    profiles, labels = _labelled(profiles, labels)
    ax = _axes(ax)
    for profile, label in zip(profiles, labels, strict=True):
        ax.plot(profile.x, 1e3 * profile.z, label=label, linewidth=1.0)
    ax.set_xlabel("distance [m]")
    ax.set_ylabel("height [mm]")
    ax.legend()
    return ax


def plot_psd(
    profiles: Sequence[Profile],
    labels: Sequence[str] | None = None,
    ax=None,
    iso_limits: bool = True,
    method: str = "welch",
):
    """Log-log displacement PSD [m³] against spatial frequency [cycle/m] (paper Figs 7–11(b)).

    Parameters
    ----------
    profiles : sequence of Profile (or one Profile)
    labels : sequence of str, optional
        One per profile; default the profiles' names.
    ax : matplotlib Axes, optional
    iso_limits : bool, default True
        Draw the ISO 8608 class limits ``G(n) = limit · (n/n0)^-2`` (thin grey lines) and the
        class letters between them.
    method : {"welch", "octave"}
        Passed to :func:`vbi.metrics.psd` with its defaults.

    Returns
    -------
    matplotlib Axes
    """
    from vbi.metrics.psd import psd

    profiles, labels = _labelled(profiles, labels)
    ax = _axes(ax)
    spectra = [psd(profile, method=method) for profile in profiles]
    ax.set_xscale("log")  # once: each ax.loglog call would set both scales again
    ax.set_yscale("log")
    _unicode_log_ticks(ax)
    for spectrum, label in zip(spectra, labels, strict=True):
        ax.plot(spectrum.n, spectrum.G_d, label=label, linewidth=1.0)
    if iso_limits:
        low = min(float(s.n.min()) for s in spectra)
        high = max(float(s.n.max()) for s in spectra)
        n = np.geomspace(low, high, 2)
        shape = (n / ISO8608_REFERENCE_FREQUENCY) ** -2.0
        limits = sorted(
            {bound for lower, _, upper in ISO8608_CLASSES.values() for bound in (lower, upper)}
        )
        for limit in limits:
            ax.plot(n, limit * shape, color="0.6", linewidth=0.6, zorder=0)
        # Letters on the class means, near the left end of the frequency range.
        n_text = low * (high / low) ** 0.05
        for letter, (_, mean, _) in ISO8608_CLASSES.items():
            ax.text(
                n_text,
                mean * (n_text / ISO8608_REFERENCE_FREQUENCY) ** -2.0,
                letter,
                color="0.4",
                fontsize=8,
                ha="center",
                va="center",
            )
    # The moving-average notches of a profile's PSD reach 1e-25 m³ and below: show the
    # PSD_DECADES decades under the highest value, where the spectra can be compared.
    peak = max(float(np.max(s.G_d)) for s in spectra)
    if peak > 0.0:
        ax.set_ylim(bottom=max(ax.get_ylim()[0], peak * 10.0**-PSD_DECADES))
    ax.set_xlabel("spatial frequency [cycle/m]")
    ax.set_ylabel("displacement PSD [m³]")
    ax.legend()
    return ax


def _series(name: str, value, n_samples: int | None = None) -> np.ndarray:
    array = finite_array(name, value, ndim=1)
    if n_samples is not None and array.size != n_samples:
        raise ParameterError(f"{name} must have {n_samples} samples (as time), got {array.size}")
    return array


def plot_acceleration(time, measured, clean=None, *, sensor: str = "", ax=None):
    """Plot one accelerometer signal [m/s²] against time [s], measured over noise-free.

    Parameters
    ----------
    time : array_like, shape (n_samples,) [s]
    measured : array_like, shape (n_samples,) [m/s²]
        The (noisy) record.
    clean : array_like, shape (n_samples,), optional [m/s²]
        The noise-free signal, drawn on top.
    sensor : str
        Sensor name for the label.
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib Axes
    """
    time = _series("time", time)
    measured = _series("measured", measured, time.size)
    ax = _axes(ax)
    ax.plot(time, measured, color="0.6", linewidth=0.6, label=f"{sensor} measured".strip())
    if clean is not None:
        clean = _series("clean", clean, time.size)
        ax.plot(time, clean, color="C0", linewidth=0.9, label=f"{sensor} noise-free".strip())
    ax.set_xlabel("time [s]")
    ax.set_ylabel("acceleration [m/s²]")
    ax.legend(loc="upper right")
    return ax


def plot_force(time, identified, true=None, std=None, *, axle: int | None = None, ax=None):
    """Plot a dynamic axle force [kN] against time [s]: identified, true, ±2σ band.

    Parameters
    ----------
    time : array_like, shape (n_samples,) [s]
    identified : array_like, shape (n_samples,) [N]
    true : array_like, shape (n_samples,), optional [N]
    std : array_like, shape (n_samples,), optional [N]
        Posterior standard deviation of the identified force; drawn as a ±2σ band.
    axle : int, optional
        Axle number (from 1 at the front) for the labels.
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib Axes
    """
    time = _series("time", time)
    identified = 1e-3 * _series("identified", identified, time.size)
    ax = _axes(ax)
    name = f"axle {axle}" if axle is not None else "force"
    if std is not None:
        band = 2e-3 * _series("std", std, time.size)
        ax.fill_between(time, identified - band, identified + band, color="C1", alpha=0.25,
                        linewidth=0.0, label="±2σ")
    if true is not None:
        ax.plot(time, 1e-3 * _series("true", true, time.size), color="C0", linewidth=0.9,
                label=f"{name} true")
    ax.plot(time, identified, color="C1", linewidth=0.9, label=f"{name} identified")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("dynamic tyre force [kN]")
    ax.legend(loc="upper right")
    return ax


def plot_lcurve(residual_norm, solution_norm, *, corner: int | None = None,
                chosen: int | None = None, ax=None):
    """Plot the L-curve: solution norm against residual norm, log-log (paper Eqs. 12–13).

    Parameters
    ----------
    residual_norm : array_like, shape (n_lam,) [m/s²]
        ``E_norm`` for each λ of the grid.
    solution_norm : array_like, shape (n_lam,) [N]
        ``F_norm`` for each λ of the grid.
    corner : int, optional
        Index of the point of maximum curvature, marked with a circle.
    chosen : int, optional
        Index of the λ that was used, marked with a cross (if it differs from the corner).
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib Axes
    """
    residual = _series("residual_norm", residual_norm)
    solution = _series("solution_norm", solution_norm, residual.size)
    ax = _axes(ax)
    ax.loglog(residual, solution, ".-", color="C0", linewidth=0.8, markersize=3)
    for index, marker, label in ((corner, "o", "corner"), (chosen, "x", "λ used")):
        if index is None:
            continue
        if not 0 <= index < residual.size:
            raise ParameterError(
                f"{label} index must be in [0, {residual.size}), got {index!r}"
            )
        ax.loglog(residual[index], solution[index], marker, color="C3", markersize=8,
                  fillstyle="none", label=label)
    _unicode_log_ticks(ax)
    ax.set_xlabel("residual norm E [m/s²]")
    ax.set_ylabel("increment norm F [N]")
    if corner is not None or chosen is not None:
        ax.legend()
    return ax


def plot_iri_segments(segments, *, label: str | None = None, ax=None):
    """Plot IRI per segment [m/km] against distance [m] as a step line.

    Parameters
    ----------
    segments : vbi.metrics.IRISegments
    label : str, optional
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib Axes
    """
    from vbi.metrics.iri import IRISegments

    if not isinstance(segments, IRISegments):
        raise ParameterTypeError(
            f"segments must be vbi.metrics.IRISegments, got {type(segments).__name__}"
        )
    ax = _axes(ax)
    edges = np.append(segments.starts, segments.ends[-1])
    ax.stairs(segments.values, edges, label=label, linewidth=1.2)
    ax.set_xlabel("distance [m]")
    ax.set_ylabel(f"IRI per {segments.segment_length:g} m [m/km]")
    ax.set_ylim(bottom=0.0)
    if label is not None:
        ax.legend()
    return ax


def plot_continuous_iri(continuous, *, labels: Sequence[str] | None = None,
                        threshold: float | None = None, stretches=(),
                        iri_units: str = "m/km", ax=None):
    """Continuous IRI against the window centres [m], with a threshold and rough stretches.

    Parameters
    ----------
    continuous : vbi.metrics.ride.ContinuousIRI, or a sequence of them (one per track)
    labels : sequence of str, optional
        One per curve.
    threshold : float, optional [m/km]
        Drawn as a horizontal line (localized roughness).
    stretches : sequence of vbi.metrics.ride.RoughStretch
        Shaded along the distance axis.
    iri_units : {"m/km", "in/mi"}
        Unit of the vertical axis (values converted from m/km).
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib Axes
    """
    from vbi.metrics.ride import ContinuousIRI
    from vbi.units import roughness_factor

    curves = [continuous] if isinstance(continuous, ContinuousIRI) else list(continuous)
    for i, curve in enumerate(curves):
        if not isinstance(curve, ContinuousIRI):
            raise ParameterTypeError(
                f"continuous[{i}] must be a ContinuousIRI, got {type(curve).__name__}"
            )
    if labels is not None and len(labels) != len(curves):
        raise ParameterError(
            f"labels must hold one label per curve ({len(curves)}), got {len(labels)}"
        )
    factor = roughness_factor(iri_units)
    ax = _axes(ax)
    for i, curve in enumerate(curves):
        ax.plot(curve.centres, factor * curve.values, linewidth=1.0,
                label=None if labels is None else labels[i])
    for j, stretch in enumerate(stretches):
        ax.axvspan(stretch.start, stretch.end, color="tab:red", alpha=0.15, linewidth=0,
                   label="localized roughness" if j == 0 else None)
    if threshold is not None:
        ax.axhline(factor * threshold, color="tab:red", linewidth=0.8, linestyle="--",
                   label=f"threshold {factor * threshold:.3g} {iri_units}")
    ax.set_xlabel("distance [m]")
    ax.set_ylabel(f"IRI over {curves[0].base_length:g} m [{iri_units}]")
    ax.set_ylim(bottom=0.0)
    if labels is not None or threshold is not None or len(stretches):
        ax.legend(fontsize=8)
    return ax
