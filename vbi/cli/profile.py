"""``vbi profile FILE``: ride statistics, PSD and ISO 8608 class of road profile tracks.

One or several wheel tracks (CSV columns, ERD channels) are read in their declared units,
optionally filtered (250 mm moving average, Butterworth high/low-pass in wavelength), and
scored: IRI per track, MRI and HRI for two tracks or more, fixed intervals with a start offset
and chainage, continuous IRI over one or more base lengths, localized roughness above a
threshold, PSD and ISO class, and optionally the band-limited error against a reference
profile. ``--report`` adds a self-contained HTML report.
"""

from __future__ import annotations

import argparse
import csv
import io as text_io
import os
from pathlib import Path
from typing import Any

import numpy as np

import vbi
from vbi import io, records
from vbi.cli.common import metric
from vbi.cli.figures import pyplot, save
from vbi.cli.options import (
    SEGMENT_LENGTH,
    add_outputs,
    add_verbosity,
    non_negative,
    positive,
    positive_integer,
    real,
    text_option,
)
from vbi.cli.progress import Stages
from vbi.cli.report import fmt, table
from vbi.errors import ParameterError
from vbi.units import LENGTH_UNITS, ROUGHNESS_UNITS, roughness_factor

#: ProVAL's continuous-IRI base lengths: 25 ft and 528 ft [m] (ProVAL; FHWA).
BASE_LENGTHS = (7.62, 160.9)
#: Default waveband of ``--compare``: shortest and longest wavelength [m].
COMPARE_BAND = (0.5, 50.0)


def add_parser(commands: argparse._SubParsersAction) -> None:
    """Add the ``profile`` subcommand to ``commands``."""
    profile = commands.add_parser(
        "profile", help="ride statistics, PSD and ISO 8608 class of road profile tracks",
        description="Analyse road profile tracks as a profile analyst does: IRI per track "
                    "(ASTM E1926), MRI and HRI of two tracks, IRI per fixed interval with a "
                    "start offset and chainage, continuous IRI, localized roughness, "
                    "displacement PSD with the ISO 8608 class limits; optional filters and an "
                    "HTML report.")
    add_verbosity(profile)
    profile.add_argument("file", type=Path, metavar="FILE",
                         help="profile file: .csv (or .txt) with a distance column and one "
                              "column per track (units in the header as 'left [mm]' or by "
                              "--units), .erd (UMTRI ERD text file), or .npz with arrays x "
                              "and z [m]")
    read = profile.add_argument_group("reading")
    read.add_argument("--x-column", type=text_option, default="x", metavar="NAME",
                      help="name of the distance column (default: x)")
    read.add_argument("--z-column", type=text_option, action="append", default=None,
                      metavar="NAME",
                      help="a track column (ERD: channel name); repeat for several tracks "
                           "(default: every column except the distance; NPZ: z)")
    read.add_argument("--units", choices=tuple(LENGTH_UNITS), default=None,
                      help="unit of the heights where the file does not declare it "
                           "(default: m)")
    read.add_argument("--x-units", choices=tuple(LENGTH_UNITS), default=None,
                      help="unit of the distances where the file does not declare it "
                           "(default: m)")
    read.add_argument("--delimiter", type=text_option, default=",", metavar="CHAR",
                      help="CSV field separator (default: ',')")
    filters = profile.add_argument_group("filters (applied to every track, in this order)")
    filters.add_argument("--moving-average", type=positive, default=None, metavar="W",
                         help="centred moving average over W [m] (the IRI's is 0.25)")
    filters.add_argument("--highpass", type=positive, default=None, metavar="L",
                         help="zero-phase Butterworth high-pass: remove wavelengths longer "
                              "than L [m]")
    filters.add_argument("--lowpass", type=positive, default=None, metavar="L",
                         help="zero-phase Butterworth low-pass: remove wavelengths shorter "
                              "than L [m]")
    filters.add_argument("--filter-order", type=positive_integer, default=2, metavar="N",
                         help="order of each Butterworth pass (default: 2)")
    ride = profile.add_argument_group("roughness")
    ride.add_argument("--iri-units", choices=tuple(ROUGHNESS_UNITS), default="m/km",
                      help="unit of the IRI in tables, CSV files and the report "
                           "(default: m/km; summary.json is always in m/km)")
    ride.add_argument("--segment-length", type=positive, default=SEGMENT_LENGTH, metavar="L",
                      help=f"length of the fixed IRI intervals [m] (default: {SEGMENT_LENGTH:g})")
    ride.add_argument("--offset", type=non_negative, default=0.0, metavar="D",
                      help="distance from the profile's start to the first interval [m] "
                           "(default: 0)")
    ride.add_argument("--chainage", type=real, default=None, metavar="C",
                      help="chainage of the profile's first sample [m] for the interval "
                           "table (default: the file's distances)")
    ride.add_argument("--base-length", type=positive, action="append", default=None,
                      metavar="L",
                      help="base length of a continuous IRI [m]; repeat for several "
                           "(default: 7.62 and 160.9, ProVAL's 25 ft and 528 ft)")
    ride.add_argument("--threshold", type=positive, default=None, metavar="T",
                      help="localized roughness: list the stretches whose continuous IRI "
                           "over the first base length exceeds T [in --iri-units]")
    compare = profile.add_argument_group("comparison")
    compare.add_argument("--compare", type=Path, default=None, metavar="REFERENCE",
                         help="a reference profile file (same tracks, same reading options): "
                              "report the RMSE of each track against it, raw and band-limited")
    compare.add_argument("--compare-band", type=positive, nargs=2, default=COMPARE_BAND,
                         metavar=("SHORT", "LONG"),
                         help="waveband of the comparison: shortest and longest wavelength "
                              "[m] (default: 0.5 50)")
    profile.add_argument("--raw", action="store_true",
                         help="plot the profiles as they are in the file, not relative to their "
                              "chord between their ends")
    profile.add_argument("--report", action="store_true",
                         help="also write report.html: tables and plots in one self-contained "
                              "file for a browser (no server needed)")
    add_outputs(profile, "vbi-profile")
    profile.set_defaults(handler=command_profile)


