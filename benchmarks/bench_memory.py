"""Peak memory per sample and time exponents of the crossing and the identification (issue 18,
targets 3 and 4).

Stages, each at 4 record lengths L between ``--min-length`` and ``--max-length`` (log-spaced),
22 m/s, 1000 Hz, ISO class A road:

* ``simulate rigid``: the half-car on a rigid road of length L (the record grows with L
  alone), with ``--solver`` (default Wilson-θ);
* ``simulate span25``, ``simulate span20-30-20``: the half-car over the bridge after an
  approach of length L (the bridge DOFs are integrated over the whole record);
* ``identify lcurve``, ``identify gcv``, ``identify ml``, ``identify matern-ml``: the
  rigid-road record at SNR 20 dB identified with each λ rule and its method (``matern-ml``:
  the default, the Matérn-3/2 prior, its 13 corners × 41 λ and the smoother with force bands)
  (skipped with ``--crossing-only``).

For each stage this prints

* the peak of the memory that numpy and Python allocate during the stage (``tracemalloc``,
  which numpy reports its buffers to), less the inputs and outputs of the stage (the record,
  the response / identification arrays), and its slope in bytes per sample from a
  least-squares line through the 4 points (target <= 1 KB/sample). Memory that a compiled
  engine allocates itself (Exudyn's C++ objects and storage) is not traced: with
  ``--solver exudyn`` (or ``--resident``) each simulation stage is also run in a fresh process
  per length, and the peak resident set size of that process less its size before the stage
  (after a 1 m warm-up crossing and the scenario) and less the response's arrays is printed,
  with its slope;
* the CPU time (``time.process_time``) of each stage, measured in a separate run without
  ``tracemalloc`` (which slows the per-step loops about tenfold), and the exponent ``p`` of
  ``time ∝ n_samples^p`` from a log-log fit (target p <= 1.05).

Not run in CI (many minutes at 20 km). The machine is shared: CPU times are printed, with the
load average.

BLAS threads: one, as the ``vbi`` command gives itself (:func:`vbi.cli.one_blas_thread`),
unless the environment sets them (printed). With OpenBLAS's default of one thread per core the
process time of the Wilson-θ crossing counts a second thread that spins on products too small
to share (span25 at 20 km: 62.5 s against 33.1 s of CPU on one thread, session 10), which is
not the computation's own cost and bends its exponent (1.10 against 1.02).

``--time-only`` skips the traced run (the exponents alone, in a fraction of the time).

    python benchmarks/bench_memory.py [--min-length M] [--max-length M] [--crossing-only]
        [--stages NAME ...] [--solver wilson|exudyn] [--resident] [--time-only]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
import tracemalloc

from vbi.cli import BLAS_THREAD_VARIABLES, one_blas_thread

one_blas_thread()  # before numpy is loaded (module docstring)

import numpy as np  # noqa: E402

import vbi  # noqa: E402

RULES = ("lcurve", "gcv", "ml", "matern-ml")
BRIDGES = {"rigid": None, "span25": "span25", "span20-30-20": "span20-30-20"}
STAGES = (*(f"simulate {name}" for name in BRIDGES), *(f"identify {rule}" for rule in RULES))


def _nbytes(value) -> int:
    """Bytes of the numpy arrays held by a result's fields (one level deep)."""
    fields = vars(value) if hasattr(value, "__dict__") else {}
    return sum(item.nbytes for item in fields.values() if isinstance(item, np.ndarray))


def _chain(bridge: str | None, length: float, solver: str) -> vbi.Crossing:
    return vbi.Crossing.from_names("halfcar", bridge, road_class="A", seed=0,
                                   approach_length=length, solver=solver)


def _stage(run, traced: bool) -> tuple[object, float, int]:
    """Result, CPU time [s] and traced peak [B] of ``run()``."""
    if traced:
        tracemalloc.start()
        tracemalloc.reset_peak()
    start = time.process_time()
    result = run()
    cpu = time.process_time() - start
    peak = 0
    if traced:
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    return result, cpu, peak


#: A child process: the resident peak [B] of one simulation beyond its size before the stage
#: and the response's arrays (argv: bridge or "none", approach length [m], solver).
_RESIDENT = """
import resource, sys
import numpy as np
import vbi
sys.path.insert(0, sys.argv[4])
from bench_memory import _chain, _nbytes
bridge = None if sys.argv[1] == "none" else sys.argv[1]
_chain(bridge, 1.0, sys.argv[3]).simulate()  # warm-up: libraries loaded, first-use caches
chain = _chain(bridge, float(sys.argv[2]), sys.argv[3])
chain.scenario.time  # noqa: B018 - the inputs exist before the baseline
page = resource.getpagesize()
with open("/proc/self/statm") as statm:
    before = int(statm.read().split()[1]) * page
response = chain.simulate()
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: KiB
print(chain.scenario.n_samples, peak - before - _nbytes(response))
"""


