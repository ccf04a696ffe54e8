"""The HTML report of ``vbi profile --report``: one self-contained file for a browser.

Tables of the ride statistics, fixed intervals, localized roughness and (if asked) the
comparison with a reference, and plots of the profiles, the continuous IRI with its threshold
and rough stretches, and the PSD with the ISO 8608 class limits. Every plot is a PNG embedded
as ``data:image/png;base64,...``, and the style sheet is inline, so the file opens from disk
with no server, no network and no other file.
"""

from __future__ import annotations

import argparse
import base64
import datetime
import html
import io
from collections.abc import Sequence
from typing import Any

import numpy as np

import vbi
from vbi.cli.figures import pyplot

_STYLE = """
body { font-family: sans-serif; margin: 2em auto; max-width: 60em; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 0.5em 0; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.6em; text-align: right; }
th { background: #eee; } td:first-child, th:first-child { text-align: left; }
img { max-width: 100%; } p.note { font-size: 0.9em; color: #555; }
"""


def _png(plt, figure) -> str:
    """The figure as an ``<img>`` with its PNG embedded in base64; the figure is closed."""
    buffer = io.BytesIO()
    try:
        figure.tight_layout()
        figure.savefig(buffer, format="png", dpi=100)
    finally:
        plt.close(figure)
    data = base64.b64encode(buffer.getvalue()).decode("ascii")
    return f'<img alt="plot" src="data:image/png;base64,{data}">'


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    head = "".join(f"<th>{html.escape(cell)}</th>" for cell in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(cell)}</td>" for cell in row) + "</tr>"
                   for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _number(value: float | None, digits: int = 2) -> str:
    return "n/a" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"