def _filtered(tracks: list[vbi.Profile], args: argparse.Namespace) -> tuple[list, list[str]]:
    """The tracks after the filters of the options, and a description of each filter."""
    from vbi.filters import butterworth_filter

    notes = []
    if args.moving_average is not None:
        tracks = [vbi.moving_average(t, args.moving_average) for t in tracks]
        notes.append(f"moving average over {args.moving_average:g} m")
    if args.highpass is not None:
        tracks = [butterworth_filter(t, "highpass", args.highpass, order=args.filter_order)
                  for t in tracks]
        notes.append(f"Butterworth high-pass at {args.highpass:g} m (order "
                     f"{args.filter_order}, zero phase)")
    if args.lowpass is not None:
        tracks = [butterworth_filter(t, "lowpass", args.lowpass, order=args.filter_order)
                  for t in tracks]
        notes.append(f"Butterworth low-pass at {args.lowpass:g} m (order "
                     f"{args.filter_order}, zero phase)")
    return tracks, notes


def _csv_text(header: list[str], rows: list[list[Any]], comments: list[str]) -> str:
    buffer = text_io.StringIO()
    for line in comments:
        buffer.write(f"# {line}\n")
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([f"{value:.12g}" if isinstance(value, float) else value
                         for value in row])
    return buffer.getvalue()


def _base_name(base_length: float) -> str:
    return f"continuous_iri_{base_length:g}m.csv"


