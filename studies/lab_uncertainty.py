"""Bands on the laboratory runs: the default prior on the vehicles with damped contact elements.

The laboratory vehicles V1 and V2 ride on rigid wheels; their suspensions are the contact
elements (spring and damper, paper Eq. 3 ``k_c e + c_c ė = F``), so ``w_v`` is no combination of
the latent-force model's states, and until session 16 the default prior (Matérn-3/2, ``lam=
"matern-ml"``) gave them force bands but no profile draws. Each draw's profile is now
``Lᵀy − e`` with ``e`` from the draw's forces (:func:`vbi.identification.latent.
_displacement_draws`). For each vehicle, speed and seed of the laboratory study
(:func:`vbi.study.lab.lab_case`: 5.4 m beam, 100 Hz, SNR 20 dB, unknown initial state, the
drift correction between beam entry and exit), this identifies the run with the study's own
rule (the paper's L-curve, random-walk prior) and with the default prior and 200 draws, and
prints per cell (vehicle, speed):

- force RMSE [% of the peak dynamic force, mean of the axles] of both;
- profile RMSE of the rear wheel on the beam [mm] of both (drift-corrected, as the study
  scores it);
- the default's force-band coverage (nominal 95 %, every sample) and profile-band coverage
  (nominal 95 %, both wheels on the beam, each draw and the truth referenced to their chord
  between beam entry and exit: :func:`vbi.identification.posterior.profile_bands`), as the
  mean over the seeds with a 95 % Student-t interval and a verdict against 90–98 %
  (``studies/cell_coverage.py``);
- the default's identification time [s] (with its draws).

Usage: ``python studies/lab_uncertainty.py [--seeds N]`` (default 10, the laboratory study's;
about 1 s of CPU a run on the development machine).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from vbi.identification.posterior import draws_of, profile_bands
from vbi.identification.registry import DEFAULT_DRAWS
from vbi.profiles import remove_chord
from vbi.study.cases import crossing_of
from vbi.study.lab import LAB_SPEEDS, LAB_VEHICLES, lab_case

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cell_coverage import interval, verdict  # noqa: E402  (the sibling study's)

#: Nominal level of the bands scored [-].
LEVEL = 0.95


def _scores(vehicle: str, speed: float, index: int) -> dict[str, float]:
    """The scores of one run (module docstring), keyed by name."""
    crossing = crossing_of(lab_case(vehicle, speed, index))
    paper = crossing.run()  # the laboratory study's identification (L-curve)
    default = paper.with_identification(lam="matern-ml", method="matern",
                                        draws=DEFAULT_DRAWS)
    identified = default.identification
    rear = paper.measurement.axle_positions.shape[1] - 1
    true_force = default.truth("tyre_force")
    inside_force = np.abs(identified.forces - true_force) <= 1.96 * identified.force_std
    x_a, x_b = default.scored_range()
    draws = draws_of(identified)
    inside_profile = []
    for axle in range(draws.shape[2]):
        x = default.measurement.axle_positions[:, axle]
        bands = profile_bands(x, draws[:, :, axle], x_a, x_b, level=LEVEL)
        truth = remove_chord(x, default.truth("contact_displacement")[:, axle],
                             *bands.reference)[(x >= x_a) & (x <= x_b)]
        inside_profile.append((truth >= bands.lower) & (truth <= bands.upper))
    paper_scores, default_scores = paper.scores(), default.scores()
    return {
        "paper_force_rmse": float(np.mean(paper_scores.force_rmse_percent)),
        "default_force_rmse": float(np.mean(default_scores.force_rmse_percent)),
        "paper_profile_rmse": float(paper_scores.profile_rmse[rear]),
        "default_profile_rmse": float(default_scores.profile_rmse[rear]),
        "force_coverage": float(np.mean(inside_force)),
        "profile_coverage": float(np.mean(np.concatenate(inside_profile))),
        "time": float(default.times["identify"]),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="seeds per vehicle and speed")
    args = parser.parse_args(argv)
    if args.seeds < 2:
        parser.error(f"--seeds must be at least 2 (an interval over the seeds), got "
                     f"{args.seeds}")
    started = time.perf_counter()
    print("cell | force RMSE: L-curve / default [%] | rear profile RMSE: L-curve / default "
          "[mm] | force bands (95 % interval) | profile bands (95 % interval) | time [s]")
    pooled: dict[str, list[float]] = {}
    for vehicle in LAB_VEHICLES:
        for speed in LAB_SPEEDS:
            runs = [_scores(vehicle, speed, k) for k in range(args.seeds)]
            cell = {name: np.array([run[name] for run in runs]) for name in runs[0]}
            for name, values in cell.items():
                pooled.setdefault(name, []).extend(values.tolist())
            bands = []
            for name in ("force_coverage", "profile_coverage"):
                mean, low, high = interval(cell[name])
                bands.append(f"{100 * mean:.1f} % ({100 * low:.1f}–{100 * high:.1f} %, "
                             f"{verdict(low, high)})")
            print(f"{vehicle} {speed:g} m/s | {cell['paper_force_rmse'].mean():.2f} / "
                  f"{cell['default_force_rmse'].mean():.2f} | "
                  f"{1e3 * cell['paper_profile_rmse'].mean():.3f} / "
                  f"{1e3 * cell['default_profile_rmse'].mean():.3f} | {bands[0]} | {bands[1]}"
                  f" | {np.median(cell['time']):.2f}", flush=True)
    mean = {name: float(np.mean(values)) for name, values in pooled.items()}
    print(f"all {len(pooled['time'])} runs | {mean['paper_force_rmse']:.2f} / "
          f"{mean['default_force_rmse']:.2f} | {1e3 * mean['paper_profile_rmse']:.3f} / "
          f"{1e3 * mean['default_profile_rmse']:.3f} | {100 * mean['force_coverage']:.1f} % | "
          f"{100 * mean['profile_coverage']:.1f} % | {np.median(pooled['time']):.2f}")
    print(f"wall time {time.perf_counter() - started:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
