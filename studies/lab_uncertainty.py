"""The uncertainty priors on the laboratory runs: vehicles with damped contact elements.

The laboratory vehicles V1 and V2 ride on rigid wheels; their suspensions are the contact
elements (spring and damper, paper Eq. 3 ``k_c e + c_c ė = F``), so ``w_v`` is no combination of
the latent-force model's states. Since session 16 the default prior (Matérn-3/2, ``lam=
"matern-ml"``) draws their profiles (``Lᵀy`` and the forces drawn, each draw's deflection from its
forces: :func:`vbi.identification.latent._displacement_draws`), and the shared-road prior
(``lam="matern-shared-ml"``) carries each deflection as a state
(:func:`vbi.identification.shared_road.with_deflection_states`). For each vehicle, speed and
seed of the laboratory study (:func:`vbi.study.lab.lab_case`: 5.4 m beam, 100 Hz, SNR 20 dB,
unknown initial state, the drift correction between beam entry and exit), this identifies the
run with the study's own rule (the paper's L-curve, random-walk prior) and with the two priors
(200 draws each), and prints per cell (vehicle, speed) and variant:

- force RMSE [% of the peak dynamic force, mean of the axles];
- profile RMSE of the rear wheel on the beam [mm] (drift-corrected, as the study scores it);
- for the priors: force-band coverage (nominal 95 %, every sample) and profile-band coverage
  (nominal 95 %, both wheels on the beam, each draw and the truth referenced to their chord
  between beam entry and exit: :func:`vbi.study.cases.profile_band_inside`), as the
  mean over the seeds with a 95 % Student-t interval and a verdict against 90–98 %
  (``studies/cell_coverage.py``), and the median identification time [s] with the draws.

Usage: ``python studies/lab_uncertainty.py [--seeds N] [--node-spacing M]`` (default 10 seeds,
the laboratory study's; ``--node-spacing`` the shared road's node spacing [m] instead of its
default, :data:`vbi.identification.shared_road.NODE_SPACING` within
:data:`~vbi.identification.shared_road.NODE_SPACING_SHARE` of the axle spacing; about 0.5 s
of CPU a run and variant on the development machine).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from vbi.identification import shared_road
from vbi.identification.registry import DEFAULT_DRAWS
from vbi.study.cases import BAND_Z, crossing_of, profile_band_inside
from vbi.study.lab import LAB_SPEEDS, LAB_VEHICLES, lab_case

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cell_coverage import interval, verdict  # noqa: E402  (the sibling study's)

#: The priors compared with the laboratory study's L-curve: name -> (lam, method).
PRIORS = {"matern": ("matern-ml", "matern"), "matern-shared": ("matern-shared-ml",
                                                               "matern-shared")}


def _errors(result) -> dict[str, float]:
    """Force RMSE [%] and the rear wheel's profile RMSE [m] of one identified run."""
    scores = result.scores()
    rear = result.measurement.axle_positions.shape[1] - 1
    return {"force_rmse": float(np.mean(scores.force_rmse_percent)),
            "profile_rmse": float(scores.profile_rmse[rear])}


def _bands(result) -> dict[str, float]:
    """Coverage of the force bands and of the chord-referenced profile bands, and the time."""
    identified = result.identification
    true_force = result.truth("tyre_force")
    inside_force = np.abs(identified.forces - true_force) <= BAND_Z * identified.force_std
    inside_profile, _ = profile_band_inside(result)
    return {"force_coverage": float(np.mean(inside_force)),
            "profile_coverage": float(np.mean(inside_profile)),
            "time": float(result.times["identify"])}


def _scores(vehicle: str, speed: float, index: int) -> dict[str, dict[str, float]]:
    """The scores of one run by variant (module docstring)."""
    paper = crossing_of(lab_case(vehicle, speed, index)).run()  # the study's own (L-curve)
    scores = {"lcurve": _errors(paper)}
    for name, (lam, method) in PRIORS.items():
        result = paper.with_identification(lam=lam, method=method, draws=DEFAULT_DRAWS)
        scores[name] = _errors(result) | _bands(result)
    return scores


def _band_text(values: np.ndarray) -> str:
    mean, low, high = interval(values)
    return f"{100 * mean:.1f} % ({100 * low:.1f}–{100 * high:.1f} %, {verdict(low, high)})"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="seeds per vehicle and speed")
    parser.add_argument("--node-spacing", type=float, default=None,
                        help="the shared road's node spacing [m] (0: a node a sample)")
    args = parser.parse_args(argv)
    if args.node_spacing is not None:
        if not args.node_spacing >= 0.0:
            parser.error(f"--node-spacing must be >= 0 m, got {args.node_spacing}")
        shared_road.NODE_SPACING, shared_road.NODE_SPACING_SHARE = args.node_spacing, np.inf
    if args.seeds < 2:
        parser.error(f"--seeds must be at least 2 (an interval over the seeds), got "
                     f"{args.seeds}")
    started = time.perf_counter()
    print("cell | variant | force RMSE [%] | rear profile RMSE [mm] | force bands "
          "(95 % interval) | profile bands (95 % interval) | time [s]")
    pooled: dict[str, dict[str, list[float]]] = {}
    for vehicle in LAB_VEHICLES:
        for speed in LAB_SPEEDS:
            runs = [_scores(vehicle, speed, k) for k in range(args.seeds)]
            for variant in runs[0]:
                cell = {name: np.array([run[variant][name] for run in runs])
                        for name in runs[0][variant]}
                for name, values in cell.items():
                    pooled.setdefault(variant, {}).setdefault(name, []).extend(values)
                line = (f"{vehicle} {speed:g} m/s | {variant} | "
                        f"{cell['force_rmse'].mean():.2f} | "
                        f"{1e3 * cell['profile_rmse'].mean():.3f}")
                if "force_coverage" in cell:
                    line += (f" | {_band_text(cell['force_coverage'])} | "
                             f"{_band_text(cell['profile_coverage'])} | "
                             f"{np.median(cell['time']):.2f}")
                print(line, flush=True)
    for variant, values in pooled.items():
        line = (f"all {len(values['force_rmse'])} runs | {variant} | "
                f"{np.mean(values['force_rmse']):.2f} | "
                f"{1e3 * np.mean(values['profile_rmse']):.3f}")
        if "force_coverage" in values:
            line += (f" | {100 * np.mean(values['force_coverage']):.1f} % | "
                     f"{100 * np.mean(values['profile_coverage']):.1f} % | "
                     f"{np.median(values['time']):.2f}")
        print(line)
    print(f"wall time {time.perf_counter() - started:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
