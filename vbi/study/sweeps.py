"""Sweeps beyond the paper: vehicle speed, and the vehicle (V1 / V2, tyre-stiffness mismatch).

* ``speed``: the half-car over the 25 m bridge at 10–30 m/s (the paper: 22 m/s only).
* ``vehicles``: lab-v1 against lab-v2 at 0.93 m/s sampled at the paper's 100 Hz and at
  1000 Hz (does sampling, or the vehicle, decide the lab ranking?), and the half-car
  identified with a model whose tyre stiffnesses are off by −10 % / +10 % (the simulation
  always uses the true vehicle).

Profiles share the seeds of the Table 4 grid / the lab study, so the unchanged cases are cache
hits of those studies.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vbi.seeds import derived_seed
from vbi.study.cases import CrossingCase, LabCase
from vbi.study.grid import TABLE5_SPAN, grid_case
from vbi.study.lab import lab_case
from vbi.study.report import Table, figure, pm, save_figure

__all__ = ["speed_cases", "speed_report", "vehicles_cases", "vehicles_report"]

SPEEDS = (10.0, 15.0, 20.0, 25.0, 30.0)
SPEED_CLASSES = {True: ("A",), False: ("A", "C")}
SPEED_SEEDS = {True: 1, False: 10}


def _speed_case(road_class: str, speed: float, index: int) -> CrossingCase:
    return CrossingCase(
        vehicle="halfcar", bridge=f"span{TABLE5_SPAN}", road_class=road_class,
        profile_seed=derived_seed("profile", road_class, index),
        noise_seed=derived_seed("noise speed", road_class, speed, index),
        solver="wilson", speed=speed,
    )


def speed_cases(quick: bool) -> list[CrossingCase]:
    """Classes × speeds × seeds."""
    return [_speed_case(c, s, k) for c in SPEED_CLASSES[bool(quick)] for s in SPEEDS
            for k in range(SPEED_SEEDS[bool(quick)])]


def _crossing_scores(results, cases) -> list[str]:
    """Force RMSE per axle, wheel-2 profile RMSE and IRI error, each mean ± std."""
    def values(name):
        return np.array([results[c].metrics[name] for c in cases])

    iri_error = values("iri_error_axle2")
    return [pm(values("force_rmse_axle1")), pm(values("force_rmse_axle2")),
            pm(1e3 * values("profile_rmse_axle2")), pm(iri_error, 1)]


_SCORES = ["force RMSE axle 1 [%]", "force RMSE axle 2 [%]", "profile RMSE wheel 2 [mm]",
           "IRI error wheel 2 [%]"]


def speed_report(results, folder: Path, quick: bool) -> str:
    """Scores against speed."""
    seeds = SPEED_SEEDS[bool(quick)]
    table = Table(["class", "speed [m/s]", *_SCORES])
    fig, axes = figure(1, 1, size=(6.0, 4.0))
    for c in SPEED_CLASSES[bool(quick)]:
        means = []
        for s in SPEEDS:
            cases = [_speed_case(c, s, k) for k in range(seeds)]
            table.add(c, s, *_crossing_scores(results, cases))
            means.append([np.mean([results[case].metrics[f"force_rmse_axle{a}"]
                                   for case in cases]) for a in (1, 2)])
        means = np.array(means)
        for a in (0, 1):
            axes[0, 0].plot(SPEEDS, means[:, a], "o-", label=f"class {c}, axle {a + 1}")
    axes[0, 0].set_xlabel("speed [m/s]")
    axes[0, 0].set_ylabel("force RMSE [%]")
    axes[0, 0].set_title("Force RMSE against speed, 25 m bridge")
    axes[0, 0].legend()
    save_figure(fig, folder / "speed_force_rmse.png")
    return "\n".join([
        f"Half-car over the 25 m bridge, 100 m approach, Wilson-θ data, 1000 Hz, SNR 20 dB, "
        f"L-curve λ; mean ± std over {seeds} seeds (the paper uses 22 m/s only).", "",
        table.write(folder, "speed"), "", "![force RMSE against speed](speed_force_rmse.png)", "",
    ])


TYRE_FACTORS = (0.9, 1.0, 1.1)
MISMATCH_CLASSES = {True: ("A",), False: ("A", "C", "E")}
VEHICLE_SEEDS = {True: 1, False: 10}
LAB_COMPARISON_SPEED = 0.93
LAB_RATES = (100.0, 1000.0)


def _mismatch_case(road_class: str, factor: float, index: int) -> CrossingCase:
    return grid_case(road_class, TABLE5_SPAN, index, "wilson", tyre_factor=factor)


def _rate_case(vehicle: str, fs: float, index: int) -> LabCase:
    if fs == 100.0:
        return lab_case(vehicle, LAB_COMPARISON_SPEED, index)
    return lab_case(vehicle, LAB_COMPARISON_SPEED, index, fs=fs, substeps=1)


def vehicles_cases(quick: bool) -> list[CrossingCase | LabCase]:
    """Tyre-stiffness mismatch on the half-car, and V1 / V2 at two sampling rates."""
    seeds = range(VEHICLE_SEEDS[bool(quick)])
    return ([_mismatch_case(c, f, k) for c in MISMATCH_CLASSES[bool(quick)]
             for f in TYRE_FACTORS for k in seeds]
            + [_rate_case(v, fs, k) for v in ("lab-v1", "lab-v2") for fs in LAB_RATES
               for k in seeds])


def vehicles_report(results, folder: Path, quick: bool) -> str:
    """Mismatch table and V1 / V2 table."""
    seeds = VEHICLE_SEEDS[bool(quick)]
    mismatch = Table(["class", "tyre stiffness in the model", *_SCORES])
    for c in MISMATCH_CLASSES[bool(quick)]:
        for f in TYRE_FACTORS:
            cases = [_mismatch_case(c, f, k) for k in range(seeds)]
            mismatch.add(c, f"{f:g} × true", *_crossing_scores(results, cases))
    spread = max(
        np.ptp([results[_mismatch_case(c, f, k)].metrics[f"force_rmse_axle{a}"]
                for f in TYRE_FACTORS])
        for c in MISMATCH_CLASSES[bool(quick)] for k in range(seeds) for a in (1, 2))
    if spread < 1e-6:
        force_note = (f"The force RMSE does not change with the tyre stiffness (largest change "
                      f"{spread:.1e} %): the tyres are the elements whose forces are identified, "
                      "so K_t enters only the profile, w_v = y_u − F_t / K_t (Eq. 3).")
    else:
        force_note = f"The force RMSE changes by up to {spread:.2f} % with the tyre stiffness."
    rates = Table(["vehicle", "fs [Hz]", "profile RMSE [mm]", "profile RMSE [% of rms]",
                   "PSD log10 error"])
    for v in ("lab-v1", "lab-v2"):
        for fs in LAB_RATES:
            def get(name, v=v, fs=fs):
                return np.array([results[_rate_case(v, fs, k)].metrics[name]
                                 for k in range(seeds)])
            rates.add(v, f"{fs:g}", pm(1e3 * get("profile_rmse_axle2"), 3),
                      pm(get("profile_rmse_percent_axle2"), 1), pm(get("psd_log_error"), 3))
    return "\n".join([
        f"Mean ± std over {seeds} seeds.", "",
        "## Tyre stiffness of the identification model off by ±10 %", "",
        "Half-car over the 25 m bridge, Wilson-θ data with the true vehicle, SNR 20 dB; the "
        "identification is given a vehicle whose tyre stiffnesses are scaled by the factor.", "",
        mismatch.write(folder, "vehicles_tyre_mismatch"), "", force_note, "",
        "## V1 against V2, 100 Hz against 1000 Hz", "",
        f"Simulated lab runs as in the `lab` study at {LAB_COMPARISON_SPEED} m/s, sampled at "
        "the paper's 100 Hz and at 1000 Hz (stand-in profile, see the lab report).", "",
        rates.write(folder, "vehicles_lab_rates"), "",
    ])
