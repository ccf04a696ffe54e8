"""GPS and odometer round trip of ``vbi identify`` (issue 15), with figures printed.

A constant-speed crossing (half-car, span25, class C road, seed 4, 100 m approach, 20 m/s,
1000 Hz, 20 dB) is written as a logger would: accelerations at 1000 Hz, a GPS track at 1 Hz
(latitude / longitude of the rear axle along a straight road heading north from 47.37° N,
8.54° E, white noise of ``--gps-noise`` m on each of east and north) and an odometer at 10 Hz
(white noise of 0.01 m). It is identified three times with ``vbi identify``: with the true
``--speed``, with ``--gps-columns`` and with ``--distance-column``. Printed: the mean speed
each found against the true 20 m/s, and the IRI of each axle's identified profile against the
constant-speed identification's. The issue asks for a braking vehicle; that awaits the
variable-speed scenario (another helper), so the speed here is constant.

The lat/lon of the track are made with the WGS84 radii of curvature at 47.37° (dφ = ds / M,
dλ = de / (N cos φ)); ``vbi.track.distance_from_gps`` is checked against the exact meridian
arc in tests/test_track.py.

    python benchmarks/gps_round_trip.py [--gps-noise 2.0] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
from pathlib import Path

import numpy as np

import vbi
from vbi import cli, track

SPEED = 20.0
LATITUDE, LONGITUDE = 47.37, 8.54


def write_record(folder: Path, gps_noise: float, seed: int = 11) -> Path:
    """The logger file of the crossing: time, body1, body2, lat, lon (1 Hz), odometer (10 Hz)."""
    result = vbi.Crossing.from_names("halfcar", "span25", road_class="C", seed=4, speed=SPEED,
                                     approach_length=100.0).run()
    m = result.measurement
    rng = np.random.default_rng(seed)
    time = m.time
    travelled = SPEED * time
    meridian, normal = track._radii(math.radians(LATITUDE))
    parallel = normal * math.cos(math.radians(LATITUDE))  # radius of the parallel [m]
    rows = []
    for k, t in enumerate(time):
        lat = lon = odometer = ""
        if k % 1000 == 0:  # 1 Hz GPS fix
            north = travelled[k] + gps_noise * rng.standard_normal()
            east = gps_noise * rng.standard_normal()
            lat = f"{LATITUDE + math.degrees(north / meridian):.9f}"
            lon = f"{LONGITUDE + math.degrees(east / parallel):.9f}"
        if k % 100 == 0:  # 10 Hz odometer
            odometer = f"{travelled[k] + 0.01 * rng.standard_normal():.4f}"
        rows.append(f"{t:.6f},{m.signals[k, 0]:.9g},{m.signals[k, 1]:.9g},{lat},{lon},{odometer}")
    path = folder / "logger.csv"
    path.write_text("time,body1,body2,lat,lon,odometer\n" + "\n".join(rows) + "\n")
    return path


def identify(record: Path, out: Path, *options: str) -> dict:
    status = cli.main(["identify", str(record), "--vehicle", "halfcar", "--quiet", "--out",
                       str(out), *options])
    if status != 0:
        raise SystemExit(f"vbi identify {' '.join(options)} exited {status}")
    return json.loads((out / "summary.json").read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gps-noise", type=float, default=2.0, help="GPS noise [m] (default 2)")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    folder = args.out or Path(tempfile.mkdtemp(prefix="vbi-gps-"))
    folder.mkdir(parents=True, exist_ok=True)
    record = write_record(folder, args.gps_noise)
    reference = identify(record, folder / "speed", "--speed", str(SPEED))
    print(f"record: {record} ({reference['n_samples']} samples), GPS noise {args.gps_noise:g} m")
    print("source          mean speed [m/s]  speed error [%]  IRI axle 1 [m/km]  IRI axle 2 "
          "[m/km]  IRI error vs --speed [%]")
    for label, options in (("--speed", ["--speed", str(SPEED)]),
                           ("GPS 1 Hz", ["--gps-columns", "lat", "lon"]),
                           ("odometer 10 Hz", ["--distance-column", "odometer"])):
        summary = identify(record, folder / label.split()[0].strip("-"), *options, "--force")
        iri = [axle["iri"] for axle in summary["axles"]]
        errors = [100.0 * (value / ref["iri"] - 1.0)
                  for value, ref in zip(iri, reference["axles"], strict=True)]
        print(f"{label:<15} {summary['speed']:16.4f}  {100 * (summary['speed'] / SPEED - 1):15.3f}"
              f"  {iri[0]:17.3f}  {iri[1]:17.3f}  {errors[0]:+.2f}, {errors[1]:+.2f}")


if __name__ == "__main__":
    main()
