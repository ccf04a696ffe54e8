"""Where the default identification's misfit sits on the uncertainty study's crossings (issue 16).

For ``--seeds`` crossings of the default cell (half-car, span 25, class A, 22 m/s, Wilson-θ
data with the study's step, SNR 20 dB), identified with the default Matérn-3/2 prior and 200
posterior draws, the script prints

* the force error's power per frequency band (Welch, both axles summed), as a share of its
  total: where the force RMSE comes from;
* ``z = (IRI_true − middle) / (half-width / 1.645)`` of the rear wheel's 90 % IRI interval with
  the scored stretch starting at 0, 20 and 40 m of the approach: whether the vehicle's start
  from rest (the identification's prior starts stationary) shifts the interval.

    python studies/default_misfit.py [--seeds 8]
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np
from scipy.signal import welch

from vbi.identification.posterior import draws_of
from vbi.identification.registry import DEFAULT_DRAWS
from vbi.metrics import iri
from vbi.profiles import Profile
from vbi.study.cases import IRI_LEVEL, crossing_of
from vbi.study.uncertainty import crossing_case

#: Frequency bands of the force error [Hz].
BANDS = ((0.0, 2.0), (2.0, 8.0), (8.0, 16.0), (16.0, 32.0), (32.0, 64.0), (64.0, np.inf))
#: Starts of the scored stretch [m from the start of the approach].
STARTS = (0.0, 20.0, 40.0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8, help="crossings (default 8)")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}")
    tail = 0.5 * (1.0 - IRI_LEVEL)
    power = np.zeros(len(BANDS))
    z: dict[float, list[float]] = {start: [] for start in STARTS}
    for k in range(args.seeds):
        case = crossing_case("A", 25, k, variants=("matern",))
        crossing = dataclasses.replace(
            crossing_of(case),
            identification={"lam": "matern-ml", "method": "matern", "draws": DEFAULT_DRAWS})
        result = crossing.run()
        identified = result.identification
        fs = result.measurement.fs
        f, spectrum = welch(identified.forces - result.truth("tyre_force"), fs=fs,
                            nperseg=1024, axis=0)
        spectrum = spectrum.sum(axis=1)
        power += [spectrum[(f >= low) & (f < high)].sum() for low, high in BANDS]
        rear = result.measurement.axle_positions.shape[1] - 1
        x = result.measurement.axle_positions[:, rear]
        x_a, x_b = result.scored_range()
        draws = draws_of(identified)[:, :, rear]
        truth = result.truth("contact_displacement")[:, rear]
        row = []
        for start in STARTS:
            on = (x >= x_a + start) & (x <= x_b)
            low, high = np.quantile([iri(Profile(x[on], draw[on])) for draw in draws],
                                    [tail, 1.0 - tail])
            true = iri(Profile(x[on], truth[on]))
            z[start].append((true - 0.5 * (low + high)) / (0.5 * (high - low) / 1.645))
            row.append(f"{z[start][-1]:+.2f}")
        print(f"seed {k}: z from " + ", ".join(f"{s:g} m {v}" for s, v in zip(STARTS, row,
                                                                           strict=True)),
              flush=True)
    share = power / power.sum()
    print("force error power per band: " + ", ".join(
        f"{low:g}–{high:g} Hz {100 * p:.1f} %" for (low, high), p in zip(BANDS, share,
                                                                      strict=True)))
    print("IRI interval z, mean over the crossings, by the scored stretch's start: " + ", ".join(
        f"{s:g} m {np.mean(v):+.2f} (sd {np.std(v, ddof=1) if len(v) > 1 else 0.0:.2f})"
        for s, v in z.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
