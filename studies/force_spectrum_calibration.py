"""Why the force bands' coverage falls with speed: posterior spread against error by frequency.

The default prior's 95 % force bands cover 98.3 % of the true force at 10 m/s and 93.4 % at
30 m/s on the uncertainty study's span-25 class-A crossings (session 15). For ``--seeds``
crossings of that study at each ``--speeds`` (span 25, ``--road-class``; Wilson-θ data with
the study's step, SNR 20 dB), the script identifies with the default (``lam="matern-ml"``),
rebuilds its Matérn-3/2 model at the chosen λ, corner and σ² and draws 100 posterior paths of
the tyre forces (:func:`vbi.identification.road.posterior_draws`), then prints per octave band
of frequency, both axles together:

- ``spread / error``: the draws' power about the identified mean over the power of the mean's
  error (identified − true), Hann-windowed periodograms summed over the band and the seeds (1:
  calibrated there; above 1 the band is wider than the error);
- ``error share``: the band's share of the error power (where the coverage is decided);
- ``true slope``: the true force's spectral slope ``d log S / d log f`` across the band (the
  Matérn-3/2 prior is flat below its corner and ``f⁻⁴`` above it);

and per speed the force-band coverage and the corner frequency chosen.

    python studies/force_spectrum_calibration.py [--speeds 10,22,30] [--road-class A]
        [--seeds 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

from vbi.identification import latent, road
from vbi.study.cases import BAND_Z, crossing_of
from vbi.study.uncertainty import crossing_case

#: Octave band edges [Hz].
EDGES = (0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0, 256.0)
#: Posterior draws of the forces.
DRAWS = 100


def _power(signal: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies [Hz] and the Hann-windowed periodogram summed over the last axis's
    columns of ``signal`` (n_samples, ...)."""
    n = signal.shape[0]
    window = np.hanning(n)
    spectrum = np.abs(np.fft.rfft(signal * window.reshape(-1, *[1] * (signal.ndim - 1)),
                                  axis=0))**2
    return np.fft.rfftfreq(n, 1.0 / fs), spectrum.reshape(spectrum.shape[0], -1).sum(axis=1)


def _crossing(road_class: str, speed: float, index: int) -> dict[str, np.ndarray | float]:
    """Band powers of the spread and the error, the true force's, and the coverage."""
    crossing = crossing_of(crossing_case(road_class, 25, index, speed, variants=("matern",)))
    crossing = dataclasses.replace(crossing, identification={
        **crossing.identification, "lam": "matern-ml", "method": "matern"})
    result = crossing.run()
    identified, measurement = result.identification, result.measurement
    vehicle = crossing.measured_vehicle
    truth = result.truth("tyre_force")
    corner = float(identified.info["corner_frequency"])
    model = latent.latent_force_model(vehicle, measurement.sensors, measurement.fs, corner,
                                      corner)
    draws = road.posterior_draws(model, measurement.signals, identified.lam,
                                 identified.info["noise_variance"], DRAWS, seed=index,
                                 rows=model.force_rows)  # (draws, n_samples, n_axles)
    mean = draws.mean(axis=0)
    frequency, spread = _power(np.moveaxis(draws - mean, 0, -1), measurement.fs)
    _, error = _power(identified.forces - truth, measurement.fs)
    _, true = _power(truth - truth.mean(axis=0), measurement.fs)
    bands = [(frequency >= a) & (frequency < b) for a, b in zip(EDGES[:-1], EDGES[1:],
                                                                 strict=True)]
    inside = np.abs(identified.forces - truth) <= BAND_Z * identified.force_std
    return {"spread": np.array([spread[b].sum() for b in bands]) / DRAWS,
            "error": np.array([error[b].sum() for b in bands]),
            "true": np.array([true[b].mean() for b in bands]),
            "coverage": float(inside.mean()), "corner": corner,
            "mean_matches": float(np.max(np.abs(mean - identified.forces))
                                  / np.max(np.abs(truth)))}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speeds", default="10,22,30", help="[m/s], comma-separated")
    parser.add_argument("--road-class", default="A", help="ISO 8608 class (default A)")
    parser.add_argument("--seeds", type=int, default=3, help="crossings per speed")
    args = parser.parse_args(argv)
    try:
        speeds = [float(text) for text in args.speeds.split(",")]
    except ValueError:
        parser.error(f"--speeds must be numbers separated by commas, got {args.speeds!r}")
    if args.seeds < 1 or not all(s > 0.0 for s in speeds):
        parser.error("--seeds must be >= 1 and every speed > 0")
    for speed in speeds:
        runs = [_crossing(args.road_class, speed, k) for k in range(args.seeds)]
        spread = sum(run["spread"] for run in runs)
        error = sum(run["error"] for run in runs)
        true = sum(run["true"] for run in runs)
        corners = ", ".join(f"{run['corner']:.1f}" for run in runs)
        print(f"{speed:g} m/s, class {args.road_class}: force bands cover "
              f"{100 * np.mean([run['coverage'] for run in runs]):.1f} %, corner {corners} Hz "
              f"(draws' mean against the identified: "
              f"{max(run['mean_matches'] for run in runs):.1e} of the peak)")
        print("  band [Hz] | spread / error | error share | true slope")
        for k, (a, b) in enumerate(zip(EDGES[:-1], EDGES[1:], strict=True)):
            slope = (f"{np.log(true[k + 1] / true[k]) / np.log(2.0):+.1f}"
                     if k + 1 < len(true) else "")
            print(f"  {a:g}–{b:g} | {spread[k] / error[k]:.2f} | "
                  f"{100 * error[k] / error.sum():.1f} % | {slope}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
