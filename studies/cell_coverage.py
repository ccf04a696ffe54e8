"""Per-cell band coverage with its sampling uncertainty (issue 16's per-cell band targets).

Reads the ``runs.csv`` of ``vbi study uncertainty`` and prints, per variant and cell (bridge,
road class, speed), the mean over the cell's crossings of the share of samples inside the
nominal 95 % bands (``<variant>_coverage_force``, ``<variant>_coverage_profile``) with a 95 %
interval of that mean over crossings (Student's t on the crossings' shares: the samples of
one crossing are not independent, the crossings are), and the verdict against the target
90–98 %: ``met`` (the interval inside it), ``missed`` (the interval outside it) or
``undecided`` (the interval overlaps a bound: the cell's crossings do not decide). A profile
band is nearly all or nothing on a crossing (its error is a few long waves), so ten crossings
a cell leave wide intervals.

Usage: ``python studies/cell_coverage.py STUDY_OUT/uncertainty/runs.csv [VARIANT ...]``
(default variants: every one with profile coverage in the file).
"""

from __future__ import annotations

import collections
import sys
from pathlib import Path

import numpy as np
import scipy.stats

sys.path.insert(0, str(Path(__file__).resolve().parent))
from iri_calibration import runs_and_variants  # noqa: E402  (the sibling study's)

#: The target of issue 16 for nominal 95 % bands, per cell [-].
TARGET = (0.90, 0.98)


def interval(shares: np.ndarray) -> tuple[float, float, float]:
    """Mean and the 95 % Student-t interval of the mean of ``shares`` [-], the interval
    clipped to [0, 1] (a coverage)."""
    mean = float(shares.mean())
    if shares.size < 2:
        return mean, float("nan"), float("nan")
    half = float(scipy.stats.t.ppf(0.975, shares.size - 1) * shares.std(ddof=1)
                 / np.sqrt(shares.size))
    return mean, max(mean - half, 0.0), min(mean + half, 1.0)


def verdict(low: float, high: float) -> str:
    """``met``, ``missed`` or ``undecided`` for an interval against :data:`TARGET`."""
    if TARGET[0] <= low and high <= TARGET[1]:
        return "met"
    if high < TARGET[0] or low > TARGET[1]:
        return "missed"
    return "undecided"


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__)
        return 2
    rows, variants = runs_and_variants(argv, "_coverage_profile")
    cells: dict[tuple[str, str, float], list[dict[str, str]]] = collections.defaultdict(list)
    for row in rows:
        cells[row["bridge"], row["road_class"], float(row["speed"])].append(row)
    print("variant | band | cell | crossings | mean coverage (95 % interval) | verdict")
    for variant in variants:
        for band in ("force", "profile"):
            counts: collections.Counter[str] = collections.Counter()
            for cell in sorted(cells):
                shares = np.array([float(r[f"{variant}_coverage_{band}"]) for r in cells[cell]
                                   if r.get(f"{variant}_coverage_{band}", "") not in ("",
                                                                                     "nan")])
                if not shares.size:
                    continue
                mean, low, high = interval(shares)
                counts[verdict(low, high)] += 1
                print(f"{variant} | {band} | {cell[0]} {cell[1]} {cell[2]:g} m/s | "
                      f"{shares.size} | {100 * mean:.1f} % ({100 * low:.1f}–{100 * high:.1f} %)"
                      f" | {verdict(low, high)}")
            print(f"{variant} | {band} | cells: " + ", ".join(
                f"{counts[key]} {key}" for key in ("met", "undecided", "missed")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
