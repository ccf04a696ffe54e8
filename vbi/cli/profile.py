"""``vbi profile FILE``: IRI, PSD and ISO 8608 class of a road profile file."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

import vbi
from vbi import io, records
from vbi.cli.common import metric, profile_summary, segments_json
from vbi.cli.figures import pyplot, save
from vbi.cli.options import SEGMENT_LENGTH, add_outputs, add_verbosity, positive, text_option
from vbi.cli.progress import Stages
from vbi.cli.report import print_profiles


def add_parser(commands: argparse._SubParsersAction) -> None:
    """Add the ``profile`` subcommand to ``commands``."""
    profile = commands.add_parser(
        "profile", help="IRI, PSD and ISO 8608 class of a road profile file",
        description="Analyse a road profile: overall IRI and IRI per segment (ASTM E1926), "
                    "displacement PSD with the ISO 8608 class limits, and the ISO class.")
    add_verbosity(profile)
    profile.add_argument("file", type=Path, metavar="FILE",
                         help="profile: .csv (or .txt) with columns x [m] and z [m], or .npz "
                              "with arrays x and z")
    profile.add_argument("--x-column", type=text_option, default="x", metavar="NAME",
                         help="name of the distance column [m] (default: x)")
    profile.add_argument("--z-column", type=text_option, default="z", metavar="NAME",
                         help="name of the height column [m] (default: z)")
    profile.add_argument("--delimiter", type=text_option, default=",", metavar="CHAR",
                         help="CSV field separator (default: ',')")
    profile.add_argument("--raw", action="store_true",
                         help="plot the profile as it is in the file, not relative to its chord "
                              "between its ends")
    profile.add_argument("--segment-length", type=positive, default=SEGMENT_LENGTH,
                         metavar="L",
                         help=f"length of the IRI segments [m] (default: {SEGMENT_LENGTH:g})")
    add_outputs(profile, "vbi-profile")
    profile.set_defaults(handler=command_profile)


def command_profile(args: argparse.Namespace, stages: Stages) -> dict[str, Any]:
    """``vbi profile FILE``: IRI, PSD and ISO class of a profile."""
    paths = args.outputs.plan(("summary.json", "iri_segments.csv", "psd.csv", "profile.png"))
    delimiter = "\t" if args.delimiter == "\\t" else args.delimiter
    with stages.stage("read", str(args.file)):
        profile = io.read_profile(args.file, x_column=args.x_column, z_column=args.z_column,
                                  delimiter=delimiter)
        records.check_profile_units(profile.x, profile.z, repr(str(args.file)))
    with stages.stage("metrics"):
        result = profile_summary(profile, args.segment_length)
        spectrum, why_psd = metric(vbi.psd, profile)
    with stages.stage("write", str(args.out)):
        plt = pyplot()
        segments = result["segments"]
        io.write_csv(paths["iri_segments.csv"],
                     {"start": [] if segments is None else segments.starts,
                      "end": [] if segments is None else segments.ends,
                      "iri": [] if segments is None else segments.values},
                     comments=[f"IRI [m/km] per {args.segment_length:g} m segment "
                               f"[start, end) [m] of {args.file}"], force=args.force)
        io.write_csv(paths["psd.csv"],
                     {"n": [] if spectrum is None else spectrum.n,
                      "G_d": [] if spectrum is None else spectrum.G_d},
                     comments=["one-sided displacement PSD G_d [m³] against spatial frequency "
                               "n [cycle/m] (Welch, Hann, linear detrend)"], force=args.force)
        from vbi.plotting import plot_iri_segments, plot_profiles, plot_psd

        figure, axes = plt.subplots(3 if segments is not None else 2, 1, figsize=(8, 10))
        label = profile.name or "profile"
        if args.raw:
            plot_profiles([profile], [label], ax=axes[0])
            axes[0].set_title("as in the file (raw)", fontsize=9)
        else:  # vbi's one drift reference (Profile.drift_corrected)
            plot_profiles([profile.drift_corrected()], [label], ax=axes[0])
            axes[0].set_title("relative to its chord between its ends (--raw: as in the file)",
                              fontsize=9)
        if spectrum is not None:
            plot_psd([profile], [profile.name or "profile"], ax=axes[1])
        if segments is not None:
            plot_iri_segments(segments, ax=axes[2])
        save(plt, figure, paths["profile.png"], args.force)
    return {"command": "profile", "file": str(args.file), "n_samples": len(profile),
            "spacing": profile.spacing, "segment_length": args.segment_length,
            "psd_note": why_psd,
            "profiles": [{**result, "segments": segments_json(segments)}],
            "times": dict(stages.times), "vbi_version": vbi.__version__}


def print_profile(summary: dict[str, Any], total: float, out: Path) -> None:
    """Print the input and the profile summary of ``vbi profile``."""
    print(f"vbi profile: {summary['file']}, {summary['n_samples']} samples")
    print_profiles(summary["profiles"], "")
    print(f"time: {total:.2f} s; outputs in {out}{os.sep}")
