"""What one road under both wheels is worth, and where its likelihood puts λ (issue 16).

For ``--seeds`` crossings of each of the uncertainty study's check groups
(:data:`vbi.study.uncertainty.CHECK_GROUPS`: span 25 class A at 22 and 30 m/s, span 15 class
C at 22 m/s; Wilson-θ data with the study's step, SNR 20 dB), the script identifies each
record with the Matérn-3/2 prior (``lam="matern-ml"``, its λ_0 and corner), then with the
shared-road prior (:mod:`vbi.identification.shared_road`) at ``λ_0 2^{−u}`` for the ``u`` of
:data:`FACTORS`, and prints per ``u`` the mean force RMSE, the force band coverage (95 %),
``log p(d | λ)`` of the shared-road prior relative to its value at ``u = 1``, and how often
each ``u`` is the most likely; then the independent Matérn prior's ``log p`` at λ_0 (same σ²)
against the shared-road prior's at its most likely ``u``.

Since session 13 the shared road weights each channel by its own noise
(:func:`vbi.identification.shared_road.channel_noise_std`), and its rule starts from the Matérn
rule's λ on the weighted channels; ``λ_0`` here is the Matérn rule's on the record as it is
(the session-12 reading of docs/uncertainty.md), so the ``u`` are relative to that.

    python studies/shared_road.py [--seeds 5]
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from vbi.metrics import force_rmse_percent
from vbi.study.cases import crossing_of
from vbi.study.uncertainty import CHECK_GROUPS, crossing_case

#: The exponents ``u`` of ``λ = λ_0 2^{−u}`` evaluated.
FACTORS = (0.0, 0.5, 1.0, 1.5, 2.0)
#: ``Φ⁻¹(0.975)``: the nominal 95 % band's half-width in standard deviations.
Z_BAND = 1.959963984540054


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="crossings per group (default 5)")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}")
    rmse = {u: [] for u in FACTORS}
    coverage = {u: [] for u in FACTORS}
    relative = {u: [] for u in FACTORS}
    best_count = dict.fromkeys(FACTORS, 0)
    independent_rmse, gain = [], []
    for speed, road_class, span in CHECK_GROUPS:
        for k in range(args.seeds):
            case = crossing_case(road_class, span, k, speed, variants=("matern",))
            crossing = dataclasses.replace(crossing_of(case),
                                           identification={"lam": "matern-ml"})
            result = crossing.run()
            identified = result.identification
            true_force = result.truth("tyre_force")
            independent_rmse.append(np.mean(force_rmse_percent(identified.forces, true_force)))
            values = {}
            for u in FACTORS:
                shared = result.with_identification(lam=identified.lam * 2.0**-u,
                                                    method="matern-shared").identification
                rmse[u].append(np.mean(force_rmse_percent(shared.forces, true_force)))
                coverage[u].append(np.mean(
                    (np.abs(shared.forces - true_force) <= Z_BAND * shared.force_std)[1:]))
                values[u] = shared.info["log_likelihood"]
            independent = identified.info["log_likelihood"]  # the Matérn prior at λ_0
            for u in FACTORS:
                relative[u].append(values[u] - values[1.0])
            best = max(values, key=values.get)
            best_count[best] += 1
            gain.append(values[best] - independent)
            print(f"{speed:g} m/s, {road_class}, span {span}, seed {k}: independent "
                  f"{independent_rmse[-1]:.3f} %, shared " + ", ".join(
                      f"u={u:g} {rmse[u][-1]:.3f} %" for u in FACTORS)
                  + f"; most likely u = {best:g}", flush=True)
    print(f"{len(gain)} crossings; independent Matérn prior at λ_0: force RMSE "
          f"{np.mean(independent_rmse):.3f} %")
    for u in FACTORS:
        print(f"u = {u:g} (λ_0 × {2.0**-u:.3g}): force RMSE {np.mean(rmse[u]):.3f} %, force "
              f"bands {100 * np.mean(coverage[u]):.1f} %, log p − log p(u=1) "
              f"{np.mean(relative[u]):+.1f} (min {np.min(relative[u]):+.1f}, max "
              f"{np.max(relative[u]):+.1f}), most likely in {best_count[u]}")
    print(f"log p of the shared-road prior at its most likely u minus the independent "
          f"prior's at λ_0: mean {np.mean(gain):+.1f}, min {np.min(gain):+.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
