"""``vbi identify FILE``: axle forces and road profiles from measured accelerations."""

from __future__ import annotations

import argparse
import logging
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

import vbi
from vbi import fit_check, io
from vbi.cli import iri_uncertainty
from vbi.cli.common import (
    InputError,
    identification_work,
    identify,
    lcurve_fallback,
    profile_summary,
    segments_json,
)
from vbi.cli.figures import force_figure, lcurve_figure, profile_psd_figure, pyplot, render
from vbi.cli.options import (
    SEGMENT_LENGTH,
    SPEED_RANGE,
    add_identification_options,
    add_outputs,
    add_verbosity,
    column_mapping,
    positive,
    real,
    speed,
    text_option,
)
from vbi.cli.progress import Stages
from vbi.cli.report import lam_text, print_profiles
from vbi.errors import ParameterError
from vbi.identification._kernels import numpy_unless_it_pays

logger = logging.getLogger("vbi.cli")


def add_parser(commands: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``identify`` subcommand to ``commands`` and return its parser (its handler and
    the options of a fleet of records are added by :mod:`vbi.cli.batch`)."""
    ident = commands.add_parser(
        "identify", help="identify axle forces and the road profile from measured accelerations",
        description="Read vehicle accelerations (CSV or NPZ; see docs/cli.md for the formats), "
                    "identify the dynamic axle forces and the profile under each wheel, and "
                    "write them with the IRI per segment, the ISO 8608 class, plots and a JSON "
                    "summary. Several FILEs (or --workers / --scheduler) make a fleet: each "
                    "record in its own folder under --out, a summary.csv, resumable; exit "
                    "status 3 if some records failed.")
    add_verbosity(ident)
    ident.add_argument("files", type=Path, nargs="+", metavar="FILE",
                       help="accelerations [m/s²]: .csv (or .txt) with a header, or .npz; "
                            "several files: a fleet of records, one output folder each and a "
                            "summary.csv (docs/cli.md)")
    ident.add_argument("--vehicle", type=text_option, required=True, metavar="NAME_OR_PATH",
                       help="shipped vehicle name or TOML file of the measuring vehicle")
    where = ident.add_mutually_exclusive_group(required=True)
    where.add_argument("--speed", type=speed, metavar="V",
                       help="constant vehicle speed [m/s], 0.1 to 60")
    where.add_argument("--speed-column", type=text_option, metavar="NAME",
                       help="column (CSV) or array (NPZ) of the measured speed [m/s] (any "
                            "rate: rows without a value are skipped; NPZ: times in NAME_time "
                            "if not at the samples; integrated by the trapezoidal rule)")
    where.add_argument("--distance-column", type=text_option, metavar="NAME",
                       help="column (CSV) or array (NPZ) of the distance travelled "
                            "(odometer) [m] (any rate; NPZ: times in NAME_time if not at the "
                            "samples; monotone cubic interpolation)")
    where.add_argument("--gps-columns", type=text_option, nargs=2, metavar=("LAT", "LON"),
                       help="columns (CSV) or arrays (NPZ) of latitude and longitude [WGS84 "
                            "degrees] (any rate, e.g. 1 Hz; NPZ: times in gps_time if not at "
                            "the samples; least-squares line, parabola, cubic or cubic "
                            "spline of the local east/north coordinates chosen by a criterion "
                            "(--gps-noise), arc length along it)")
    ident.add_argument("--gps-noise", type=positive, metavar="SIGMA",
                       help="GPS noise [m], standard deviation of each of east and north "
                            "(with --gps-columns: the track's basis is then chosen by BIC; "
                            "default: estimated from the residual, basis by AICc)")
    ident.add_argument("--correct-speed", action="store_true",
                       help="correct the speed by the factor found by cross-correlating the "
                            "front and rear identified profiles, and identify again (the "
                            "factor and its uncertainty are always reported)")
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
    ident.add_argument("--time-unit", choices=("s", "ms", "us"),
                       help="unit of the time column (default: from its name, e.g. 't [ms]', "
                            "or from its spacing: steps that would mean less than 20 Hz in "
                            "seconds are read as ms or us, with a warning)")
    ident.add_argument("--fill-gaps", type=positive, metavar="SECONDS",
                       help="fill gaps in the record (missing time steps, empty or NaN sensor "
                            "fields) up to SECONDS [s] by linear interpolation; without it a "
                            "gap stops the command, and a longer gap always does")
    ident.add_argument("--start", type=real, default=0.0, metavar="X0",
                       help="road coordinate of the rear axle at the first sample [m] "
                            "(default: 0)")
    ident.add_argument("--segment-length", type=positive, default=SEGMENT_LENGTH, metavar="L",
                       help=f"length of the IRI segments [m] (default: {SEGMENT_LENGTH:g})")
    ident.add_argument("--remove-spikes", action="store_true",
                       help="replace single-sample spikes (more than 20 robust σ off their "
                            "neighbours) by the mean of their neighbours; without it they are "
                            "only reported")
    ident.add_argument("--keep-gravity", action="store_true",
                       help="do not remove gravity from channels whose mean is near ±9.81 "
                            "m/s² (the default removes their mean, with a warning)")
    ident.add_argument("--bridge-start", type=real, metavar="XS",
                       help="road coordinate of the bridge's start [m]: report the approach "
                            "(x < XS) and the bridge separately (with --bridge-end)")
    ident.add_argument("--bridge-end", type=real, metavar="XE",
                       help="road coordinate of the bridge's end [m] (with --bridge-start)")
    ident.add_argument("--raw", action="store_true",
                       help="plot the identified profiles as identified, not relative to their "
                            "chord between their ends")
    iri_uncertainty.add_option(ident)
    add_identification_options(ident, defaults=True)
    add_outputs(ident, "vbi-identify")
    ident.add_argument("--no-plots", action="store_true",
                       help="write the data files and summary only, no figures (matplotlib is "
                            "then not imported)")
    return ident


def command_identify(args: argparse.Namespace, stages: Stages) -> dict[str, Any]:
    """``vbi identify FILE``: identify forces and profiles from measured accelerations."""
    vehicle = vbi.load_vehicle(args.vehicle)
    names = ["summary.json", "forces.csv", "iri_segments.csv", "results.npz"]
    if not args.no_plots:
        names += ["forces.png", "profiles.png", "lcurve.png"]
    names += [f"profile_axle{i + 1}.csv" for i in range(vehicle.n_axles)]
    if args.iri_threshold:
        names += [name for name in iri_uncertainty.FILES
                  if not (args.no_plots and name.endswith(".png"))]
    paths = args.outputs.plan(names)
    delimiter = "\t" if args.delimiter == "\\t" else args.delimiter
    check_options(args)
    columns = dict(args.columns or ())
    with stages.stage("read", str(args.file)):
        record = io.read_accelerations(args.file, fs=args.fs, columns=columns or None,
                                       time_column=args.time_column, delimiter=delimiter,
                                       time_unit=args.time_unit, fill_gaps=args.fill_gaps)
        sensors = vehicle.check_sensors(record.sensors)
        signals, notes = checked_signals(record, vehicle, args)
        travelled, source = travelled_distance(args, record, signals.shape[0], delimiter)
        mean_speed = float(travelled[-1]) * record.fs / (signals.shape[0] - 1)
        check_spatial_step(mean_speed, record.fs, args.segment_length, notes)
        measurement = _measurement(signals, record.fs, sensors, vehicle, travelled, args.start)
    work = identification_work(measurement.n_samples, args.lam, args.method)
    with stages.stage("identify", f"{measurement.n_samples} samples"), \
            numpy_unless_it_pays(work):  # one record: numba's import may cost more than it saves
        identification = identify(measurement, vehicle, args, args.lam, args.method)
        for note in notes[len(record.notes):]:
            logger.warning("%s: %s", record.source, note)
        speed_check = _speed_check(identification, vehicle)
        if args.correct_speed:
            if speed_check is None or not math.isfinite(speed_check.std):
                raise InputError("--correct-speed needs two axles on a common stretch of at "
                                 "least 40 m (two 20 m stretches to compare)")
            travelled = travelled * speed_check.factor
            mean_speed *= speed_check.factor
            measurement = _measurement(signals, record.fs, sensors, vehicle, travelled,
                                       args.start)
            identification = identify(measurement, vehicle, args, args.lam, args.method)
    vehicle_check = fit_check.check_vehicle(identification, vehicle, measurement.signals)
    if vehicle_check.fits is False:
        logger.warning("%s: %s", record.source, vehicle_check.message)
    axles = []
    profiles = [identification.profile(i) for i in range(vehicle.n_axles)]
    with stages.stage("metrics"):
        for i, profile in enumerate(profiles):
            entry = {"axle": i + 1, **profile_summary(profile, args.segment_length)}
            entry["drift"] = drift_note(profile, args.drift_correction)
            if entry["drift"]:
                logger.warning("axle %d: %s", i + 1, entry["drift"])
            if args.bridge_start is not None:
                entry["parts"] = _parts(profile, args.bridge_start, args.bridge_end,
                                        args.segment_length)
            axles.append(entry)
    with stages.stage("write", str(args.out)):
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
                                   "x [m]", "reference: " + reference_text(args.drift_correction)])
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
    if not args.no_plots:
        plt = pyplot()
        pairs = [(p, f"identified, axle {i + 1}") for i, p in enumerate(profiles)]
        jobs = [  # largest first (render: on two processes where that pays)
            lambda: profile_psd_figure(plt, pairs, paths["profiles.png"], args.force,
                                       raw=args.raw),
            lambda: force_figure(plt, identification, paths["forces.png"], args.force),
            lambda: lcurve_figure(plt, identification, paths["lcurve.png"], args.force),
        ]
        with stages.stage("figures", ticking=False):  # it may fork: no drawing thread
            render(jobs)
    exceedance = None
    if args.iri_threshold:
        with stages.stage("IRI intervals", "posterior draws"):
            exceedance, draws_source = iri_uncertainty.iri_exceedance(
                identification, measurement, vehicle, args, paths)
    return {
        "command": "identify", "file": str(args.file), "vehicle": args.vehicle,
        "speed": mean_speed, "speed_source": source,
        "speed_range": [float(v) for v in _speed_range(travelled, record.fs)],
        "speed_check": None if speed_check is None else {
            "factor": speed_check.factor, "std": speed_check.std,
            "front_rear_shift": speed_check.shift, "stretches": speed_check.stretches,
            "applied": bool(args.correct_speed)},
        "vehicle_check": {"message": vehicle_check.message, "fits": vehicle_check.fits,
                          "normalised_residual": None if vehicle_check.normalised_residual
                          is None else [float(v) for v in vehicle_check.normalised_residual]},
        "fs": record.fs, "sensors": list(sensors),
        "n_samples": measurement.n_samples, "start": args.start,
        "lam": identification.lam, "lam_rule": identification.lam_rule,
        "lcurve_fallback": lcurve_fallback(identification),
        "method": args.method, "segment_length": args.segment_length, "record_notes": notes,
        "axles": [_jsonable_axle(axle) for axle in axles],
        "times": dict(stages.times), "vbi_version": vbi.__version__,
        **({} if exceedance is None else {"iri_thresholds": list(args.iri_threshold),
                                          "iri_exceedance": exceedance,
                                          "iri_draws": draws_source}),
    }


def check_options(args: argparse.Namespace) -> None:
    """Refuse option combinations that no record can satisfy (InputError)."""
    mapped = [sensor for sensor, _ in args.columns or ()]
    repeated = sorted({sensor for sensor in mapped if mapped.count(sensor) > 1})
    if repeated:
        raise InputError(f"--column maps sensor(s) {', '.join(repeated)} more than once")
    if (args.bridge_start is None) != (args.bridge_end is None) or (
            args.bridge_start is not None and not args.bridge_start < args.bridge_end):
        raise InputError("--bridge-start XS and --bridge-end XE go together, with XS < XE [m]")
    if args.gps_noise is not None and not args.gps_columns:
        raise InputError("--gps-noise SIGMA is the noise of --gps-columns LAT LON: give both")


def reference_text(drift_correction) -> str:
    """What the identified profile's heights are relative to (stated in its CSV file)."""
    if drift_correction is None:
        return ("raw, as identified (its drift from the unobservable rigid-body motion is "
                "not removed; --drift-correction XA XB references it to its chord)")
    x_a, x_b = drift_correction
    return f"drift corrected: relative to its chord between x = {x_a:g} and {x_b:g} m"


def drift_note(profile, drift_correction) -> str | None:
    """A warning when a raw profile's drift exceeds its roughness, else None.

    The drift is the rise of the profile's least-squares line over its length; the roughness
    the rms of the profile about that line.
    """
    if drift_correction is not None or len(profile) < 3:
        return None
    line = np.polyval(np.polyfit(profile.x - profile.start, profile.z, 1),
                      profile.x - profile.start)
    drift = float(abs(line[-1] - line[0]))
    roughness = float(np.sqrt(np.mean((profile.z - line) ** 2)))
    if drift <= roughness:
        return None
    return (f"the raw identified profile drifts by {drift:.3g} m over x = {profile.start:.1f}-"
            f"{profile.end:.1f} m, {drift / roughness:.0f} times its roughness "
            f"({1e3 * roughness:.3g} mm rms about its trend): accelerations do not see the "
            "vehicle's rigid-body motion. IRI, PSD and plots are insensitive to a linear trend; "
            "the CSV holds the raw values (--drift-correction XA XB references them)")


def _jsonable_axle(axle: dict[str, Any]) -> dict[str, Any]:
    """An axle's summary with its IRI segments (and those of its parts) as JSON rows."""
    entry = {**axle, "segments": segments_json(axle["segments"])}
    if "parts" in axle:
        entry["parts"] = {name: {**part, "segments": segments_json(part.get("segments"))}
                          for name, part in axle["parts"].items()}
    return entry


def _parts(profile, start: float, end: float, segment_length: float) -> dict[str, Any]:
    """Profile summaries of the approach (x < start) and of the bridge (start..end)."""
    parts = {}
    for name, low, high in (("approach", profile.start, start), ("bridge", start, end)):
        try:
            part = profile.segment(low, high)
        except ParameterError as exc:  # reported, not raised: the wheel is not on this part
            parts[name] = {"note": f"no samples of this wheel on x = {low:g}-{high:g} m ({exc})"}
            continue
        parts[name] = profile_summary(part, segment_length)
    return parts


def travelled_distance(args: argparse.Namespace, record, n_samples: int, delimiter: str):
    """Distance travelled since the first sample [m], shape (n_samples,), and its source."""
    from vbi import track

    time = np.arange(n_samples) / record.fs
    if args.speed is not None:
        return args.speed * time, "--speed"
    names = (args.gps_columns if args.gps_columns else
             [args.speed_column or args.distance_column])
    start, fixes, values = io.read_track(args.file, names, fs=args.fs,
                                         time_column=args.time_column, delimiter=delimiter,
                                         time_unit=args.time_unit)
    fixes = fixes - start
    if args.speed_column:
        return track.distance_from_speed(time, fixes, values[:, 0]), \
            f"speed column {args.speed_column!r} ({fixes.size} values)"
    if args.distance_column:
        return track.distance_from_odometer(time, fixes, values[:, 0]), \
            f"distance column {args.distance_column!r} ({fixes.size} values)"
    fitted = track.gps_track(time, fixes, values[:, 0], values[:, 1], noise=args.gps_noise)
    travelled = fitted.distance(time)
    noise = (f"noise {fitted.noise:g} m given" if fitted.noise_given else
             f"noise {fitted.noise:.3g} m from the residual")
    spread = fitted.distance_std(time[0], time[-1]) / (time[-1] - time[0])
    return travelled, (f"GPS columns {names[0]!r}, {names[1]!r} ({fixes.size} fixes; "
                       f"{fitted.description} by {fitted.criterion}, {noise}; mean speed "
                       f"± {spread:.2g} m/s)")


def _measurement(signals, fs: float, sensors, vehicle, travelled, start: float):
    """The record with the axle positions of ``travelled`` (the rear axle at ``start``)."""
    from vbi import track

    positions = track.axle_positions(travelled, vehicle.axle_offsets, fs, start)
    mean = float(travelled[-1]) * fs / (len(travelled) - 1)
    low, high = SPEED_RANGE
    if not low <= mean <= high:
        raise InputError(f"the mean speed of the track is {mean:.4g} m/s; accepted: "
                         f"[{low:g}, {high:g}] m/s (is the column in m/s and m?)")
    return vbi.Measurement(signals, fs, mean, sensors, positions)


def _speed_range(travelled, fs: float):
    speed = np.diff(travelled) * fs
    return (float(speed.min()), float(speed.max())) if speed.size else (0.0, 0.0)


def _speed_check(identification, vehicle):
    """:func:`vbi.track.speed_error` of the first and last axle, or None if not possible."""
    from vbi import track

    if vehicle.n_axles < 2:
        return None
    front, rear = identification.profile(0), identification.profile(vehicle.n_axles - 1)
    try:
        return track.speed_error(front.x, front.z, rear.x, rear.z, vehicle.axle_spacing)
    except ParameterError:
        return None


#: Finest spatial step of a profile for the IRI [m]: ASTM E1926 asks for about 0.3 m or finer.
IRI_STEP = 0.3
#: Fewest samples per IRI segment.
SAMPLES_PER_SEGMENT = 10


def checked_signals(record, vehicle, args: argparse.Namespace) -> tuple[Any, list[str]]:
    """The record's accelerations after the checks of :mod:`vbi.records`, and what was done.

    Spikes are reported (and removed with ``--remove-spikes``); values beyond ±50 g, and a
    sampling rate below 4 × the vehicle's highest natural frequency, stop the command; gravity
    is removed unless ``--keep-gravity``. Each repair is logged as a warning and returned.
    """
    from vbi import records

    notes = list(record.notes)  # time unit, gaps (logged by the reader); the others are
    # logged by command_identify once the record has been accepted
    spikes = records.find_spikes(record.signals, record.sensors, record.fs)
    signals = record.signals
    if spikes and args.remove_spikes:
        signals = records.remove_spikes(signals, record.sensors, spikes)
        notes += [f"spike removed: {spike}" for spike in spikes]
    records.check_acceleration_range(signals, record.sensors, record.fs,
                                     () if args.remove_spikes else spikes)
    if spikes and not args.remove_spikes:
        notes += [f"spike (kept; --remove-spikes removes it): {spike}" for spike in spikes]
    if not args.keep_gravity:
        signals, removed = records.remove_gravity(signals, record.sensors)
        notes += [f"gravity removed from {name}: its mean {mean:.4g} m/s² (--keep-gravity keeps "
                  "it)" for name, mean in removed.items()]
    records.check_sampling_rate(record.fs, float(vehicle.natural_frequencies().max()),
                                f"vehicle {vehicle.name!r}")
    return signals, notes


def check_spatial_step(speed: float, fs: float, segment_length: float,
                       notes: list[str]) -> None:
    """Warn (and note) when the record's spatial step ``speed / fs`` is too coarse for the IRI
    (:data:`IRI_STEP`) or for the segment length (:data:`SAMPLES_PER_SEGMENT` per segment)."""
    step = speed / fs
    if step > IRI_STEP:
        notes.append(f"spatial step {step:.3g} m (speed / fs) is coarser than the {IRI_STEP:g} m "
                     "that ASTM E1926 asks for the IRI: the IRI is unreliable; sample faster")
    if segment_length < SAMPLES_PER_SEGMENT * step:
        notes.append(f"segment length {segment_length:g} m holds fewer than "
                     f"{SAMPLES_PER_SEGMENT} samples of {step:.3g} m: choose a longer "
                     "--segment-length")


def print_identify(summary: dict[str, Any], total: float, out: Path) -> None:
    """Print the input, λ and the per-axle profile summaries of ``vbi identify``."""
    low, high = summary["speed_range"]
    speed = (f"{summary['speed']:g} m/s" if summary["speed_source"] == "--speed" else
             f"{summary['speed']:.4g} m/s mean ({low:.4g}-{high:.4g}) from the "
             f"{summary['speed_source']}")
    print(f"vbi identify: {summary['file']}, {summary['n_samples']} samples at "
          f"{summary['fs']:g} Hz, {speed}, vehicle {summary['vehicle']}")
    check = summary["speed_check"]
    if check is not None:
        what = "applied" if check["applied"] else "not applied; --correct-speed applies it"
        spread = (f"± {check['std']:.4f}" if check["std"] is not None
                  else "(one stretch: no uncertainty)")
        print(f"speed check (front and rear profiles cross-correlated, {check['stretches']} "
              f"stretch(es) of 20 m): the speed is {check['factor']:.4f} {spread} × the "
              f"{'stated' if summary['speed_source'] == '--speed' else 'measured'} one ({what})")
    if summary["vehicle_check"]["fits"] is not False:  # a misfit is a warning (stderr)
        print(summary["vehicle_check"]["message"])
    print(lam_text(summary["lam"], summary["lam_rule"], summary["lcurve_fallback"]))
    print_profiles(summary["axles"], "axle")
    parts = [{**part, "axle": f"{axle['axle']} {name}"}
             for axle in summary["axles"] for name, part in (axle.get("parts") or {}).items()
             if "range" in part]
    if parts:
        print("approach and bridge separately:")
        print_profiles(parts, "axle")
    if "iri_exceedance" in summary:
        iri_uncertainty.print_exceedance(summary["iri_exceedance"],
                                         tuple(summary["iri_thresholds"]), summary["iri_draws"])
    print(f"time: {total:.2f} s; outputs in {out}{os.sep}")
