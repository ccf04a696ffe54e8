"""Per-cell band coverage on more crossings than the uncertainty study's ten.

With ten crossings a cell the study's per-cell targets are mostly undecidable (a profile band
is nearly all or nothing on a crossing: ``studies/cell_coverage.py``). This runs ``--crossings``
crossings in each of a few cells (the study's own seeds first: crossing ``k`` of a cell is
:func:`vbi.study.uncertainty.crossing_case`'s, the study's for ``k < 10``), identifies each
with ``--variants`` (default the Matérn-3/2 prior, the default, and the shared road; 200 posterior
draws each), and prints per cell and variant the mean force- and profile-band coverage with
a 95 % Student-t interval over the crossings and the verdict against 90–98 %
(:func:`cell_coverage.verdict`), and the 90 % IRI intervals' coverage with its Wilson 95 %
interval against 85–95 %.

Usage: ``python studies/cell_coverage_deep.py [--cells span25:A:22,span35:E:22]
[--crossings 40] [--variants matern,matern-shared] [--workers 2]`` (about 4 s of CPU a crossing
with both variants on the development machine).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from vbi.study.cases import UNCERTAINTY_VARIANTS
from vbi.study.executor import open_executor, run_cases
from vbi.study.uncertainty import crossing_case

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cell_coverage import interval, verdict  # noqa: E402  (the sibling studies')
from iri_calibration import wilson  # noqa: E402

#: Cells run by default: (bridge, class, speed [m/s]); the default prior's lowest and highest
#: profile-band cells of the full study, its middle one, and the sweep's ends on class A.
CELLS = "span25:A:22,span35:E:22,span15:B:22,span25:A:10,span25:A:30"
#: The target of issue 16 for 90 % IRI intervals [-].
IRI_TARGET = (0.85, 0.95)


def _parse_cells(text: str) -> list[tuple[int, str, float]]:
    cells = []
    for part in text.split(","):
        try:
            bridge, road_class, speed = part.split(":")
            span = int(bridge.removeprefix("span"))
            cells.append((span, road_class, float(speed)))
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"cells must be spanNN:CLASS:SPEED separated by commas, got {part!r}") from None
    return cells


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=_parse_cells, default=_parse_cells(CELLS),
                        help=f"cells spanNN:CLASS:SPEED, comma-separated (default {CELLS})")
    parser.add_argument("--crossings", type=int, default=40, help="crossings per cell")
    parser.add_argument("--variants", default="matern,matern-shared",
                        help="variants of the uncertainty study, comma-separated")
    parser.add_argument("--workers", type=int, default=2, help="processes")
    args = parser.parse_args(argv)
    variants = tuple(args.variants.split(","))
    unknown = [name for name in variants if name not in UNCERTAINTY_VARIANTS]
    if unknown or args.crossings < 2 or args.workers < 1:
        parser.error(f"--variants must be of {', '.join(UNCERTAINTY_VARIANTS)} (got "
                     f"{unknown}), --crossings >= 2, --workers >= 1")
    cases = [crossing_case(road_class, span, k, speed, variants=variants)
             for span, road_class, speed in args.cells for k in range(args.crossings)]
    with open_executor(workers=args.workers) as executor:
        results = run_cases(cases, executor)
    metrics = [results[case].metrics for case in cases]
    print("cell | variant | crossings | force bands (95 % interval) | profile bands "
          "(95 % interval) | 90 % IRI intervals (Wilson 95 %)")
    for c, (span, road_class, speed) in enumerate(args.cells):
        runs = metrics[c * args.crossings : (c + 1) * args.crossings]
        for name in variants:
            texts = []
            for band in ("force", "profile"):
                mean, low, high = interval(np.array([r[f"{name}_coverage_{band}"]
                                                     for r in runs]))
                texts.append(f"{100 * mean:.1f} % ({100 * low:.1f}–{100 * high:.1f} %, "
                             f"{verdict(low, high)})")
            held = sum(int(r[f"{name}_iri_covered"]) for r in runs)
            low, high = wilson(held, len(runs))
            iri = ("met" if IRI_TARGET[0] <= low and high <= IRI_TARGET[1] else "missed"
                   if high < IRI_TARGET[0] or low > IRI_TARGET[1] else "undecided")
            print(f"span{span} {road_class} {speed:g} m/s | {name} | {len(runs)} | "
                  f"{texts[0]} | {texts[1]} | {100 * held / len(runs):.0f} % "
                  f"({100 * low:.0f}–{100 * high:.0f} %, {iri})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
