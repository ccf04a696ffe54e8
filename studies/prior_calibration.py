"""The Matérn prior's profile bands and IRI intervals on data from the prior itself (issue 16).

The uncertainty study scores the chord-referenced 95 % profile band per cell of the Table 4
grid (10 crossings a cell) and the 90 % IRI interval per crossing. This script asks what those
figures look like when the identification's model is exactly right: it draws ``--records``
records of the default crossing's length from the Matérn-3/2 prior itself (half-car, its
default sensors, 1000 Hz, the hyperparameters λ, f_c and σ² that the default identification
fits to the default crossing), identifies each with 200 posterior draws at those
hyperparameters (:func:`vbi.identification.road.posterior_draws`) and scores them as the study
does (both wheels' chord-referenced band on the scored stretch; the rear wheel's IRI).

It prints the per-record profile-band coverage (mean, spread), the share of 90 % IRI intervals
that hold the true IRI with ``z = (IRI_true − middle) / (half-width / 1.645)``, and, resampling
the records ten at a time, how often a cell of 10 crossings lands in the issue's 90–98 %: the
chance a calibrated model meets the per-cell target in one cell, and in all 15.

    python studies/prior_calibration.py [--records 160] [--seed 11]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import vbi
from vbi.identification import latent, road
from vbi.identification.posterior import profile_bands
from vbi.metrics import iri
from vbi.profiles import Profile, remove_chord
from vbi.study.cases import BAND_LEVEL, IRI_LEVEL

#: Draws per record, as the uncertainty study takes (``registry.DEFAULT_DRAWS``).
N_DRAWS = 200
#: Crossings per cell of the uncertainty study, and its cells (3 spans × 5 classes).
CELL_RECORDS, N_CELLS = 10, 15


def prior_records(model, lam: float, sigma2: float, n_samples: int, n_records: int,
                  rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """States (n_samples, n_records, n_state) and data (n_samples, n_records, n_sensors)
    drawn from ``model`` by direct stepping: the observable part starts from ``σ² P_∞``, the
    rigid part from zero (the identification's prior)."""
    basis = model.observable_basis
    start = sigma2 * basis @ road.stationary_covariance(model, lam) @ basis.T
    step = road.covariance_square_root(model.process * float(model.process_scale(lam)) * sigma2)
    x = np.zeros((n_samples, n_records, model.n_state))
    x[0] = rng.standard_normal((n_records, model.n_state)) @ road.covariance_square_root(start).T
    for j in range(n_samples - 1):
        x[j + 1] = x[j] @ model.transition.T + rng.standard_normal(x[j].shape) @ step.T
    noise = math.sqrt(sigma2) * rng.standard_normal(
        (n_samples, n_records, model.observation.shape[0]))
    return x, x @ model.observation.T + noise


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--records", type=int, default=160,
                        help="records drawn from the prior (default 160)")
    parser.add_argument("--seed", type=int, default=11, help="seed of the records (default 11)")
    args = parser.parse_args(argv)
    if args.records < CELL_RECORDS:
        parser.error(f"--records must be >= {CELL_RECORDS}, got {args.records}")
    started = time.perf_counter()
    # the default crossing, identified by default (Matérn, λ and f_c by maximum likelihood)
    result = vbi.Crossing.from_names("halfcar", "span25", road_class="A", seed=0, noise_seed=1,
                                     solver="wilson", snr_db=20.0).run()
    scenario = result.crossing.scenario
    measurement, fitted = result.measurement, result.identification
    lam, corner = fitted.lam, fitted.info["corner_frequency"]
    sigma2 = fitted.info["noise_variance"]
    vehicle = scenario.vehicle
    model = latent.latent_force_model(vehicle, measurement.sensors, measurement.fs, corner,
                                      corner)
    n_samples = measurement.signals.shape[0]
    print(f"default crossing: {n_samples} samples at {measurement.fs:g} Hz, "
          f"{scenario.speed:g} m/s; fitted λ = {lam:.4g}, f_c = {corner:.3g} Hz, "
          f"σ² = {sigma2:.4g} (m/s²)²")
    states, data = prior_records(model, lam, sigma2, n_samples, args.records,
                                 np.random.default_rng(args.seed))
    truth = states @ model.displacement_rows.T  # w_v under each wheel (n_samples, records, 2)
    x = scenario.speed * np.arange(n_samples) / measurement.fs  # road coordinate [m]
    x_a, x_b = 0.0, scenario.approach_length  # the study's scored stretch (the approach)
    on = (x >= x_a) & (x <= x_b)
    tail = 0.5 * (1.0 - IRI_LEVEL)
    coverage, held, z = [], [], []
    for r in range(args.records):
        draws = road.posterior_draws(model, data[:, r], lam, sigma2, N_DRAWS, seed=1000 + r,
                                     rows=model.displacement_rows)
        inside = []
        for axle in range(draws.shape[2]):
            bands = profile_bands(x, draws[:, :, axle], x_a, x_b, level=BAND_LEVEL)
            referenced = remove_chord(x, truth[:, r, axle], *bands.reference)[on]
            inside.append((referenced >= bands.lower) & (referenced <= bands.upper))
        coverage.append(np.concatenate(inside).mean())
        values = [iri(Profile(x[on], draw[on])) for draw in draws[:, :, -1]]
        low, high = np.quantile(values, [tail, 1.0 - tail])
        true = iri(Profile(x[on], truth[on, r, -1]))
        held.append(low <= true <= high)
        z.append((true - 0.5 * (low + high)) / (0.5 * (high - low) / 1.645))
    coverage, held, z = np.array(coverage), np.array(held), np.array(z)
    print(f"{args.records} records, {time.perf_counter() - started:.0f} s wall")
    q1, median, q3 = np.quantile(coverage, [0.25, 0.5, 0.75])
    spread = coverage.std(ddof=1)
    print(f"profile band ({100 * BAND_LEVEL:.0f} %, to chord) coverage per record: mean "
          f"{coverage.mean():.3f} (standard error {spread / math.sqrt(coverage.size):.3f}), "
          f"sd {spread:.3f}, min {coverage.min():.3f}, quartiles {q1:.3f} / "
          f"{median:.3f} / {q3:.3f}")
    share = held.mean()
    print(f"{100 * IRI_LEVEL:.0f} % IRI interval holds the true IRI: {share:.3f} (binomial "
          f"standard error {math.sqrt(share * (1 - share) / held.size):.3f}); "
          f"z mean {z.mean():+.2f}, sd {z.std(ddof=1):.2f}")
    cells = np.random.default_rng(0).choice(coverage, (20000, CELL_RECORDS)).mean(axis=1)
    p = float(np.mean((cells >= 0.90) & (cells <= 0.98)))
    print(f"a cell of {CELL_RECORDS} records: coverage sd {cells.std():.3f}; P(in 90–98 %) = "
          f"{p:.3f}; expected cells of {N_CELLS} in range {N_CELLS * p:.1f}; "
          f"P(all {N_CELLS}) = {p ** N_CELLS:.3g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
