"""Wall time of identifications in threads against one thread, alternated in one process.

Default crossing (half-car, span25, ISO class A, 22 m/s, 1000 Hz, Wilson-θ data, SNR 20 dB).
Each alternation runs every rule once with one thread (``VBI_THREADS=1``) and once with
``--threads`` (the order swapped every other alternation), so that a machine whose speed drifts
(a shared host) loads both settings alike; the first two alternations are dropped (warm-up).
Prints, per rule and setting, the minimum, lower quartile and median wall time and the median
CPU time (``time.process_time``), and the ratio of the medians. The results themselves are
the same in both settings (``tests/test_parallel.py``).

    OPENBLAS_NUM_THREADS=1 VBI_NUMBA=1 python benchmarks/bench_threads.py [--alternations N]
        [--threads K] [--lam default,matern-shared-ml,...]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import vbi
from vbi.identification import _parallel


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--alternations", type=int, default=20,
                        help="alternations of the two settings (default 20; 2 are dropped)")
    parser.add_argument("--threads", type=int, default=2, help="the threaded setting")
    parser.add_argument("--lam", default="default,matern-tail-ml,matern-shared-ml",
                        help="comma-separated λ rules ('default': vbi.identify's own)")
    args = parser.parse_args(argv)
    if args.alternations < 3 or args.threads < 2:
        parser.error("--alternations must be >= 3 and --threads >= 2")
    rules = args.lam.split(",")
    scenario = vbi.Scenario.from_names("halfcar", "span25", road_class="A", seed=0)
    measurement = vbi.simulate(scenario, solver="wilson").measure(snr_db=20.0, seed=1)
    vehicle = scenario.vehicle
    settings = ["1", str(args.threads)]
    times: dict[tuple[str, str], list[tuple[float, float]]] = {}
    for alternation in range(args.alternations):
        for setting in settings if alternation % 2 else settings[::-1]:
            os.environ[_parallel.ENVIRONMENT_VARIABLE] = setting
            for rule in rules:
                wall, cpu = time.perf_counter(), time.process_time()
                vbi.identify(measurement, vehicle, lam=None if rule == "default" else rule)
                if alternation >= 2:
                    times.setdefault((rule, setting), []).append(
                        (time.perf_counter() - wall, time.process_time() - cpu))
    print(f"vbi {vbi.__version__}; {os.cpu_count()} CPUs, load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}; {args.alternations - 2} "
          f"alternations kept; VBI_NUMBA={os.environ.get('VBI_NUMBA', '(unset)')}")
    for rule in rules:
        medians = {}
        for setting in settings:
            values = np.array(times[rule, setting])
            wall = values[:, 0]
            medians[setting] = float(np.median(wall))
            print(f"{rule:18s} threads {setting}: wall min {wall.min():.3f} s, q25 "
                  f"{np.quantile(wall, 0.25):.3f} s, median {medians[setting]:.3f} s; CPU "
                  f"median {np.median(values[:, 1]):.3f} s")
        print(f"{rule:18s} median wall, {settings[1]} threads over 1: "
              f"{medians[settings[1]] / medians['1']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
