"""One noise variance for every channel, or each channel its own (issue 16).

The latent-force priors take the noise of every accelerometer as one variance σ². The study's
noise is 20 dB below each channel's own power, so the two body channels' noise variances differ
(fourfold on the default crossing: noise standard deviations 0.024 and 0.048 m/s², its
``Measurement.noise_std``; more on rougher roads). This script identifies crossings
of the uncertainty study (its cells and seeds; ``--variant``: the Matérn-3/2 prior or the shared
road, 200 draws) three ways: as the
package does (one σ²); with each channel scaled by the inverse of its true noise standard
deviation (the record's ``noise_std``) before the identification, the observation rows scaled
alike, so that one σ² is right (``oracle``); and with each channel's noise standard deviation
estimated from its second differences, ``Var(Δ²e) = 6 σ²`` for white noise (``estimated``).
It prints per way the mean force RMSE, IRI error, band coverages and the IRI intervals'
calibration (z of the truth in the 90 % interval's own σ), and in how many crossings each
weighting lowers the force RMSE. The shared road's own weighting (its default since session
13, :data:`vbi.identification.shared_road.WEIGH_CHANNELS`) is switched off here, so that the
three ways are the script's.

    python studies/channel_weights.py [--variant matern] [--seeds 3] [--cells A:15 C:15 ...]
"""

from __future__ import annotations

import argparse
import dataclasses
from unittest import mock

import numpy as np

from vbi.identification import orchestrator
from vbi.study import cases
from vbi.study.uncertainty import crossing_case

#: Cells ``CLASS:SPAN`` of the Table 4 grid run by default.
CELLS = ("A:15", "C:15", "E:15", "A:25", "B:25", "C:25", "D:25", "E:25", "A:35", "C:35", "E:35")
#: ``Φ⁻¹(0.95)``: the 90 % interval's half-width in standard deviations.
Z_INTERVAL = 1.6448536269514722


def _weights(measurement, way: str) -> np.ndarray:
    """Scale of each channel (geometric mean 1): 1 / its noise standard deviation."""
    if way == "oracle":
        std = np.asarray(measurement.noise_std, dtype=float)
    else:
        std = np.sqrt(np.var(np.diff(measurement.signals, 2, axis=0), axis=0) / 6.0)
    weights = 1.0 / std
    return weights / np.exp(np.mean(np.log(weights)))


def _weighted(identify, build, way: str):
    """``vbi.identify`` on the record and the sensors' observation rows scaled by
    :func:`_weights` (the forces and profiles it returns are the same quantities)."""
    def run(measurement, vehicle, *arguments, **options):
        weights = _weights(measurement, way)

        def system(*args, **kwargs):
            space = build(*args, **kwargs)
            return dataclasses.replace(space, observation=space.observation * weights[:, None])

        scaled = dataclasses.replace(measurement, signals=measurement.signals * weights)
        with mock.patch.object(orchestrator, "vehicle_state_space", system):
            return identify(scaled, vehicle, *arguments, **options)
    return run


def summary(rows: list[dict[str, float]], variant: str) -> str:
    """One line of the uncertainty study's figures of ``variant`` over the crossings ``rows``
    (their ``metrics``): mean force RMSE, IRI error, band coverages, the 90 % IRI intervals'
    coverage and calibration (z of the truth in the interval's own σ), and the mean time."""
    value = {key: np.array([row[f"{variant}_{key}"] for row in rows])
             for key in ("force_rmse", "iri_error", "coverage_force", "coverage_profile",
                         "iri_covered", "iri_lower", "iri_upper", "time")}
    truth = np.array([row["iri_true"] for row in rows])
    middle = 0.5 * (value["iri_lower"] + value["iri_upper"])
    z = (truth - middle) / (0.5 * (value["iri_upper"] - value["iri_lower"]) / Z_INTERVAL)
    return (f"{len(rows)} crossings: force RMSE {value['force_rmse'].mean():.3f} %, "
            f"IRI error |{np.abs(value['iri_error']).mean():.3f}| "
            f"({value['iri_error'].mean():+.3f}) %, force bands "
            f"{100 * value['coverage_force'].mean():.1f} %, profile bands "
            f"{100 * value['coverage_profile'].mean():.1f} %, IRI intervals "
            f"{100 * value['iri_covered'].mean():.0f} % (z {z.mean():+.2f}, sd {z.std():.2f}), "
            f"time {value['time'].mean():.2f} s")


def lower(rows: list[dict[str, float]], reference: list[dict[str, float]], variant: str) -> str:
    """In how many of the same crossings ``rows`` have a lower force RMSE of ``variant`` than
    ``reference``, and the mean change."""
    key = f"{variant}_force_rmse"
    other = np.array([row[key] for row in rows])
    first = np.array([row[key] for row in reference])
    return (f"force RMSE lower in {(other < first).sum()} of {first.size} crossings (mean "
            f"change {np.mean(other - first):+.3f} points) than")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", default="matern", choices=("matern", "matern-shared"))
    parser.add_argument("--seeds", type=int, default=3, help="crossings per cell (default 3)")
    parser.add_argument("--cells", nargs="+", default=list(CELLS), help="CLASS:SPAN cells")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}")
    import vbi.identification
    from vbi.identification import shared_road

    identify, build = vbi.identification.identify, orchestrator.vehicle_state_space
    results: dict[str, list[dict[str, float]]] = {}
    for way in ("one variance", "oracle", "estimated"):
        replacement = identify if way == "one variance" else _weighted(identify, build, way)
        rows = []
        with (mock.patch.object(vbi.identification, "identify", replacement),
              mock.patch.object(shared_road, "WEIGH_CHANNELS", False)):
            for cell in args.cells:
                road_class, span = cell.split(":")
                for index in range(args.seeds):
                    case = crossing_case(road_class, int(span), index,
                                         variants=(args.variant,))
                    rows.append(cases._uncertainty(case).metrics)
        results[way] = rows
        print(f"{way:13s} {summary(rows, args.variant)}", flush=True)
    for way in ("oracle", "estimated"):
        print(f"{way}: {lower(results[way], results['one variance'], args.variant)} with one "
              "variance")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
