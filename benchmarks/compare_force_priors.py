"""Which force prior fits: log marginal likelihood, force RMSE and band coverage (issue 16).

Default crossing (half-car, span25, ISO class A, 22 m/s, 1000 Hz, Wilson-θ data, SNR 20 dB).
For each prior family of :mod:`vbi.identification.latent` and each corner frequency of
:func:`vbi.identification.latent.corner_grid` (plus the low corner ``f_L`` given), the
maximum over the default λ grid of ``log p(d | λ, f_c, f_L)`` (σ² profiled out), and at the
best λ the force RMSE [%] (Table 4 measure) and the share of samples whose true force lies in
the ±1.96 σ band. A corner of 0.4 fs with ``f_L = 0`` is close to the random walk of Eq. (11).
Differences of log p between families are likelihood ratios of the same data: a difference
above ≈ 3 is decisive at the 95 % level for one extra parameter (Wilks, χ²₁).

With ``--zero-ratios``, the Matérn poles (``f_L = f_c``) with a zero ``f_z`` = ratio × ``f_c``
beside every corner (the ``"matern-tail"`` family: ``f⁻²`` above ``f_z``). Last, the two
registered searches (``lam="matern-ml", method="matern"`` and ``lam="matern-tail-ml",
method="matern-tail"``) through :func:`vbi.identify`, with their CPU times (after one
warm-up identification that compiles the kernels) and the log likelihood ratio.

``--study-crossings`` instead compares the two searches on 21 crossings of ``vbi study
uncertainty_subset`` (the first seed of each grid cell, and the sweep's 30 m/s crossings).

    python benchmarks/compare_force_priors.py [--low-corners 0,3,10] [--zero-ratios 1,2,4,8]
    python benchmarks/compare_force_priors.py --study-crossings
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

import vbi
from vbi.identification import default_lam_grid, latent, road


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--low-corners", default="0,matern",
                        help="comma-separated f_L [Hz] to try beside every f_c; 'matern' "
                             "for f_L = f_c (default: 0,matern)")
    parser.add_argument("--zero-ratios", default="",
                        help="comma-separated f_z / f_c to try with the Matérn poles (f_L = "
                             "f_c) beside every f_c: the zero of the f⁻² tail (default: none)")
    parser.add_argument("--study-crossings", action="store_true",
                        help="instead: the log likelihood ratio of the matern-tail-ml and "
                             "matern-ml searches on crossings of vbi study uncertainty_subset "
                             "(seed 0 of each grid cell, and the sweep's 30 m/s crossings)")
    args = parser.parse_args(argv)
    if args.study_crossings:
        return _study_crossings()
    scenario = vbi.Scenario.from_names("halfcar", "span25", road_class="A", seed=0)
    response = vbi.simulate(scenario, solver="wilson")
    measurement = response.measure(snr_db=20.0, seed=1)
    vehicle, data, truth = scenario.vehicle, measurement.signals, response.tyre_force
    grid = default_lam_grid(vehicle)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}; "
          f"{measurement.n_samples} samples")
    _true_force_slopes(truth, measurement.fs)
    print(f"{'f_L [Hz]':>9s} {'f_c [Hz]':>9s} {'f_z [Hz]':>9s} {'max log p':>11s} "
          f"{'λ':>10s} {'RMSE [%]':>9s} {'coverage':>9s}")
    started = time.process_time()
    triples = [(corner if low == "matern" else float(low), corner, math.inf)
               for low in args.low_corners.split(",")
               for corner in latent.corner_grid(measurement.fs)]
    triples += [(corner, corner, float(ratio) * corner)
                for ratio in filter(None, args.zero_ratios.split(","))
                for corner in latent.corner_grid(measurement.fs)]
    for f_l, corner, f_z in triples:
        if f_l > corner:
            continue
        model = latent.latent_force_model(vehicle, measurement.sensors, measurement.fs,
                                          corner, f_l, f_z)
        scores, _ = latent.log_likelihood(model, data, grid)
        lam = float(grid[np.argmax(scores)])
        posterior = road.smooth(model, data, lam)
        forces = posterior.states @ model.force_rows.T
        maps = model.force_rows @ model.observable_basis
        std = np.sqrt(np.einsum("ai,jik,ak->ja", maps, posterior.observable_covariance,
                                maps))
        rmse = float(np.mean(vbi.force_rmse_percent(forces, truth)))
        inside = float((np.abs(forces - truth) <= 1.959964 * std)[1:].mean())
        print(f"{f_l:9.2f} {corner:9.2f} {f_z:9.1f} {scores.max():11.1f} {lam:10.3g} "
              f"{rmse:9.3f} {100 * inside:8.1f}%")
    print(f"CPU {time.process_time() - started:.1f} s")
    print("\nThe registered searches through vbi.identify (rule '<method>-ml', then the method):")
    print(f"{'method':>12s} {'f_c [Hz]':>9s} {'f_z [Hz]':>9s} {'max log p':>11s} {'λ':>10s} "
          f"{'RMSE [%]':>9s} {'coverage':>9s} {'CPU [s]':>8s}")
    vbi.identify(measurement, vehicle, lam="matern-ml", method="matern")  # compile, warm up
    best = {}
    for method in ("matern", "matern-tail"):
        started = time.process_time()
        result = vbi.identify(measurement, vehicle, lam=f"{method}-ml", method=method)
        cpu = time.process_time() - started
        rmse = float(np.mean(vbi.force_rmse_percent(result.forces, truth)))
        inside = float((np.abs(result.forces - truth) <= 1.959964 * result.force_std)[1:].mean())
        best[method] = result.scores[f"{method}-ml"].max()
        print(f"{method:>12s} {result.info['corner_frequency']:9.2f} "
              f"{result.info['zero_frequency']:9.1f} {best[method]:11.1f} {result.lam:10.3g} "
              f"{rmse:9.3f} {100 * inside:8.1f}% {cpu:8.1f}")
    print(f"log likelihood ratio, matern-tail over matern: "
          f"{best['matern-tail'] - best['matern']:+.1f}")
    return 0


def _study_crossings() -> int:
    """Print ``max log p`` of the ``"matern-ml"`` and ``"matern-tail-ml"`` searches, their
    difference and the tail's chosen model on crossings of the uncertainty study's subset."""
    from vbi.identification.registry import Problem
    from vbi.identification.statespace import vehicle_state_space
    from vbi.study import cases, uncertainty

    design = uncertainty._DESIGNS["subset", False]
    chosen = uncertainty._grid(design)[::design.seeds]  # the first seed of each cell
    chosen += [case for case in uncertainty._sweep(design) if case.speed == 30.0]
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}; "
          f"{len(chosen)} crossings")
    started = time.process_time()
    ratios = []
    for case in chosen:
        crossing = cases.crossing_of(case)
        measurement = crossing.measure(crossing.simulate())
        vehicle = crossing.measured_vehicle
        problem = Problem(system=vehicle_state_space(vehicle, measurement.sensors,
                                                     measurement.fs),
                          data=measurement.signals, vehicle=vehicle, initial_state=None,
                          initial_force_known=False)
        grid = default_lam_grid(vehicle)
        matern = latent.choose_matern(problem, grid).scores.max()
        tail = latent.choose_matern_tail(problem, grid).scores.max()
        search = latent._SEARCHES["matern-tail"]
        best = search.models[np.unravel_index(np.argmax(search.values),
                                              search.values.shape)[0]]
        ratios.append(tail - matern)
        print(f"{case.bridge} {case.road_class} {case.speed:g} m/s: max log p matern "
              f"{matern:.1f}, matern-tail {tail:.1f}, ratio {tail - matern:+.2f}; tail's "
              f"f_c {best.corner_frequency:.2f} Hz, f_z / f_c "
              f"{best.zero_frequency / best.corner_frequency:g}")
    ratios = np.array(ratios)
    print(f"log likelihood ratio: median {np.median(ratios):.2f}, max {ratios.max():.2f}; "
          f"decisive (2 Δ > χ²₁(0.99) = 6.63) in {np.sum(2 * ratios > 6.63)} of {ratios.size}; "
          f"CPU {time.process_time() - started:.0f} s")
    return 0


def _true_force_slopes(force: np.ndarray, fs: float) -> None:
    """Print the true dynamic tyre force's spectrum per octave band (Welch, 1024 samples,
    mean removed) and its slope d log S / d log f between neighbouring bands: what shape a
    force prior should have (f⁻² is the ISO road's slope in time, f⁻⁴ the Matérn-3/2's)."""
    import scipy.signal

    f, psd = scipy.signal.welch(force - force.mean(axis=0), fs=fs, nperseg=1024, axis=0)
    edges = [3.0, 6.0, 12.0, 24.0, 48.0, 96.0, 192.0]
    pairs = list(zip(edges[:-1], edges[1:], strict=True))
    bands = [psd[(f >= a) & (f < b)].mean(axis=0) for a, b in pairs]
    print("true tyre force, PSD [N²/Hz] per octave band and slope to the next band (axles):")
    for k, (a, b) in enumerate(pairs):
        line = f"  {a:5.0f}–{b:3.0f} Hz  " + "  ".join(f"{x:9.3g}" for x in bands[k])
        if k + 1 < len(bands):
            slope = np.log(bands[k + 1] / bands[k]) / np.log(2.0)
            line += "   slope " + "  ".join(f"{x:+5.2f}" for x in slope)
        print(line)


if __name__ == "__main__":
    raise SystemExit(main())
