"""``vbi identify FILE``: axle forces and road profiles from measured accelerations."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

import vbi
from vbi import io
from vbi.cli import iri_uncertainty
from vbi.cli.common import (
    InputError,
    identify,
    lcurve_fallback,
    planned,
    profile_summary,
    segments_json,
)
from vbi.cli.figures import force_figure, lcurve_figure, profile_psd_figure, pyplot
from vbi.cli.options import (
    SEGMENT_LENGTH,
    add_identification_options,
    add_outputs,
    add_verbosity,
    column_mapping,
    positive,
    real,
    text_option,
)
from vbi.cli.progress import Stages
from vbi.cli.report import lam_text, print_profiles


def add_parser(commands: argparse._SubParsersAction) -> None:
    """Add the ``identify`` subcommand to ``commands``."""
    ident = commands.add_parser(
        "identify", help="identify axle forces and the road profile from measured accelerations",
        description="Read vehicle accelerations (CSV or NPZ; see docs/cli.md for the formats), "
                    "identify the dynamic axle forces and the profile under each wheel, and "
                    "write them with the IRI per segment, the ISO 8608 class, plots and a JSON "
                    "summary.")
    add_verbosity(ident)
    ident.add_argument("file", type=Path, metavar="FILE",
                       help="accelerations [m/s²]: .csv (or .txt) with a header, or .npz")
    ident.add_argument("--vehicle", type=text_option, required=True, metavar="NAME_OR_PATH",
                       help="shipped vehicle name or TOML file of the measuring vehicle")
    ident.add_argument("--speed", type=positive, required=True, metavar="V",
                       help="constant vehicle speed [m/s]")
    ident.add_argument("--fs", type=positive, metavar="F",
                       help="sampling frequency [Hz]; needed if the file has no time column")
    ident.add_argument("--time-column", type=text_option, metavar="NAME",
                       help="CSV: name of the time column [s] (default: a column named time)")
    ident.add_argument("--column", dest="columns", type=column_mapping, action="append",
                       metavar="SENSOR=COLUMN",
                       help="CSV: read sensor SENSOR (body1, body2, axle1, ...) from column "
                            "COLUMN; repeat for each sensor (default: columns named body1, ...)")
    ident.add_argument("--delimiter", type=text_option, default=",", metavar="CHAR",
                       help="CSV field separator (default: ','; '\\t' for a tab)")
    ident.add_argument("--start", type=real, default=0.0, metavar="X0",
                       help="road coordinate of the rear axle at the first sample [m] "
                            "(default: 0)")
    ident.add_argument("--segment-length", type=positive, default=SEGMENT_LENGTH, metavar="L",
                       help=f"length of the IRI segments [m] (default: {SEGMENT_LENGTH:g})")
    iri_uncertainty.add_option(ident)
    add_identification_options(ident, defaults=True)
    add_outputs(ident, "vbi-identify")
    ident.set_defaults(handler=command_identify)


def command_identify(args: argparse.Namespace, stages: Stages) -> dict[str, Any]:
    """``vbi identify FILE``: identify forces and profiles from measured accelerations."""
    vehicle = vbi.load_vehicle(args.vehicle)
    names = ["summary.json", "forces.csv", "iri_segments.csv", "results.npz", "forces.png",
             "profiles.png", "lcurve.png"]
    names += [f"profile_axle{i + 1}.csv" for i in range(vehicle.n_axles)]
    if args.iri_threshold:
        names += list(iri_uncertainty.FILES)
    paths = planned(args.out, names, args.force)
    delimiter = "\t" if args.delimiter == "\\t" else args.delimiter
    mapped = [sensor for sensor, _ in args.columns or ()]
    repeated = sorted({sensor for sensor in mapped if mapped.count(sensor) > 1})
    if repeated:
        raise InputError(f"--column maps sensor(s) {', '.join(repeated)} more than once")
    columns = dict(args.columns or ())
    with stages.stage("read", str(args.file)):
        record = io.read_accelerations(args.file, fs=args.fs, columns=columns or None,
                                       time_column=args.time_column, delimiter=delimiter)
        sensors = vehicle.check_sensors(record.sensors)
        measurement = vbi.Measurement.from_start(
            record.signals, fs=record.fs, speed=args.speed, sensors=sensors,
            axle_offsets=vehicle.axle_offsets, start=args.start)
    with stages.stage("identify", f"{measurement.n_samples} samples"):
        identification = identify(measurement, vehicle, args, args.lam, args.method)
    axles = []
    profiles = [identification.profile(i) for i in range(vehicle.n_axles)]
    with stages.stage("metrics"):
        for i, profile in enumerate(profiles):
            axles.append({"axle": i + 1, **profile_summary(profile, args.segment_length)})
    with stages.stage("write", str(args.out)):
        plt = pyplot()
        arrays = identification.to_arrays()
        io.write_csv(paths["forces.csv"],
                     {"time": arrays["time"],
                      **io.axle_columns(arrays, ("axle_positions", "force", "force_std"))},
                     force=args.force,
                     comments=[f"identified dynamic tyre forces [N] from {args.file}, time [s], "
                               "axle positions x [m]"])
        for i, profile in enumerate(profiles):
            columns = {"x": profile.x, "z": profile.z}
            if identification.contact_displacement_std is not None:
                columns["z_std"] = identification.contact_displacement_std[:, i]
            io.write_csv(paths[f"profile_axle{i + 1}.csv"], columns, force=args.force,
                         comments=[f"identified contact displacement under axle {i + 1} "
                                   "(road profile off a bridge) z [m] against road coordinate "
                                   "x [m]"])
        rows = {"axle": [], "start": [], "end": [], "iri": []}
        for axle in axles:
            segments = axle["segments"]
            if segments is None:
                continue
            rows["axle"] += [axle["axle"]] * len(segments)
            rows["start"] += list(segments.starts)
            rows["end"] += list(segments.ends)
            rows["iri"] += list(segments.values)
        io.write_csv(paths["iri_segments.csv"], rows, force=args.force,
                     comments=[f"IRI [m/km] per {args.segment_length:g} m segment "
                               "[start, end) [m] of each axle's identified profile"])
        arrays["signals"] = record.signals
        io.write_npz(paths["results.npz"], arrays, force=args.force)
        force_figure(plt, identification, paths["forces.png"], args.force)
        profile_psd_figure(plt, [(p, f"identified, axle {i + 1}")
                                 for i, p in enumerate(profiles)],
                           paths["profiles.png"], args.force)
        lcurve_figure(plt, identification, paths["lcurve.png"], args.force)
    exceedance = None
    if args.iri_threshold:
        with stages.stage("IRI intervals", "posterior draws"):
            exceedance = iri_uncertainty.iri_exceedance(identification, measurement, vehicle,
                                                        args, paths)
    return {
        "command": "identify", "file": str(args.file), "vehicle": args.vehicle,
        "speed": args.speed, "fs": record.fs, "sensors": list(sensors),
        "n_samples": measurement.n_samples, "start": args.start,
        "lam": identification.lam, "lam_rule": identification.lam_rule,
        "lcurve_fallback": lcurve_fallback(identification),
        "method": args.method, "segment_length": args.segment_length,
        "axles": [{**axle, "segments": segments_json(axle["segments"])} for axle in axles],
        "times": dict(stages.times), "vbi_version": vbi.__version__,
        **({} if exceedance is None else {"iri_thresholds": list(args.iri_threshold),
                                          "iri_exceedance": exceedance}),
    }


def print_identify(summary: dict[str, Any], total: float, out: Path) -> None:
    """Print the input, λ and the per-axle profile summaries of ``vbi identify``."""
    print(f"vbi identify: {summary['file']}, {summary['n_samples']} samples at "
          f"{summary['fs']:g} Hz, {summary['speed']:g} m/s, vehicle {summary['vehicle']}")
    print(lam_text(summary["lam"], summary["lam_rule"], summary["lcurve_fallback"]))
    print_profiles(summary["axles"], "axle")
    if "iri_exceedance" in summary:
        iri_uncertainty.print_exceedance(summary["iri_exceedance"],
                                         tuple(summary["iri_thresholds"]))
    print(f"time: {total:.2f} s; outputs in {out}{os.sep}")
