"""A 20 km record at 1000 Hz simulated and identified in one process (issue 18, item 3).

The half-car over span25 after a ``--approach`` m class A approach (default 20 000 m: about
910 000 samples at 22 m/s), Wilson-θ, SNR 20 dB, identified with ``--lam`` (default: the
default of :func:`vbi.identify`, the Matérn-3/2 prior). Prints the samples, the stage times
and the force RMSE; run it under ``/usr/bin/time -v`` for the peak resident set size of the
whole chain (target: under 2 GB), with one BLAS thread as the ``vbi`` command (unless the
environment sets them):

    /usr/bin/time -v python benchmarks/bench_long_record.py [--approach 20000] [--lam RULE]
"""

from __future__ import annotations

import argparse
import time

from vbi.cli import one_blas_thread

one_blas_thread()  # before numpy is loaded

import vbi  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--approach", type=float, default=20_000.0, help="[m]")
    parser.add_argument("--lam", default=None, help="λ rule (default: vbi.identify's)")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    scenario = vbi.Scenario.from_names("halfcar", "span25", road_class="A", seed=0,
                                       approach_length=args.approach)
    response = vbi.simulate(scenario, solver="wilson")
    measurement = response.measure(snr_db=20.0, seed=1)
    simulated = time.perf_counter()
    identification = vbi.identify(measurement, scenario.vehicle, lam=args.lam)
    done = time.perf_counter()
    rmse = vbi.force_rmse_percent(identification.forces, response.tyre_force)
    print(f"{measurement.n_samples} samples; simulate {simulated - started:.1f} s, identify "
          f"({identification.lam_rule}, {identification.method}) {done - simulated:.1f} s; "
          f"force RMSE {', '.join(f'{value:.2f}' for value in rmse)} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
