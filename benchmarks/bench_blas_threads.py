"""Serial identification with the default BLAS threads against one BLAS thread (issue 18, 6).

vbi's pool workers are spawned with one BLAS thread each (``vbi.study.executor``: the
environment variables ``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS``, ``MKL_NUM_THREADS`` set
to 1 before the workers load numpy). This benchmark measures what one thread does to a serial
process: it identifies the default crossing with every λ rule and both methods (``dp``,
``smoother``) in a fresh process, ``--repeats`` times alternately with the library's default
threads and with ``OPENBLAS_NUM_THREADS=1`` (and the other two variables), and prints the
median wall and CPU time (user + system of the child) of each, with the load average.

    python benchmarks/bench_blas_threads.py [--repeats N]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time

import numpy as np

WORK = """
import vbi
chain = vbi.Crossing.from_names("halfcar", "span25", road_class="A", seed=0)
measurement = chain.measure(chain.simulate())
for rule in ("lcurve", "gcv", "ml"):
    for method in ("dp", "smoother"):
        vbi.identify(measurement, "halfcar", lam=rule, method=method)
"""

THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def _timed(env: dict[str, str]) -> tuple[float, float]:
    """Wall and CPU time [s] of one child process running :data:`WORK`."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", WORK], check=True, env=env)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    default = {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES}
    single = {**default, **dict.fromkeys(THREAD_VARIABLES, "1")}
    load_before = os.getloadavg()
    times: dict[str, list[tuple[float, float]]] = {"default threads": [], "one thread": []}
    _timed(default)  # warm-up: byte code, file system
    for _ in range(args.repeats):
        times["default threads"].append(_timed(default))
        times["one thread"].append(_timed(single))
    load_after = os.getloadavg()
    print(f"load average (1 min): before {load_before[0]:.2f}, after {load_after[0]:.2f}; "
          f"{os.cpu_count()} cores; medians of {args.repeats} runs; work: 6 identifications "
          "of the default crossing (3 λ rules x dp, smoother) plus the simulation and imports")
    medians = {name: np.median(values, axis=0) for name, values in times.items()}
    for name, (wall, cpu) in medians.items():
        print(f"{name:16s} wall {wall:.2f} s, CPU {cpu:.2f} s")
    (wall_d, cpu_d), (wall_1, cpu_1) = medians["default threads"], medians["one thread"]
    print(f"default / one thread: wall {wall_d / wall_1:.2f}, CPU {cpu_d / cpu_1:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
