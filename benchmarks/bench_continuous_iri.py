"""Wall time of the one-pass continuous IRI on 10 km at 0.05 m, and its scaling with length.

Issue 17: the continuous IRI over a base length (ProVAL's 7.62 m and 160.9 m) must come from
one golden-car run and one cumulative sum, not a golden-car run per window, so its cost grows
linearly with the profile length and does not depend on the base length. Printed:

* best and median time of ``vbi.continuous_iri`` for 1.25, 2.5, 5 and 10 km at 0.05 m (ISO
  8608 class C, seed 0) and both base lengths, the number of windows, the time per window, and
  the ratio of each time to the previous length's (2 for linear cost);
* on 10 km, the largest difference between the continuous IRI and ``vbi.iri_segments`` at
  the windows that coincide with its segments (issue 17 asks for 1e-10);
* for reference, the time of re-running ``vbi.iri`` on each window cut out on its own (what
  the one pass avoids) on a sample of windows, extrapolated to all windows, and the largest
  difference between the two values on that sample (the re-run re-initialises the golden car
  at each window's start, so the two differ by the initial transient: not an error of either).

    python benchmarks/bench_continuous_iri.py [--repeats N]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
from _timing import best_and_median

import vbi

SPACING = 0.05  # [m]
LENGTHS = (1250.0, 2500.0, 5000.0, 10000.0)  # [m]
BASES = (7.62, 160.9)  # [m]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats")
    args = parser.parse_args(argv)
    print(f"python {platform.python_version()}, numpy {np.__version__}, "
          f"{platform.machine()}, spacing {SPACING} m, ISO 8608 class C (seed 0)")
    profiles = {length: vbi.iso8608_profile("C", length, seed=0, spacing=SPACING,
                                            band=(0.01, 5.0)) for length in LENGTHS}
    vbi.continuous_iri(profiles[LENGTHS[0]], BASES[0])  # warm up (imports, caches)
    print(f"{'length [m]':>10} {'base [m]':>8} {'windows':>8} {'best [s]':>9} "
          f"{'median [s]':>10} {'per window [us]':>15} {'x previous':>10}")
    for base in BASES:
        previous = None
        for length in LENGTHS:
            profile = profiles[length]
            best, median = best_and_median(lambda p=profile, b=base: vbi.continuous_iri(p, b),
                                  args.repeats)
            windows = len(vbi.continuous_iri(profile, base))
            ratio = "" if previous is None else f"{best / previous:.2f}"
            print(f"{length:10.0f} {base:8.2f} {windows:8d} {best:9.3f} {median:10.3f} "
                  f"{1e6 * best / windows:15.2f} {ratio:>10}")
            previous = best
    # Exactness on the longest profile: windows that coincide with iri_segments' segments
    # (160.9 m is 3218 spacings, so every segment start is a window start).
    profile = profiles[LENGTHS[-1]]
    for base in BASES:
        continuous = vbi.continuous_iri(profile, base)
        segments = vbi.iri_segments(profile, base)
        index = np.round((segments.starts - profile.start) / SPACING).astype(int)
        aligned = np.abs(continuous.starts[index] - segments.starts) < 1e-9
        difference = np.abs(continuous.values[index] - segments.values)[aligned]
        print(f"continuous IRI over {base:g} m against vbi.iri_segments on {LENGTHS[-1]:.0f} m: "
              f"{int(aligned.sum())} aligned windows, largest difference "
              f"{difference.max() if difference.size else float('nan'):.2e} m/km")
    # What the one pass avoids: vbi.iri on every window cut out on its own (160.9 m windows,
    # long enough for the 11 m initialisation), timed on a sample and extrapolated.
    profile = profiles[LENGTHS[-1]]
    base = BASES[1]
    continuous = vbi.continuous_iri(profile, base)
    sample = np.linspace(0, len(continuous) - 1, 200).astype(int)
    start = time.perf_counter()
    rerun = np.array([vbi.iri(profile.segment(continuous.starts[i], continuous.ends[i]))
                      for i in sample])
    per_window = (time.perf_counter() - start) / sample.size
    difference = np.abs(rerun - continuous.values[sample])
    print(f"re-running vbi.iri per {base:g} m window on {LENGTHS[-1]:.0f} m: "
          f"{1e3 * per_window:.2f} ms per window, about {per_window * len(continuous):.0f} s "
          f"for all {len(continuous)} windows")
    print(f"one pass against per-window re-runs on {sample.size} windows: largest difference "
          f"{difference.max():.3f} m/km ({100 * np.max(difference / rerun):.2f} %), median "
          f"{np.median(difference):.4f} m/km (the initial transient of each re-run)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