def analyse(args: argparse.Namespace, stages: Stages) -> dict[str, Any]:
    """Read, filter and score the tracks of ``args.file``; every result the outputs need."""
    from vbi.metrics.ride import (
        check_tracks,
        continuous_iri,
        interval_iri,
        localized_roughness,
        ride_statistics,
    )
    from vbi.profile_files import read_tracks

    delimiter = "\t" if args.delimiter == "\\t" else args.delimiter
    reading = {"x_column": args.x_column, "tracks": args.z_column, "units": args.units,
               "x_units": args.x_units, "delimiter": delimiter}
    with stages.stage("read", str(args.file)):
        raw = check_tracks(read_tracks(args.file, **reading))
        for track in raw:  # heights or spacings that look like millimetres are refused
            records.check_profile_units(track.x, track.z, repr(str(args.file)))
        reference = None
        if args.compare is not None:
            reference = check_tracks(read_tracks(args.compare, **reading))
            if len(reference) != len(raw):
                raise ParameterError(
                    f"--compare {str(args.compare)!r} has {len(reference)} track(s), "
                    f"{str(args.file)!r} has {len(raw)}"
                )
    factor = roughness_factor(args.iri_units)
    bases = tuple(args.base_length) if args.base_length else BASE_LENGTHS
    with stages.stage("metrics"):
        tracks, filter_notes = _filtered(raw, args)
        entries = []
        for track in tracks:
            overall, why_iri = metric(vbi.iri, track)
            intervals, why_intervals = metric(interval_iri, track, args.segment_length,
                                              offset=args.offset, chainage=args.chainage)
            fit, why_class = metric(vbi.iso_class, track)
            entries.append({
                "name": track.name, "range": [track.start, track.end], "iri": overall,
                "iri_note": why_iri, "segments": intervals, "segments_note": why_intervals,
                "iso_class": None if fit is None else fit.letter,
                "gd_n0": None if fit is None else fit.gd_n0, "iso_class_note": why_class,
            })
        ride, why_ride = (None, "one track only") if len(tracks) < 2 else metric(
            ride_statistics, tracks)
        average = None
        if len(tracks) >= 2:
            average = vbi.Profile(tracks[0].x, np.mean([t.z for t in tracks], axis=0),
                                  name="HRI (average)")
        hri_intervals = None if average is None else metric(
            interval_iri, average, args.segment_length, offset=args.offset,
            chainage=args.chainage)[0]
        continuous = {}
        for base in bases:
            curves = [metric(continuous_iri, t, base) for t in tracks]
            continuous[base] = {"curves": [c for c, _ in curves],
                                "notes": [why for _, why in curves]}
        localized = None
        if args.threshold is not None:
            threshold = args.threshold / factor  # [m/km]
            localized = [metric(localized_roughness, t, bases[0], threshold)[0]
                         for t in tracks]
        spectra = [metric(vbi.psd, t) for t in tracks]
        comparison = None
        if reference is not None:
            from vbi.filters import compare_profiles

            band = tuple(args.compare_band)
            comparison = [compare_profiles(t, r, band=band, order=args.filter_order)
                          for t, r in zip(raw, reference, strict=True)]
    return {"tracks": tracks, "entries": entries, "ride": ride, "ride_note": why_ride,
            "hri_intervals": hri_intervals, "continuous": continuous, "bases": bases,
            "localized": localized, "spectra": spectra, "comparison": comparison,
            "filters": filter_notes, "factor": factor}


def command_profile(args: argparse.Namespace, stages: Stages) -> dict[str, Any]:
    """``vbi profile FILE``: ride statistics, PSD and ISO class of profile tracks."""
    from vbi.cli.common import InputError
    from vbi.metrics.iri import IRI_BASE_LENGTH

    bases = tuple(args.base_length) if args.base_length else BASE_LENGTHS
    for option, length in [("--segment-length", args.segment_length),
                           *(("--base-length", base) for base in bases)]:
        if length < IRI_BASE_LENGTH:
            raise InputError(
                f"{option} must be at least {IRI_BASE_LENGTH:g} m (the IRI's 250 mm slope "
                f"base), got {length:g} m"
            )
    names = ["summary.json", "iri_segments.csv", "psd.csv", "profile.png",
             *(_base_name(base) for base in bases)]
    if args.threshold is not None:
        names.append("localized_roughness.csv")
    if args.report:
        names.append("report.html")
    paths = args.outputs.plan(names)
    result = analyse(args, stages)
    with stages.stage("write", str(args.out)):
        _write_tables(paths, result, args)
        _write_figure(paths["profile.png"], result, args)
        if args.report:
            from vbi.cli.profile_report import render_report

            io.write_text(paths["report.html"], render_report(result, args), force=args.force)
    return _summary(result, args, stages)


