"""Wall and CPU time of a three-span crossing and its load effects, against the span25 crossing.

Both crossings: half-car, ISO class A (seed 0), 100 m approach, 22 m/s, 1000 Hz (the paper's
scenario, issue #2). The three-span bridge is ``span20-30-20`` (60 elements, 118 free DOFs);
the reference is ``span25`` (20 elements, 40 free DOFs). For each solver the best of several
repeats is shown, run alternately so that both bridges see the same machine load; the load
effects are computed on the whole mesh (61 nodes) from the Wilson-θ response (issue 13
target: three-span crossing plus post-processing within 2x the span25 crossing).

    python benchmarks/bench_bridges.py [--repeats N]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from vbi import Scenario, compute_load_effects, simulate


def timed(function, *args, **kwargs) -> tuple[float, float, object]:
    """(wall [s], CPU [s], result) of one call."""
    wall, cpu = time.perf_counter(), time.process_time()
    result = function(*args, **kwargs)
    return time.perf_counter() - wall, time.process_time() - cpu, result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="timed repeats (best is shown)")
    args = parser.parse_args(argv)
    scenarios = {name: Scenario.from_names("halfcar", name, road_class="A", seed=0)
                 for name in ("span25", "span20-30-20")}
    for scenario in scenarios.values():  # warm-up: imports, cached matrices
        simulate(scenario, solver="wilson")
    best: dict[tuple[str, str], list[float]] = {}
    for _ in range(args.repeats):
        for name, scenario in scenarios.items():
            for solver in ("wilson", "exudyn"):
                wall, cpu, response = timed(simulate, scenario, solver=solver)
                entry = best.setdefault((name, solver), [np.inf, np.inf])
                entry[0], entry[1] = min(entry[0], wall), min(entry[1], cpu)
                if solver == "wilson":
                    wall, cpu, _ = timed(compute_load_effects, response, "mesh")
                    entry = best.setdefault((name, "load effects"), [np.inf, np.inf])
                    entry[0], entry[1] = min(entry[0], wall), min(entry[1], cpu)
    print(f"machine: {platform.processor() or platform.machine()}, numpy {np.__version__}, "
          f"best of {args.repeats}")
    for name, scenario in scenarios.items():
        bridge = scenario.bridge
        print(f"{name}: {scenario.n_samples} samples, {bridge.n_elements} elements, "
              f"{bridge.n_free} free bridge DOFs")
    print(f"{'step':<14}{'span25 wall':>13}{'3-span wall':>13}{'ratio':>8}"
          f"{'span25 CPU':>12}{'3-span CPU':>12}{'ratio':>8}")
    for step in ("wilson", "exudyn", "load effects"):
        small, large = best[("span25", step)], best[("span20-30-20", step)]
        print(f"{step:<14}{small[0]:>12.3f}s{large[0]:>12.3f}s{large[0] / small[0]:>8.2f}"
              f"{small[1]:>11.3f}s{large[1]:>11.3f}s{large[1] / small[1]:>8.2f}")
    for solver in ("wilson", "exudyn"):
        crossing = best[("span20-30-20", solver)][0] + best[("span20-30-20", "load effects")][0]
        print(f"three-span {solver} crossing + load effects: {crossing:.3f} s, "
              f"{crossing / best[('span25', solver)][0]:.2f} x the span25 {solver} crossing "
              "(target <= 2)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