def resident(length: float, bridge: str | None, solver: str) -> tuple[int, int]:
    """(n_samples, resident peak beyond the start and the response [B]) in a fresh process."""
    folder = os.path.dirname(os.path.abspath(__file__))
    result = subprocess.run([sys.executable, "-c", _RESIDENT, bridge or "none", str(length),
                             solver, folder], check=True, capture_output=True, text=True)
    n_samples, beyond = result.stdout.split()
    return int(n_samples), int(beyond)


def measure(length: float, stages: tuple[str, ...], solver: str, traced: bool
            ) -> dict[str, tuple[int, float, int]]:
    """Per stage: (n_samples, CPU time, peak beyond inputs and outputs)."""
    rows = {}
    measurement = None
    for name, bridge in BRIDGES.items():
        wanted = f"simulate {name}" in stages
        needed = name == "rigid" and any(stage.startswith("identify") for stage in stages)
        if not (wanted or needed):
            continue
        chain = _chain(bridge, length, solver)
        response, cpu, peak = _stage(chain.simulate, traced and wanted)
        rows[f"simulate {name}"] = (chain.scenario.n_samples, cpu, peak - _nbytes(response))
        if needed:
            measurement = chain.measure(response)
        del response
    for rule in RULES:
        if f"identify {rule}" not in stages:
            continue
        identification, cpu, peak = _stage(
            lambda rule=rule: vbi.identify(measurement, "halfcar", lam=rule), traced)
        beyond = peak - _nbytes(identification) - _nbytes(measurement)
        rows[f"identify {rule}"] = (measurement.signals.shape[0], cpu, beyond)
        del identification
    return {stage: row for stage, row in rows.items() if stage in stages}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--min-length", type=float, default=100.0, help="[m]")
    parser.add_argument("--max-length", type=float, default=20_000.0, help="[m]")
    parser.add_argument("--crossing-only", action="store_true",
                        help="measure the simulation stages only (no identification)")
    parser.add_argument("--stages", nargs="+", choices=STAGES, metavar="STAGE",
                        help=f"stages to measure, from {', '.join(STAGES)} (default all)")
    parser.add_argument("--solver", default="wilson", choices=("wilson", "exudyn"))
    parser.add_argument("--resident", action="store_true",
                        help="also the resident peak of each simulation in a fresh process "
                             "(always with --solver exudyn)")
    parser.add_argument("--time-only", action="store_true",
                        help="CPU times and exponents only (no traced run, no memory slopes)")
    args = parser.parse_args(argv)
    stages = tuple(args.stages or STAGES)
    if args.crossing_only:
        stages = tuple(stage for stage in stages if stage.startswith("simulate"))
    lengths = np.geomspace(args.min_length, args.max_length, 4)
    load_before = os.getloadavg()
    measure(lengths[0], stages, args.solver, traced=False)  # warm-up: imports
    timing = [measure(length, stages, args.solver, traced=False) for length in lengths]
    memory = timing if args.time_only else [measure(length, stages, args.solver, traced=True)
                                            for length in lengths]
    print(f"load average (1 min): before {load_before[0]:.2f}, after {os.getloadavg()[0]:.2f} "
          f"on {os.cpu_count()} cores; lengths {', '.join(f'{x:.0f}' for x in lengths)} m; "
          f"solver {args.solver}; BLAS threads: "
          + ", ".join(f"{name}={os.environ.get(name, 'unset')}" for name in BLAS_THREAD_VARIABLES))
    for stage in memory[0]:
        n = np.array([row[stage][0] for row in memory], dtype=float)
        peak = np.array([row[stage][2] for row in memory], dtype=float)
        cpu = np.array([row[stage][1] for row in timing], dtype=float)
        slope = np.polyfit(n, peak, 1)[0]
        exponent = np.polyfit(np.log(n), np.log(cpu), 1)[0]
        peaks = ", ".join(f"{p / 2**20:.1f}" for p in peak)
        times = ", ".join(f"{t:.2f}" for t in cpu)
        memory_text = "" if args.time_only else (
            f"peak beyond in/out [MiB] {peaks}; slope {slope / 1024:.3f} KiB/sample "
            "(target <= 1); ")
        print(f"{stage:22s} samples {int(n[0])}..{int(n[-1])}: {memory_text}CPU [s] "
              f"{times}; exponent p = {exponent:.3f} (target <= 1.05)")
    if args.resident or args.solver == "exudyn":
        for name, bridge in BRIDGES.items():
            if f"simulate {name}" not in stages:
                continue
            rows = np.array([resident(length, bridge, args.solver) for length in lengths],
                            dtype=float)
            slope = np.polyfit(rows[:, 0], rows[:, 1], 1)[0]
            peaks = ", ".join(f"{p / 2**20:.1f}" for p in rows[:, 1])
            print(f"simulate {name:13s} resident peak beyond start and response, fresh "
                  f"process [MiB] {peaks}; slope {slope / 1024:.3f} KiB/sample (target <= 1)")
    peak_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10  # Linux: KiB
    print(f"peak resident set size of this process: {peak_rss:.0f} MiB (all stages, inputs, "
          "outputs and untraced compiled-engine memory included)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
