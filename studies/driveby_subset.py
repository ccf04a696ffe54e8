"""A subset of the ``driveby`` study's grid (issue 14) that runs in minutes, not days.

Prints the Markdown tables of :func:`vbi.study.driveby.driveby_report` for span25, classes
A and B, 10 and 20 m/s, the half-car, seeds 0..N-1, healthy and with a 10 % global stiffness
loss. Usage: ``python studies/driveby_subset.py [N_SEEDS]`` (default 3).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from vbi.study.driveby import DriveByCase, compute_driveby, driveby_report


def main(n_seeds: int = 3) -> None:
    cases = [DriveByCase(bridge="span25", road_class=c, speed=v, seed=s, stiffness_loss=loss)
             for c in "AB" for v in (10.0, 20.0) for loss in (0.0, 0.1) for s in range(n_seeds)]
    started = time.perf_counter()
    results = {case: compute_driveby(case) for case in cases}
    elapsed = time.perf_counter() - started
    with tempfile.TemporaryDirectory() as folder:
        print(driveby_report(results, Path(folder), quick=False))
    print(f"\n{len(cases)} crossings in {elapsed:.0f} s")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
