"""Peak memory per sample and time exponents of the crossing and the identification (issue 18,
targets 3 and 4).

A half-car crosses a rigid road of length L (no bridge: the record grows with L alone) at
22 m/s, 1000 Hz, Wilson-θ, SNR 20 dB; the record is identified with each λ rule. For 4 lengths
between ``--min-length`` and ``--max-length`` (log-spaced) this prints

* the peak of the memory that numpy and Python allocate during the simulation and during each
  identification (``tracemalloc``, which numpy reports its buffers to), less the inputs and
  outputs of the stage (the record, the response / identification arrays), and its slope in
  bytes per sample from a least-squares line through the 4 points (target <= 1 KB/sample);
* the CPU time (``time.process_time``) of each stage, measured in a separate run without
  ``tracemalloc``, and the exponent ``p`` of ``time ∝ n_samples^p`` from a log-log fit
  (target p <= 1.05).

Not run in CI (minutes at 20 km). The machine is shared: CPU times are printed, with the load
average.

    python benchmarks/bench_memory.py [--min-length M] [--max-length M]
"""

from __future__ import annotations

import argparse
import os
import time
import tracemalloc

import numpy as np

import vbi

RULES = ("lcurve", "gcv", "ml")


def _nbytes(value) -> int:
    """Bytes of the numpy arrays held by a result's fields (one level deep)."""
    fields = vars(value) if hasattr(value, "__dict__") else {}
    return sum(item.nbytes for item in fields.values() if isinstance(item, np.ndarray))


def _chain(length: float):
    return vbi.Crossing.from_names("halfcar", None, road_class="A", seed=0,
                                   approach_length=length)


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


def measure(length: float, traced: bool) -> dict[str, tuple[int, float, int]]:
    """Per stage: (n_samples, CPU time, peak beyond inputs and outputs)."""
    chain = _chain(length)
    response, cpu, peak = _stage(chain.simulate, traced)
    n = chain.scenario.n_samples
    rows = {"simulate": (n, cpu, peak - _nbytes(response))}
    measurement = chain.measure(response)
    del response
    for rule in RULES:
        identification, cpu, peak = _stage(
            lambda rule=rule: vbi.identify(measurement, "halfcar", lam=rule), traced)
        beyond = peak - _nbytes(identification) - _nbytes(measurement)
        rows[f"identify {rule}"] = (n, cpu, beyond)
        del identification
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--min-length", type=float, default=100.0, help="[m]")
    parser.add_argument("--max-length", type=float, default=20_000.0, help="[m]")
    args = parser.parse_args(argv)
    lengths = np.geomspace(args.min_length, args.max_length, 4)
    load_before = os.getloadavg()
    measure(lengths[0], traced=False)  # warm-up: imports
    memory = [measure(length, traced=True) for length in lengths]
    timing = [measure(length, traced=False) for length in lengths]
    print(f"load average (1 min): before {load_before[0]:.2f}, after {os.getloadavg()[0]:.2f} "
          f"on {os.cpu_count()} cores; lengths {', '.join(f'{x:.0f}' for x in lengths)} m")
    for stage in memory[0]:
        n = np.array([row[stage][0] for row in memory], dtype=float)
        peak = np.array([row[stage][2] for row in memory], dtype=float)
        cpu = np.array([row[stage][1] for row in timing], dtype=float)
        slope = np.polyfit(n, peak, 1)[0]
        exponent = np.polyfit(np.log(n), np.log(cpu), 1)[0]
        peaks = ", ".join(f"{p / 2**20:.0f}" for p in peak)
        times = ", ".join(f"{t:.2f}" for t in cpu)
        print(f"{stage:16s} samples {int(n[0])}..{int(n[-1])}: peak beyond in/out [MiB] "
              f"{peaks}; slope {slope / 1024:.2f} KiB/sample (target <= 1); CPU [s] "
              f"{times}; exponent p = {exponent:.3f} (target <= 1.05)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
