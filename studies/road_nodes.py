"""The shared road's delay line: a node at every sample, or nodes a stride apart (issue 16).

The shared-road prior holds the leading wheel's road on a delay line. With a node at every
sample the line is ``τ / h`` entries long (216 for the half-car at 22 m/s and 1 kHz) and its
filter costs ``O(n²)`` a step in the state's length ``n``; with nodes a stride of samples
apart (:data:`vbi.identification.shared_road.NODE_SPACING`) the line is shorter by that
factor and the relations interpolate between nodes, with an interpolation noise ``ε``. This
script identifies crossings of the uncertainty study (its cells and seeds, 200 draws) with
each configuration ``SPACING:EPS`` (node spacing [m], 0 for a node a sample; ``ε`` [m] at
that spacing, ``default`` for the package's) and prints per configuration the mean force
RMSE, IRI error, band coverages, the IRI intervals' calibration and the mean identification
time, and in how many crossings each configuration's force RMSE is below the first's.

    python studies/road_nodes.py [--seeds 3] [--cells A:15 C:25 ...]
        [--configs 0:default 0.1:default 0.1:1e-4]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from unittest import mock

from vbi.identification import shared_road
from vbi.study import cases
from vbi.study.uncertainty import crossing_case

sys.path.insert(0, str(Path(__file__).resolve().parent))
from channel_weights import CELLS, lower, summary  # noqa: E402  (the sibling study's)

VARIANT = "matern-shared"


def _configuration(text: str) -> tuple[float, float | None]:
    spacing, _, eps = text.partition(":")
    return float(spacing), (None if eps in ("", "default") else float(eps))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3, help="crossings per cell (default 3)")
    parser.add_argument("--cells", nargs="+", default=list(CELLS), help="CLASS:SPAN cells")
    parser.add_argument("--configs", nargs="+", default=["0:default", "0.1:default"],
                        help="SPACING:EPS configurations (node spacing [m], eps [m] or default)")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}")
    try:
        configurations = [_configuration(text) for text in args.configs]
    except ValueError:
        parser.error(f"--configs must be SPACING:EPS numbers (or EPS 'default'), got "
                     f"{args.configs}")
    results: dict[str, list[dict[str, float]]] = {}
    for text, (spacing, eps) in zip(args.configs, configurations, strict=True):
        noise = shared_road._interpolation_std if eps is None else (lambda *_, e=eps: e)
        rows = []
        with (mock.patch.object(shared_road, "NODE_SPACING", spacing),
              mock.patch.object(shared_road, "_interpolation_std", noise)):
            for cell in args.cells:
                road_class, span = cell.split(":")
                for index in range(args.seeds):
                    case = crossing_case(road_class, int(span), index, variants=(VARIANT,))
                    rows.append(cases._uncertainty(case).metrics)
        results[text] = rows
        print(f"{text:14s} {summary(rows, VARIANT)}", flush=True)
    for text in args.configs[1:]:
        print(f"{text}: {lower(results[text], results[args.configs[0]], VARIANT)} "
              f"{args.configs[0]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
