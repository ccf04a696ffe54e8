"""The shared-road prior at a varying speed: delays from the axle positions (issue 16).

A braking or accelerating vehicle's rear wheel reaches the front wheel's place after a delay
that changes along the record. The shared-road prior (:mod:`vbi.identification.shared_road`)
takes each sample's delay from the record's axle positions; until session 13 it took the delay
of the first sample's speed for the whole record. For each ``--accelerations`` value [m/s²]
and ``--seeds`` crossings (half-car, span 25, ISO class C, 100 m approach, 22 m/s at the
start, Wilson-θ data, SNR 20 dB), the script prints the force RMSE of each axle (% of the peak
dynamic force, Table 4's measure) and the IRI error of each wheel on the approach (%) for:
the shared road with the positions' delays (``lam="matern-shared-ml"``), the same with the
first sample's speed for the whole record (the previous behaviour, reproduced by building the
model without the positions), and the independent Matérn-3/2 prior (``lam="matern-ml"``).

    python studies/varying_speed.py [--accelerations 0.5 -1.0] [--seeds 2]
"""

from __future__ import annotations

import argparse
from unittest import mock

import numpy as np

import vbi
from vbi.identification import shared_road


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--accelerations", type=float, nargs="+", default=[0.5, -1.0],
                        help="accelerations [m/s²] from 22 m/s (default 0.5 -1.0)")
    parser.add_argument("--seeds", type=int, default=2, help="crossings per acceleration")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}")
    build = shared_road.shared_road_model

    def first_speed(*arguments, positions=None, **options):
        return build(*arguments, **options)  # the delays of the first sample's speed

    variants = (("shared road, positions' delays", "matern-shared-ml", False),
                ("shared road, first speed's delays", "matern-shared-ml", True),
                ("Matérn-3/2, independent wheels", "matern-ml", False))
    print("acceleration [m/s²], seed, variant: force RMSE per axle [%]; IRI error per wheel [%]")
    for acceleration in args.accelerations:
        for seed in range(args.seeds):
            scenario = vbi.Scenario.from_names("halfcar", "span25", road_class="C", seed=seed,
                                               acceleration=acceleration)
            for label, lam, constant in variants:
                crossing = vbi.Crossing(scenario=scenario, snr_db=20.0, noise_seed=100 + seed,
                                        identification={"lam": lam})
                with mock.patch.object(shared_road, "shared_road_model",
                                       first_speed if constant else build):
                    scores = crossing.run().scores()
                iri_error = 100.0 * (scores.iri_identified - scores.iri_true) / scores.iri_true
                print(f"{acceleration:+5.2f}  {seed}  {label:34s} "
                      f"{np.array2string(scores.force_rmse_percent, precision=2)}; "
                      f"{np.array2string(iri_error, precision=2)}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
