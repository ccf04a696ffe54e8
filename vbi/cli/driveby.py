"""``vbi driveby FILES...``: bridge frequencies from measured crossings, per crossing and pooled."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import vbi
from vbi import io
from vbi.cli.figures import pyplot, save
from vbi.cli.options import add_outputs, add_verbosity, positive, real, text_option
from vbi.cli.progress import Stages
from vbi.errors import ParameterError


def add_parser(commands: argparse._SubParsersAction) -> None:
    """Add the ``driveby`` subcommand to ``commands``."""
    from vbi.driveby import ESTIMATORS

    drive = commands.add_parser(
        "driveby", help="bridge frequencies from vehicle accelerations recorded over a bridge",
        description="Read one record per crossing (CSV or NPZ, the format of 'vbi identify'), "
                    "identify the contact displacement under each wheel, estimate the bridge's "
                    "first frequencies with every estimator (vbi.driveby), pool the crossings "
                    "and, with --later, compare two campaigns.")
    add_verbosity(drive)
    drive.add_argument("files", type=Path, nargs="+", metavar="FILES",
                       help="accelerations [m/s²] of each crossing of the first campaign")
    drive.add_argument("--later", type=Path, nargs="+", default=(), metavar="FILE",
                       help="crossings of a later campaign, compared with the first")
    drive.add_argument("--vehicle", type=text_option, required=True, metavar="NAME_OR_PATH",
                       help="shipped vehicle name or TOML file of the measuring vehicle")
    drive.add_argument("--speed", type=positive, required=True, metavar="V",
                       help="constant vehicle speed of every crossing [m/s]")
    drive.add_argument("--fs", type=positive, metavar="F",
                       help="sampling frequency [Hz]; needed if the files have no time column")
    drive.add_argument("--start", type=real, default=0.0, metavar="X0",
                       help="road coordinate of the rear axle at the first sample [m]")
    drive.add_argument("--bridge-start", type=real, required=True, metavar="X",
                       help="road coordinate of the bridge's first support [m]")
    drive.add_argument("--bridge-span", type=positive, required=True, metavar="L",
                       help="deck length [m]")
    drive.add_argument("--bridge", type=text_option, metavar="NAME_OR_PATH",
                       help="nominal bridge model (shipped name or TOML) for the joint "
                            "identification; without it the joint estimator is skipped")
    drive.add_argument("--methods", nargs="+", default=None, metavar="NAME",
                       help=f"estimators (default: all of {', '.join(ESTIMATORS)})")
    add_outputs(drive, "vbi-driveby")
    drive.set_defaults(handler=command_driveby)


def _crossing(path: Path, vehicle, bridge, args, methods) -> dict[str, Any]:
    from vbi.driveby import ESTIMATORS, drive_by_record

    record = io.read_accelerations(path, fs=args.fs)
    sensors = vehicle.check_sensors(record.sensors)
    measurement = vbi.Measurement.from_start(record.signals, fs=record.fs, speed=args.speed,
                                             sensors=sensors, axle_offsets=vehicle.axle_offsets,
                                             start=args.start)
    identification = vbi.identify(measurement, vehicle, lam="ml", method="smoother")
    drive = drive_by_record(measurement, bridge_start=args.bridge_start, span=args.bridge_span,
                            vehicle=vehicle, bridge=bridge, identification=identification)
    estimates, refused = {}, {}
    for method in methods:
        try:
            estimates[method] = ESTIMATORS[method](drive, n_modes=1)
        except ParameterError as exc:
            refused[method] = str(exc)
    return {"file": str(path), "estimates": estimates, "refused": refused}


def command_driveby(args: argparse.Namespace, stages: Stages) -> dict[str, Any]:
    """``vbi driveby FILES...``: estimates per crossing, pooled, compared."""
    from vbi.driveby import ESTIMATORS, compare_campaigns, pool

    vehicle = vbi.load_vehicle(args.vehicle)
    bridge = vbi.load_bridge(args.bridge) if args.bridge else None
    methods = list(args.methods or [m for m in ESTIMATORS if m != "joint" or bridge])
    unknown = [m for m in methods if m not in ESTIMATORS]
    if unknown:
        raise ParameterError(f"--methods: unknown estimator(s) {', '.join(unknown)}; known: "
                             f"{', '.join(ESTIMATORS)}")
    if "joint" in methods and bridge is None:
        raise ParameterError("--methods joint needs --bridge (the nominal bridge model)")
    paths = args.outputs.plan(["summary.json", "estimates.csv", "spectra.png",
                               "intervals.png"])
    campaigns: dict[str, list[dict[str, Any]]] = {"first": [], "later": []}
    for name, files in (("first", args.files), ("later", args.later)):
        for path in files:
            with stages.stage("crossing", str(path)):
                campaigns[name].append(_crossing(path, vehicle, bridge, args, methods))
    pooled: dict[str, Any] = {}
    for method in methods:
        entry: dict[str, Any] = {}
        for name, crossings in campaigns.items():
            found = [c["estimates"][method] for c in crossings if method in c["estimates"]]
            if found:
                p = pool(found)
                entry[name] = {"f1": p.frequency, "std": p.std, "n": p.n_crossings,
                               "between_crossing_std": p.between_crossing_std,
                               "interval_90": list(p.interval(0.9))}
        if "first" in entry and "later" in entry:
            found = {n: [c["estimates"][method] for c in campaigns[n]
                         if method in c["estimates"]] for n in campaigns}
            comparison = compare_campaigns(found["first"], found["later"])
            entry["comparison"] = {"relative_drop": comparison.relative_drop,
                                   "p_value": comparison.p_value,
                                   "probability_of_drop": comparison.probability_of_drop}
        pooled[method] = entry
    with stages.stage("write", str(args.out)):
        rows: dict[str, list] = {"crossing": [], "campaign": []}
        files = []
        for number, crossings in enumerate(campaigns.values(), start=1):
            for crossing in crossings:
                files.append(crossing["file"])
                rows["crossing"].append(len(files))
                rows["campaign"].append(number)
                for method in methods:
                    e = crossing["estimates"].get(method)
                    values = ((e.f1, e.std[0], *e.interval[0], e.resolution) if e else
                              (math.nan,) * 5)
                    for key, value in zip(("f1", "std", "low", "high", "resolution"), values,
                                          strict=True):
                        rows.setdefault(f"{method}_{key}", []).append(float(value))
        io.write_csv(paths["estimates.csv"], rows, force=args.force,
                     comments=["bridge first frequency per crossing and estimator: <method>_f1, "
                               "_std, 90 % interval _low/_high, _resolution [Hz]; NaN: refused; "
                               "campaign 1 = FILES, 2 = --later"]
                     + [f"crossing {i + 1}: {f}" for i, f in enumerate(files)])
        plt = pyplot()
        _spectra_figure(plt, campaigns, paths["spectra.png"], args.force)
        _interval_figure(plt, campaigns, methods, pooled, paths["intervals.png"], args.force)
    return {
        "command": "driveby", "vehicle": args.vehicle, "speed": args.speed,
        "bridge_start": args.bridge_start, "bridge_span": args.bridge_span,
        "bridge": args.bridge, "methods": methods,
        "crossings": [{"campaign": name, "file": c["file"],
                       "estimates": {m: {"f1": e.f1, "std": float(e.std[0]),
                                         "interval_90": [float(v) for v in e.interval[0]],
                                         "resolution": e.resolution, "notes": list(e.notes)}
                                     for m, e in c["estimates"].items()},
                       "refused": c["refused"]}
                      for name, crossings in campaigns.items() for c in crossings],
        "pooled": pooled, "times": dict(stages.times), "vbi_version": vbi.__version__,
    }


def _spectra_figure(plt, campaigns, path: Path, force: bool) -> None:
    """Spectrum of each spectral estimator of the first crossing, peaks and bands marked."""
    first = (campaigns["first"] or campaigns["later"])[0]
    spectral = {m: e for m, e in first["estimates"].items() if e.spectrum is not None}
    figure, axes = plt.subplots(max(len(spectral), 1), 1, figsize=(7, 2.2 * max(len(spectral),
                                                                                  1)),
                                squeeze=False)
    for ax, (method, estimate) in zip(axes[:, 0], spectral.items(), strict=False):
        frequency, power = estimate.spectrum
        top = min(frequency[-1], 30.0)
        keep = frequency <= top
        ax.semilogy(frequency[keep], power[keep], lw=0.8)
        for f, (low, high) in zip(estimate.frequencies, estimate.interval, strict=True):
            ax.axvspan(low, high, color="C1", alpha=0.3)
            ax.axvline(f, color="C1", lw=1.0)
        for name, style in (("driving", ":"), ("shifted", "--"), ("vehicle", "-.")):
            for f in estimate.marks.get(name, ()):
                ax.axvline(f, color="0.4", ls=style, lw=0.8)
        ax.set_ylabel(method)
    axes[-1, 0].set_xlabel("frequency [Hz]  (band: estimate; dotted v/(2L), dashed f ± v/(2L), "
                           "dash-dot vehicle)")
    save(plt, figure, path, force)


def _interval_figure(plt, campaigns, methods, pooled, path: Path, force: bool) -> None:
    """90 % interval per crossing and estimator, with the pooled value per campaign."""
    figure, ax = plt.subplots(figsize=(7, 3.5))
    row = 0
    for crossings in campaigns.values():
        for crossing in crossings:
            for k, method in enumerate(methods):
                e = crossing["estimates"].get(method)
                if e is None:
                    continue
                y = row + 0.15 * k
                ax.plot(e.interval[0], [y, y], color=f"C{k}", lw=2,
                        label=method if row == 0 else None)
                ax.plot(e.f1, y, "o", color=f"C{k}", ms=3)
            row += 1
    for k, method in enumerate(methods):
        for name, style in (("first", "-"), ("later", "--")):
            if name in pooled.get(method, {}):
                ax.axvline(pooled[method][name]["f1"], color=f"C{k}", ls=style, lw=0.8)
    ax.set_xlabel("bridge first frequency [Hz] (lines: pooled; dashed: later campaign)")
    ax.set_ylabel("crossing")
    ax.legend(fontsize=7)
    save(plt, figure, path, force)


def print_driveby(summary: dict[str, Any], total: float, out: Path) -> None:
    """Print the pooled estimates per estimator and campaign."""
    print(f"vbi driveby: {len(summary['crossings'])} crossing(s) in {total:.1f} s -> {out}")
    for method, entry in summary["pooled"].items():
        parts = [f"{name} {v['f1']:.4f} ± {v['std']:.4f} Hz (n={v['n']})"
                 for name, v in entry.items() if name in ("first", "later")]
        if "comparison" in entry:
            c = entry["comparison"]
            parts.append(f"drop {100 * c['relative_drop']:.2f} %, p = {c['p_value']:.3g}")
        print(f"  {method:9s} " + ("; ".join(parts) if parts else "refused on every crossing"))