def render_report(result: dict[str, Any], args: argparse.Namespace) -> str:
    """The report as HTML text, from :func:`vbi.cli.profile.analyse`'s ``result``."""
    from vbi.plotting import plot_continuous_iri, plot_profiles, plot_psd

    plt = pyplot()
    factor, unit = result["factor"], args.iri_units
    tracks, entries = result["tracks"], result["entries"]
    names = [t.name or f"track {i + 1}" for i, t in enumerate(tracks)]
    parts = [f"<h1>Road profile report: {html.escape(str(args.file))}</h1>",
             f'<p class="note">vbi {html.escape(vbi.__version__)}, '
             f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC. Distances "
             f"in m, heights in mm, IRI in {html.escape(unit)} (1 m/km = 63.36 in/mi).</p>"]

    # Input
    parts.append("<h2>Input</h2>")
    parts.append(_table(["track", "samples", "spacing [m]", "from [m]", "to [m]"], [
        [name, str(len(t)), "n/a" if t.spacing is None else f"{t.spacing:g}",
         f"{t.start:.2f}", f"{t.end:.2f}"] for name, t in zip(names, tracks, strict=True)]))
    filters = "; ".join(result["filters"]) or "none"
    parts.append(f"<p>Filters applied before the analysis: {html.escape(filters)}.</p>")

    # Ride statistics
    parts.append("<h2>Ride statistics</h2>")
    rows = [[name, _number(None if e["iri"] is None else factor * e["iri"]),
             e["iso_class"] or "n/a",
             "n/a" if e["gd_n0"] is None else f"{1e6 * e['gd_n0']:.3g}"]
            for name, e in zip(names, entries, strict=True)]
    ride = result["ride"]
    if ride is not None:
        rows.append(["MRI (mean of the track IRIs)", _number(factor * ride.mri), "", ""])
        rows.append(["HRI (IRI of the average track)", _number(factor * ride.hri), "", ""])
    parts.append(_table(["", f"IRI [{unit}]", "ISO 8608 class", "G_d(n0) [1e-6 m³]"], rows))
    parts.append('<p class="note">IRI: ASTM E1926 golden car at 80 km/h, 250 mm slope '
                 "base, initialised from the first 11 m. Ride Number (ASTM E1489) is not "
                 "reported: its filter was not verified against the published standard.</p>")
    figure, ax = plt.subplots(figsize=(8, 3.2))
    plot_profiles(tracks, names, ax=ax)
    ax.set_title("profiles", fontsize=9)
    parts.append(_png(plt, figure))

    # Fixed intervals
    segments = [e["segments"] for e in entries]
    reference = next((s for s in segments if s is not None), None)
    parts.append(f"<h2>IRI per {args.segment_length:g} m interval</h2>")
    if reference is None:
        parts.append(f"<p>n/a: {html.escape(entries[0]['segments_note'] or '')}</p>")
    else:
        header = ["from [m]", "to [m]", *(f"{name} [{unit}]" for name in names)]
        columns = [[factor * v for v in s.values] if s is not None else [None] * len(reference)
                   for s in segments]
        hri_intervals = result["hri_intervals"]
        if hri_intervals is not None and all(s is not None for s in segments):
            header += [f"MRI [{unit}]", f"HRI [{unit}]"]
            columns.append(list(np.mean(columns, axis=0)))
            columns.append([factor * v for v in hri_intervals.values])
        rows = [[f"{a:.2f}", f"{b:.2f}", *(_number(c[k]) for c in columns)]
                for k, (a, b) in enumerate(zip(reference.starts, reference.ends, strict=True))]
        parts.append(_table(header, rows))
        where = "chainage" if args.chainage is not None else "distance"
        parts.append(f'<p class="note">Intervals from {args.offset:g} m after the '
                     f"profile's start, positions in {where}.</p>")

    # Continuous IRI and localized roughness
    threshold = None if args.threshold is None else args.threshold / factor
    localized = result["localized"]
    for k, (base, entry) in enumerate(result["continuous"].items()):
        parts.append(f"<h2>Continuous IRI over {base:g} m</h2>")
        curves = [(c, name) for c, name in zip(entry["curves"], names, strict=True)
                  if c is not None]
        if not curves:
            parts.append(f"<p>n/a: {html.escape(entry['notes'][0] or '')}</p>")
            continue
        stretches = []
        if k == 0 and localized is not None:
            stretches = [s for found in localized if found is not None for s in found.stretches]
        figure, ax = plt.subplots(figsize=(8, 3.2))
        plot_continuous_iri([c for c, _ in curves], labels=[n for _, n in curves],
                            threshold=threshold if k == 0 else None, stretches=stretches,
                            iri_units=unit, ax=ax)
        parts.append(_png(plt, figure))
    parts.append("<h2>Localized roughness</h2>")
    if localized is None:
        parts.append("<p>No threshold given (option --threshold).</p>")
    else:
        rows = [[name, f"{s.start:.2f}", f"{s.end:.2f}", f"{s.length:.2f}",
                 _number(factor * s.peak), f"{s.peak_position:.2f}"]
                for name, found in zip(names, localized, strict=True) if found is not None
                for s in found.stretches]
        parts.append(f"<p>Stretches whose continuous IRI over {result['bases'][0]:g} m "
                     f"exceeds {args.threshold:g} {html.escape(unit)}: {len(rows)}.</p>")
        if rows:
            parts.append(_table(["track", "from [m]", "to [m]", "length [m]",
                                 f"peak [{unit}]", "peak at [m]"], rows))

    # PSD
    parts.append("<h2>Displacement PSD and ISO 8608 classes</h2>")
    with_psd = [(t, name) for t, name, (s, _) in zip(tracks, names, result["spectra"],
                                                     strict=True) if s is not None]
    if with_psd:
        figure, ax = plt.subplots(figsize=(8, 4.5))
        plot_psd([t for t, _ in with_psd], [n for _, n in with_psd], ax=ax)
        parts.append(_png(plt, figure))
    else:
        parts.append(f"<p>n/a: {html.escape(result['spectra'][0][1] or '')}</p>")

    # Comparison
    if result["comparison"] is not None:
        parts.append("<h2>Comparison with the reference</h2>")
        band = result["comparison"][0].band
        parts.append(_table(["track", "RMSE [mm]", f"RMSE {band[0]:g}-{band[1]:g} m [mm]"], [
            [name, f"{1e3 * c.rmse:.3g}", f"{1e3 * c.band_rmse:.3g}"]
            for name, c in zip(names, result["comparison"], strict=True)]))
        parts.append(f'<p class="note">Reference: {html.escape(str(args.compare))}; the band '
                     "RMSE is that of the difference after a zero-phase Butterworth "
                     "band-pass.</p>")

    body = "\n".join(parts)
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>vbi profile report: {html.escape(args.file.name)}</title>\n"
            f"<style>{_STYLE}</style>\n</head>\n<body>\n{body}\n</body>\n</html>\n")
