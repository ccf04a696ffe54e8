"""How much posterior weight the Matérn prior's most likely (corner, λ) pair holds (issue 16).

The IRI intervals of the latent-force priors come from posterior draws at the maximum-likelihood
hyperparameters (λ, f_c). Mixing the draws over the hyperparameters' posterior instead would
widen them only if the marginal likelihood spread its weight over several grid points. For
crossings of the ``uncertainty_subset`` design (every ``--step``-th, Wilson-θ data, SNR 20 dB)
this script computes ``log p(d | λ, f_c)`` on the 13 corners × 41 λ of the Matérn-3/2 rule
(:func:`vbi.identification.latent.log_likelihood`, σ² profiled out, as the rule does), the
posterior weights under a uniform prior on that log grid, ``w ∝ exp(log p − max log p)``, and
prints per crossing the largest weight and how many pairs hold 99 % of it, with the 90 % IRI
interval of the default identification's draws (rear wheel, approach) and whether it holds the
true IRI.

    python studies/hyperparameter_weights.py [--step 7]
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from vbi.identification import latent
from vbi.identification.orchestrator import default_lam_grid
from vbi.identification.posterior import draws_of
from vbi.metrics import iri
from vbi.profiles import Profile
from vbi.study.cases import IRI_LEVEL, crossing_of
from vbi.study.uncertainty import subset_cases


def pair_weights(measurement, vehicle) -> np.ndarray:
    """Posterior weights of the (corner, λ) pairs, shape (n_corners, n_lam), summing to 1."""
    grid = default_lam_grid(vehicle)
    values = np.array([
        latent.log_likelihood(latent.latent_force_model(vehicle, measurement.sensors,
                                                        measurement.fs, f_c, f_c),
                              measurement.signals, grid)[0]
        for f_c in latent.corner_grid(measurement.fs)])
    weights = np.exp(values - values.max())
    return weights / weights.sum()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--step", type=int, default=7,
                        help="take every STEP-th crossing of the subset design (default 7)")
    args = parser.parse_args(argv)
    if args.step < 1:
        parser.error(f"--step must be >= 1, got {args.step}")
    tail = 0.5 * (1.0 - IRI_LEVEL)
    print("bridge class speed | top weight | pairs for 99 % | IRI true | "
          f"{100 * IRI_LEVEL:.0f} % interval | holds")
    for case in subset_cases(False)[::args.step]:
        crossing = crossing_of(dataclasses.replace(case, variants=("matern",)))
        crossing = dataclasses.replace(crossing,
                                       identification={"lam": "matern-ml", "method": "matern"})
        result = crossing.run()
        weights = np.sort(pair_weights(result.measurement, crossing.measured_vehicle).ravel())
        weights = weights[::-1]
        held = int(np.searchsorted(np.cumsum(weights), 0.99) + 1)
        rear = result.measurement.axle_positions.shape[1] - 1
        x = result.measurement.axle_positions[:, rear]
        x_a, x_b = result.scored_range()
        on = (x >= x_a) & (x <= x_b)
        values = [iri(Profile(x[on], draw[on]))
                  for draw in draws_of(result.identification)[:, :, rear]]
        low, high = np.quantile(values, [tail, 1.0 - tail])
        true = float(result.scores().iri_true[rear])
        print(f"{case.bridge} {case.road_class} {case.speed:4.0f} | {weights[0]:.3f} | "
              f"{held} | {true:.4f} | [{low:.4f}, {high:.4f}] | {low <= true <= high}",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
