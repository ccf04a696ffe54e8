"""Wall time of the identifications with uncertainty beside the DP-only one (issue 16).

Default crossing (half-car, span25, ISO class A, 100 m approach, 22 m/s, 1000 Hz, about 5 700
samples, Wilson-θ data, SNR 20 dB). Timed, best of ``--repeats``:

* DP only at one given λ (the λ the default rule picks): the cheapest identification;
* the default, ``vbi.identify(m, vehicle)`` (rule :data:`DEFAULT_LAM_RULE`, method ``dp``);
* the default rule with bands (``method="smoother"``);
* L-curve by DP (the paper's method);
* the road prior (``lam="road-ml", method="road"``): G_d(n0) with its interval, bands and
  200 posterior draws.

Each line prints the time and its ratio to DP only. Target (issue 16): the default including
bands <= 0.3 s on an idle machine.

    python benchmarks/bench_uncertainty.py [--repeats N]
"""

from __future__ import annotations

import argparse
import os
import platform

from _timing import best_and_median

import vbi
from vbi.identification.orchestrator import DEFAULT_LAM_RULE


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="timed repeats (best is shown)")
    args = parser.parse_args(argv)
    scenario = vbi.Scenario.from_names("halfcar", "span25", road_class="A", seed=0)
    response = vbi.simulate(scenario, solver="wilson")
    measurement = response.measure(snr_db=20.0, seed=1)
    vehicle = scenario.vehicle
    default = vbi.identify(measurement, vehicle)  # warm-up: imports, caches
    lam = default.lam
    cases = {
        f"DP only, given λ = {lam:.3g}": lambda: vbi.identify(measurement, vehicle, lam=lam),
        f"default ({DEFAULT_LAM_RULE}, dp)": lambda: vbi.identify(measurement, vehicle),
        f"default rule with bands ({DEFAULT_LAM_RULE}, smoother)":
            lambda: vbi.identify(measurement, vehicle, method="smoother"),
        "L-curve, dp (paper)": lambda: vbi.identify(measurement, vehicle, lam="lcurve"),
        "road prior (road-ml, road; bands, G_d, 200 draws)":
            lambda: vbi.identify(measurement, vehicle, lam="road-ml", method="road"),
    }
    print(f"vbi {vbi.__version__}; {platform.machine()}, {os.cpu_count()} CPUs, "
          f"{measurement.n_samples} samples; best of {args.repeats}")
    reference = None
    for label, function in cases.items():
        elapsed = best_and_median(function, args.repeats)[0]
        reference = reference or elapsed
        print(f"{label:58s} {elapsed:8.3f} s   x{elapsed / reference:6.1f} DP only")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