def _write_tables(paths: dict[str, Path], result: dict[str, Any],
                  args: argparse.Namespace) -> None:
    factor, unit = result["factor"], args.iri_units
    tracks, entries = result["tracks"], result["entries"]
    segments = [entry["segments"] for entry in entries]
    single = len(tracks) == 1
    header, columns = ["start", "end"], []
    reference = next((s for s in segments if s is not None), None)
    if reference is not None:
        columns = [reference.starts, reference.ends]
        for track, seg in zip(tracks, segments, strict=True):
            header.append("iri" if single else f"iri_{track.name}")
            columns.append(np.full(len(reference), np.nan) if seg is None
                           else factor * seg.values)
        if result["hri_intervals"] is not None and all(s is not None for s in segments):
            header += ["mri", "hri"]
            columns += [factor * np.mean([s.values for s in segments], axis=0),
                        factor * result["hri_intervals"].values]
    rows = [list(map(float, row)) for row in zip(*columns, strict=True)] if columns else []
    where = "chainage" if args.chainage is not None else "distance"
    io.write_text(paths["iri_segments.csv"], _csv_text(header, rows, [
        f"IRI [{unit}] per {args.segment_length:g} m interval [start, end) [m, {where}] of "
        f"{args.file}, first interval {args.offset:g} m after the profile's start"]),
        force=args.force)
    spectra = result["spectra"]
    n = next((s.n for s, _ in spectra if s is not None), np.array([]))
    psd_header = ["n"] + (["G_d"] if single else [f"G_d_{t.name}" for t in tracks])
    psd_columns = [n] + [np.full(n.size, np.nan) if s is None else s.G_d for s, _ in spectra]
    io.write_csv(paths["psd.csv"], dict(zip(psd_header, psd_columns, strict=True)),
                 comments=["one-sided displacement PSD G_d [m³] against spatial frequency "
                           "n [cycle/m] (Welch, Hann, linear detrend)"], force=args.force)
    for base, entry in result["continuous"].items():
        curves = entry["curves"]
        first = next((c for c in curves if c is not None), None)
        header = ["start", "centre", "end"] + (
            ["iri"] if single else [f"iri_{t.name}" for t in tracks])
        rows = []
        if first is not None:
            values = [np.full(len(first), np.nan) if c is None else factor * c.values
                      for c in curves]
            rows = [list(map(float, row)) for row in zip(first.starts, first.centres,
                                                        first.ends, *values, strict=True)]
        io.write_text(paths[_base_name(base)], _csv_text(header, rows, [
            f"continuous IRI [{unit}] over windows [start, end) of {base:g} m [m], one per "
            "sample (one golden-car run, vbi.metrics.ride.continuous_iri)"]), force=args.force)
    if result["localized"] is not None:
        rows = []
        for track, found in zip(tracks, result["localized"], strict=True):
            for s in () if found is None else found.stretches:
                rows.append([track.name, s.start, s.end, s.length, factor * s.peak,
                             s.peak_position])
        io.write_text(paths["localized_roughness.csv"], _csv_text(
            ["track", "start", "end", "length", "peak", "peak_position"], rows,
            [f"stretches whose continuous IRI over {result['bases'][0]:g} m exceeds "
             f"{args.threshold:g} {unit}: start, end, length, peak position [m], peak "
             f"[{unit}]"]), force=args.force)


def _write_figure(path: Path, result: dict[str, Any], args: argparse.Namespace) -> None:
    from vbi.plotting import plot_iri_segments, plot_profiles, plot_psd

    plt = pyplot()
    tracks = result["tracks"]
    labels = [t.name or "profile" for t in tracks]
    with_psd = [t for t, (s, _) in zip(tracks, result["spectra"], strict=True) if s is not None]
    segments = [(e["segments"], t.name) for e, t in zip(result["entries"], tracks, strict=True)
                if e["segments"] is not None]
    figure, axes = plt.subplots(3 if segments else 2, 1, figsize=(8, 10))
    if args.raw:
        plot_profiles(tracks, labels, ax=axes[0])
        axes[0].set_title("as in the file (raw)", fontsize=9)
    else:  # vbi's one drift reference (Profile.drift_corrected)
        plot_profiles([t.drift_corrected() for t in tracks], labels, ax=axes[0])
        axes[0].set_title("relative to the chord between the ends (--raw: as in the file)",
                          fontsize=9)
    if with_psd:
        plot_psd(with_psd, [t.name or "profile" for t in with_psd], ax=axes[1])
    for seg, name in segments:
        plot_iri_segments(seg, label=name if len(tracks) > 1 else None, ax=axes[2])
    save(plt, figure, path, args.force)


