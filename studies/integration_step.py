"""How much of the uncertainty study's misfit is the Wilson-θ step of its data (issue 16).

The identification models the continuous half-car, discretised exactly; the simulated data
come from Wilson-θ (θ = 1.421). At one step per 1 ms sample the integrator's own error (period
elongation and damping near the wheel-hop modes) is part of the data. This script scores the
same crossings of the uncertainty study with the default Matérn-3/2 prior (200 draws) on data
simulated with ``--substeps`` steps per sample (default 1, 10 and 40: 1, 0.1 and 0.025 ms),
the outputs being the same 1000 Hz samples, and prints per crossing and per step the force
RMSE, the signed IRI error, the force and profile band coverage and ``z = (IRI_true −
middle) / (half-width / 1.645)`` of the 90 % IRI interval, then the means per group.

    python studies/integration_step.py [--seeds 5] [--substeps 1,10,40]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from vbi.study.cases import compute
from vbi.study.uncertainty import CHECK_GROUPS, crossing_case

_METRICS = ("force_rmse", "iri_error", "coverage_force", "coverage_profile")


def _z(metrics: dict[str, float]) -> float:
    low, high = metrics["matern_iri_lower"], metrics["matern_iri_upper"]
    return (metrics["iri_true"] - 0.5 * (low + high)) / (0.5 * (high - low) / 1.645)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="crossings per group (default 5)")
    parser.add_argument("--substeps", default="1,10,40",
                        help="comma-separated Wilson-θ steps per sample (default 1,10,40)")
    args = parser.parse_args(argv)
    try:
        steps = [int(s) for s in args.substeps.split(",")]
    except ValueError:
        parser.error(f"--substeps must be comma-separated integers, got {args.substeps!r}")
    if args.seeds < 1 or not steps or min(steps) < 1:
        parser.error(f"--seeds and every --substeps must be >= 1, got {args.seeds}, {steps}")
    print("speed class span seed substeps | force RMSE [%] | IRI error [%] | cov F | cov w | z")
    table: dict[tuple, list[list[float]]] = {}
    started = time.perf_counter()
    for speed, road_class, span in CHECK_GROUPS:
        for k in range(args.seeds):
            for substeps in steps:
                case = crossing_case(road_class, span, k, speed, variants=("matern",),
                                     substeps=substeps)
                metrics = compute(case).metrics
                row = [metrics[f"matern_{name}"] for name in _METRICS] + [_z(metrics)]
                table.setdefault((speed, road_class, span, substeps), []).append(row)
                print(f"{speed:4.0f} {road_class} {span} {k} {substeps:3d} | {row[0]:.3f} | "
                      f"{row[1]:+.3f} | {row[2]:.3f} | {row[3]:.3f} | {row[4]:+.2f}", flush=True)
    print(f"\nmeans over {args.seeds} crossings ({time.perf_counter() - started:.0f} s wall):")
    print("speed class span substeps | force RMSE [%] | IRI error [%] | cov F | cov w | z")
    for (speed, road_class, span, substeps), rows in table.items():
        m = np.mean(rows, axis=0)
        print(f"{speed:4.0f} {road_class} {span} {substeps:3d} | {m[0]:.3f} | {m[1]:+.3f} | "
              f"{m[2]:.3f} | {m[3]:.3f} | {m[4]:+.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
