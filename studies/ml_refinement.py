"""How much likelihood the Matérn prior's (λ, f_c) grid leaves between its points (issue 16).

The rule ``"matern-ml"`` searches 13 corner frequencies (a factor 1.56 apart) × the 41-point λ
grid (1.78 apart), then refines to a third of a step (:data:`vbi.identification.latent.
REFINEMENT`). For crossings of the uncertainty study (span 25 class A at 22 and 30 m/s, span 15
class C at 22 m/s, ``--seeds`` each; the study's data) this script prints per crossing the
largest ``log p(d | λ, f_c)`` (σ² profiled) on the grid, after the rule's refinement (the pair
:func:`vbi.identify` takes) and by brute force on 13 corners × 25 λ within one grid step of
the best grid pair, and the gains over the grid.

    python studies/ml_refinement.py [--seeds 5]
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from vbi.identification import latent
from vbi.identification.orchestrator import default_lam_grid
from vbi.study.cases import crossing_of
from vbi.study.uncertainty import CHECK_GROUPS, crossing_case


def _log_p(measurement, vehicle, corner: float, lam: np.ndarray) -> np.ndarray:
    model = latent.latent_force_model(vehicle, measurement.sensors, measurement.fs, corner,
                                      corner)
    return latent.log_likelihood(model, measurement.signals, np.atleast_1d(lam))[0]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="crossings per group (default 5)")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}")
    print("speed class span seed | log p: grid | rule (refined) | brute force | "
          "gain of the rule | gain by brute force")
    gains = []
    for speed, road_class, span in CHECK_GROUPS:
        for k in range(args.seeds):
            case = crossing_case(road_class, span, k, speed, variants=("matern",))
            crossing = dataclasses.replace(crossing_of(case),
                                           identification={"lam": "matern-ml"})
            result = crossing.run()
            measurement, vehicle = result.measurement, crossing.measured_vehicle
            lam_grid = default_lam_grid(vehicle)
            corners = latent.corner_grid(measurement.fs)
            on_grid = np.array([_log_p(measurement, vehicle, f_c, lam_grid) for f_c in corners])
            i, j = np.unravel_index(np.argmax(on_grid), on_grid.shape)
            step_c, step_l = corners[1] / corners[0], lam_grid[1] / lam_grid[0]
            brute = max(float(_log_p(measurement, vehicle, f_c,
                                     lam_grid[j] * np.geomspace(1 / step_l, step_l, 25)).max())
                        for f_c in corners[i] * np.geomspace(1 / step_c, step_c, 13))
            identified = result.identification
            rule = float(_log_p(measurement, vehicle, identified.info["corner_frequency"],
                                identified.lam)[0])
            best = float(on_grid.max())
            gains.append((rule - best, brute - best))
            print(f"{speed:4.0f} {road_class} {span} {k} | {best:.1f} | {rule:.1f} | "
                  f"{brute:.1f} | {rule - best:+.1f} | {brute - best:+.1f}", flush=True)
    rule_gain, brute_gain = np.array(gains).T
    print(f"gain over the grid, {rule_gain.size} crossings: rule {rule_gain.min():.1f}–"
          f"{rule_gain.max():.1f} (mean {rule_gain.mean():.1f}), brute force "
          f"{brute_gain.min():.1f}–{brute_gain.max():.1f} (mean {brute_gain.mean():.1f}); the "
          f"rule recovers {100 * rule_gain.sum() / brute_gain.sum():.0f} % of it")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
