"""Wall time of a 5-axle tractor–semitrailer crossing and its identification, against the half-car.

Default road (issue #2): span25, ISO class A (seed 0), 100 m approach, 22 m/s, 1000 Hz. Both
forward engines (Wilson-θ, Exudyn) and the identification (DP, L-curve over the default 41-value
λ grid), each the best of several repeats. The half-car is identified from its default layout
(two body accelerometers); truck5, whose body accelerometers alone cannot see its five forces
(vbi.identification.identifiability), from one body and one axle accelerometer per axle. Issue
#12's target: each truck5 figure at most 2.5 times the half-car's.

    python benchmarks/bench_trucks.py [--repeats N]
"""

from __future__ import annotations

import argparse
import logging
import platform
import time

import numpy as np

from vbi import Scenario, identify, simulate

TARGET_RATIO = 2.5


def _best(function, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def _figures(vehicle: str, sensors: tuple[str, ...] | None, repeats: int) -> dict[str, float]:
    scenario = Scenario.from_names(vehicle, "span25", road_class="A", seed=0, sensors=sensors)
    measurement = simulate(scenario, "wilson").measure(snr_db=20, seed=1)
    simulate(scenario, "exudyn")  # warm-up: imports
    identify(measurement, scenario.vehicle)
    return {
        "samples": scenario.n_samples,
        "dof": scenario.vehicle.n_dof,
        "wilson": _best(lambda: simulate(scenario, "wilson"), repeats),
        "exudyn": _best(lambda: simulate(scenario, "exudyn"), repeats),
        "identify": _best(lambda: identify(measurement, scenario.vehicle), repeats),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="timed repeats (best is shown)")
    args = parser.parse_args(argv)
    logging.disable(logging.WARNING)  # L-curve fallbacks are reported, not timed
    truck_sensors = tuple(f"body{i}" for i in range(1, 6)) + tuple(f"axle{i}" for i in range(1, 6))
    half = _figures("halfcar", None, args.repeats)
    truck = _figures("truck5", truck_sensors, args.repeats)
    print(f"machine: {platform.processor() or platform.machine()}, numpy {np.__version__}")
    print(f"default road: {half['samples']} samples; half-car {half['dof']} DOF, 2 sensors; "
          f"truck5 {truck['dof']} DOF, {len(truck_sensors)} sensors")
    print(f"{'stage':<10} {'half-car [s]':>12} {'truck5 [s]':>10} {'ratio':>6}  target <= "
          f"{TARGET_RATIO}")
    for stage in ("wilson", "exudyn", "identify"):
        ratio = truck[stage] / half[stage]
        verdict = "ok" if ratio <= TARGET_RATIO else "over"
        print(f"{stage:<10} {half[stage]:>12.3f} {truck[stage]:>10.3f} {ratio:>6.2f}  {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
