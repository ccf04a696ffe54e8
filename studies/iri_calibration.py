"""Where the 90 % IRI intervals miss: the interval's middle (bias) against its width (issue 16).

Reads the ``runs.csv`` of ``vbi study uncertainty`` (its ``<variant>_iri_lower``,
``<variant>_iri_upper`` and ``iri_true`` columns) and prints, for the Table 4 grid (22 m/s) and
the speed sweep, per variant with IRI intervals:

- the coverage of the 90 % intervals;
- ``z = (IRI_true − middle) / (half-width / 1.645)``, the truth's distance from the interval's
  middle in the interval's own σ: calibrated Gaussian intervals give mean 0 and sd 1, so the
  mean measures the bias of the middle and the sd the width;
- the coverage the intervals would have with their middle unbiased (``|z − mean z| ≤ 1.645``);
- the Wilson 95 % interval of the coverage (each crossing covered or not, independent): where
  it overlaps the target 85–95 %, the crossings do not tell a miss from a hit.

Usage: ``python studies/iri_calibration.py STUDY_OUT/uncertainty/runs.csv [VARIANT ...]``
(default variants: every one with IRI intervals in the file).
"""

from __future__ import annotations

import csv
import sys

import numpy as np

#: The grid's speed [m/s] (the rest of the rows are the speed sweep).
GRID_SPEED = 22.0
#: z of the 90 % two-sided normal interval.
Z90 = 1.645
#: z of the 95 % two-sided normal interval (the Wilson interval of a coverage).
Z95 = 1.959964


def wilson(hits: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval [-] of a proportion ``hits / n`` (Wilson 1927, J. Am. Stat.
    Assoc. 22: 209–212)."""
    if n == 0:
        return float("nan"), float("nan")
    p = hits / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return float(centre - half), float(centre + half)


def calibration(rows: list[dict[str, str]], variant: str) -> tuple[int, float, float, float, float]:
    """Crossings, coverage [-], mean z, sd z and the coverage with an unbiased middle [-]."""
    rows = [r for r in rows if r.get(f"{variant}_iri_lower", "") not in ("", "nan")]
    true, low, high = (np.array([float(r[k]) for r in rows])
                       for k in ("iri_true", f"{variant}_iri_lower", f"{variant}_iri_upper"))
    middle, half = 0.5 * (low + high), 0.5 * (high - low)
    z = (true - middle) / (half / Z90)
    return (len(rows), float(np.mean(np.abs(z) <= Z90)), float(z.mean()),
            float(z.std(ddof=1)), float(np.mean(np.abs(z - z.mean()) <= Z90)))


def runs_and_variants(argv: list[str], suffix: str
                      ) -> tuple[list[dict[str, str]], list[str]]:
    """The rows of the ``runs.csv`` at ``argv[0]`` and the variants to report: ``argv[1:]``,
    or every variant with a column ``<variant><suffix>``."""
    with open(argv[0], newline="", encoding="utf-8") as stream:
        rows = list(csv.DictReader(stream))
    return rows, argv[1:] or sorted(k[: -len(suffix)] for k in rows[0] if k.endswith(suffix))


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__)
        return 2
    rows, variants = runs_and_variants(argv, "_iri_lower")
    print("variant | part | crossings | 90 % coverage (Wilson 95 %) | mean z | sd z | "
          "coverage, middle unbiased")
    for variant in variants:
        for label, grid in (("grid", True), ("sweep", False)):
            part = [r for r in rows if (float(r["speed"]) == GRID_SPEED) == grid]
            n, cover, mean, sd, unbiased = calibration(part, variant)
            low, high = wilson(round(cover * n), n)
            print(f"{variant} | {label} | {n} | {100 * cover:.0f} % ({100 * low:.0f}–"
                  f"{100 * high:.0f} %) | {mean:+.2f} | {sd:.2f} | {100 * unbiased:.0f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