def _summary(result: dict[str, Any], args: argparse.Namespace,
             stages: Stages) -> dict[str, Any]:
    from vbi.cli.common import segments_json

    tracks = result["tracks"]
    profiles = [{**entry, "segments": segments_json(entry["segments"])}
                for entry in result["entries"]]
    ride = result["ride"]
    continuous = {}
    for base, entry in result["continuous"].items():
        continuous[f"{base:g}"] = [None if c is None else {"max": float(np.max(c.values)),
                                                           "mean": float(np.mean(c.values))}
                                   for c in entry["curves"]]
    localized = None
    if result["localized"] is not None:
        localized = [None if found is None else [
            {"start": s.start, "end": s.end, "length": s.length, "peak": s.peak,
             "peak_position": s.peak_position} for s in found.stretches]
            for found in result["localized"]]
    comparison = None
    if result["comparison"] is not None:
        comparison = [{"rmse": c.rmse, "band_rmse": c.band_rmse, "band": list(c.band)}
                      for c in result["comparison"]]
    return {"command": "profile", "file": str(args.file), "n_samples": len(tracks[0]),
            "spacing": tracks[0].spacing, "segment_length": args.segment_length,
            "offset": args.offset, "chainage": args.chainage,
            "tracks": [t.name for t in tracks], "filters": result["filters"],
            "psd_note": next((why for _, why in result["spectra"] if why), None),
            "profiles": profiles,
            "ride": None if ride is None else {"mri": ride.mri, "hri": ride.hri},
            "ride_note": result["ride_note"],
            "continuous_iri": continuous, "localized_roughness": localized,
            "threshold_m_per_km": None if args.threshold is None
            else args.threshold / result["factor"],
            "comparison": comparison, "iri_units_of_tables": args.iri_units,
            "times": dict(stages.times), "vbi_version": vbi.__version__}


def print_profile(summary: dict[str, Any], total: float, out: Path) -> None:
    """Print the input and the ride statistics of ``vbi profile``."""
    unit = summary["iri_units_of_tables"]
    factor = roughness_factor(unit)

    def value(v):
        return None if v is None else factor * v

    print(f"vbi profile: {summary['file']}, {summary['n_samples']} samples")
    for note in summary["filters"]:
        print(f"filter: {note}")
    several = len(summary["profiles"]) > 1
    rows = [["track" if several else "", "x range [m]", f"IRI [{unit}]", "ISO class",
             "G_d(n0) [1e-6 m³]", "segments"]]
    for entry in summary["profiles"]:
        segments = entry["segments"]
        rows.append([entry["name"] if several else "",
                     f"{entry['range'][0]:.1f}-{entry['range'][1]:.1f}",
                     fmt(value(entry["iri"])), entry["iso_class"] or "n/a",
                     "n/a" if entry["gd_n0"] is None else f"{1e6 * entry['gd_n0']:.3g}",
                     "n/a" if not segments else str(len(segments))])
    print(table(rows))
    if summary["ride"] is not None:
        print(f"MRI {fmt(value(summary['ride']['mri']))} {unit}, "
              f"HRI {fmt(value(summary['ride']['hri']))} {unit}")
    for entry in summary["profiles"]:
        segments = entry["segments"]
        if segments:
            where = f"{entry['name']} " if several else ""
            values = " ".join(f"{factor * s['iri']:.2f}" for s in segments)
            print(f"{where}IRI per {summary['segment_length']:g} m [{unit}]: {values}")
    for base, curves in summary["continuous_iri"].items():
        maxima = ", ".join("n/a" if c is None else fmt(value(c["max"])) for c in curves)
        print(f"continuous IRI over {base} m, maximum [{unit}]: {maxima}")
    if summary["localized_roughness"] is not None:
        counts = ", ".join("n/a" if found is None else str(len(found))
                           for found in summary["localized_roughness"])
        print(f"localized roughness above {factor * summary['threshold_m_per_km']:.3g} "
              f"{unit}: {counts} stretch(es)")
    if summary["comparison"] is not None:
        for name, c in zip(summary["tracks"], summary["comparison"], strict=True):
            print(f"{name}: RMSE {1e3 * c['rmse']:.3g} mm, in {c['band'][0]:g}-"
                  f"{c['band'][1]:g} m {1e3 * c['band_rmse']:.3g} mm")
    for entry in summary["profiles"]:
        for key in ("iri_note", "iso_class_note", "segments_note"):
            if entry[key]:
                what = key.removesuffix("_note").replace("_", " ")
                where = f"{entry['name']}: " if several else ""
                print(f"{where}{what} n/a: {entry[key]}")
    print(f"time: {total:.2f} s; outputs in {out}{os.sep}")
