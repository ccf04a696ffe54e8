"""Wall time of the identifications with uncertainty beside the DP-only one (issue 16).

Default crossing (half-car, span25, ISO class A, 100 m approach, 22 m/s, 1000 Hz, about 5 700
samples, Wilson-θ data, SNR 20 dB). Timed, best of ``--repeats``:

* DP only at one given λ (the λ GCV picks): the cheapest identification;
* the default, ``vbi.identify(m, vehicle)`` (the Matérn-3/2 prior, λ and corner by maximum
  likelihood, forces with their bands, no posterior draws);
* GCV by DP (the default until session 10), and with bands (``method="smoother"``);
* L-curve by DP (the paper's method);
* the road prior (``lam="road-ml"``, its method ``road``): G_d(n0) with its interval, bands and
  200 posterior draws;
* the latent-force priors (``lam="latent-ml"`` and ``lam="matern-ml"``): λ and the corner
  frequency by maximum likelihood (13 corners × the λ grid), bands and 200 posterior draws;
* the Matérn-3/2 prior with an ``f⁻²`` tail (``lam="matern-tail-ml"``): the Matérn search and
  6 more models with a zero (:data:`vbi.identification.latent.TAIL_RATIOS` on two corners) at
  each λ, and 200 draws;
* the Matérn-3/2 prior with the wheels on one road (``lam="matern-shared-ml"``): the Matérn
  rule, then the shared-road likelihood at three or more λ (time-varying filter of 70 states,
  nodes 4 samples apart; ``--node-spacing 0`` for a node a sample, 230 states), bands and 200
  draws; the same without draws; and at one given λ with its force bands (no draws); and on
  the default crossing braking at 1 m/s² from 22 m/s (a varying speed: the delays follow the
  axle positions, the filter never holds its gain), rule and method without draws.

Each line prints the best wall time, the CPU time of that call (``time.process_time``: the
machine may be shared), and the wall-time ratio to DP only; the load average, the path
(``VBI_NUMBA``) and the BLAS threads (``OPENBLAS_NUM_THREADS``; the ``vbi`` command sets one)
are printed first. Targets (issue 16): the default including its force bands <= 0.3 s, the
road and latent-force priors <= 1 s each, on an idle machine. The identification runs its
independent pieces in threads (:mod:`vbi.identification._parallel`, one per CPU);
``VBI_THREADS=1`` times it in one.

    OPENBLAS_NUM_THREADS=1 VBI_NUMBA=0 [VBI_THREADS=1] python benchmarks/bench_uncertainty.py
        [--repeats N] [--node-spacing M]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import vbi
from vbi.identification import _parallel, shared_road
from vbi.identification.registry import DEFAULT_DRAWS


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="timed repeats (best is shown)")
    parser.add_argument("--node-spacing", type=float, default=None,
                        help="the shared road's node spacing [m] (default the package's "
                             "NODE_SPACING; 0: a node a sample)")
    args = parser.parse_args(argv)
    if args.node_spacing is not None:
        shared_road.NODE_SPACING = args.node_spacing
    scenario = vbi.Scenario.from_names("halfcar", "span25", road_class="A", seed=0)
    response = vbi.simulate(scenario, solver="wilson")
    measurement = response.measure(snr_db=20.0, seed=1)
    vehicle = scenario.vehicle
    braking = vbi.Scenario.from_names("halfcar", "span25", road_class="A", seed=0,
                                      acceleration=-1.0)
    braked = vbi.simulate(braking, solver="wilson").measure(snr_db=20.0, seed=1)
    default = vbi.identify(measurement, vehicle)  # warm-up: imports, caches
    lam = vbi.identify(measurement, vehicle, lam="gcv").lam
    draws = DEFAULT_DRAWS
    cases = {
        f"DP only, given λ = {lam:.3g}": lambda: vbi.identify(measurement, vehicle, lam=lam),
        f"default ({default.lam_rule}, {default.method}; force bands, no draws)":
            lambda: vbi.identify(measurement, vehicle),
        "GCV, dp (the default until session 10)":
            lambda: vbi.identify(measurement, vehicle, lam="gcv"),
        "GCV with bands (gcv, smoother)":
            lambda: vbi.identify(measurement, vehicle, lam="gcv", method="smoother"),
        "L-curve, dp (paper)": lambda: vbi.identify(measurement, vehicle, lam="lcurve"),
        f"road prior (road-ml, road; bands, G_d, {draws} draws)":
            lambda: vbi.identify(measurement, vehicle, lam="road-ml", draws=draws),
        f"latent-force prior (latent-ml, latent; bands, {draws} draws)":
            lambda: vbi.identify(measurement, vehicle, lam="latent-ml", draws=draws),
        f"Matérn-3/2 prior (matern-ml, matern; bands, {draws} draws)":
            lambda: vbi.identify(measurement, vehicle, lam="matern-ml", draws=draws),
        f"Matérn-3/2 prior with f⁻² tail (matern-tail-ml, matern-tail; {draws} draws)":
            lambda: vbi.identify(measurement, vehicle, lam="matern-tail-ml", draws=draws),
        f"shared road (matern-shared-ml, matern-shared; bands, {draws} draws)":
            lambda: vbi.identify(measurement, vehicle, lam="matern-shared-ml", draws=draws),
        "shared road (matern-shared-ml, matern-shared; bands, no draws)":
            lambda: vbi.identify(measurement, vehicle, lam="matern-shared-ml"),
        f"shared road at a given λ = {default.lam:.3g} (matern-shared; bands, no draws)":
            lambda: vbi.identify(measurement, vehicle, lam=default.lam, method="matern-shared"),
        f"shared road, braking 1 m/s² ({braked.n_samples} samples; bands, no draws)":
            lambda: vbi.identify(braked, vehicle, lam="matern-shared-ml"),
    }
    print(f"vbi {vbi.__version__}; {platform.machine()}, {os.cpu_count()} CPUs, "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}, "
          f"{measurement.n_samples} samples; best of {args.repeats}; "
          f"VBI_NUMBA={os.environ.get('VBI_NUMBA', '(unset)')}, "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', '(unset)')}, "
          f"identification threads {_parallel.threads()} (VBI_THREADS="
          f"{os.environ.get('VBI_THREADS', '(unset)')}), "
          f"shared road's node spacing {shared_road.NODE_SPACING} m")
    reference = None
    for label, function in cases.items():
        wall, cpu = _best(function, args.repeats)
        reference = reference or wall
        print(f"{label:62s} {wall:8.3f} s wall {cpu:8.3f} s CPU   x{wall / reference:6.1f} "
              "DP only")
    return 0


def _best(function, repeats: int) -> tuple[float, float]:
    """Wall and CPU time [s] of the fastest (in wall time) of ``repeats`` calls."""
    best = (float("inf"), float("inf"))
    for _ in range(repeats):
        wall, cpu = time.perf_counter(), time.process_time()
        function()
        best = min(best, (time.perf_counter() - wall, time.process_time() - cpu))
    return best


if __name__ == "__main__":
    raise SystemExit(main())
