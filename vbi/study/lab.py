"""The laboratory experiment, simulated (paper §2.2 and §3.2, Figures 12–15).

Vehicles lab-v1 and lab-v2 cross the 5.4 m lab beam at 0.46, 0.93 and 1.63 m/s; the two
accelerometers sit at the axle centres (``body1``, ``body2``: for these rigid-wheel vehicles the
body points above the axles); 100 Hz sampling; SNR 20 dB. The record starts when the front axle
reaches the beam, so the identification starts from an unknown vehicle state
(``initial_state="unknown"``) and applies the paper's linear drift correction between bridge
entry and exit. The profile scored is the one under wheel 2 on the beam: road plus beam
deflection under the wheel (Eq. 4).

The paper's scaled track profile (its Figure 3) is not available as data. The stand-in is an
ISO 8608 class A realisation scaled geometrically by 0.4 / 4.75 (lab axle spacing over the
half-car's) in length and height (:func:`vbi.study.cases.lab_profile`), a different profile per
seed. The trends the paper reports (lower speed better; V1 better than V2) are checked from the
computed errors, never assumed.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from vbi.seeds import derived_seed
from vbi.study.cases import LAB_LAM_FACTOR, LAB_PSD_BAND, LAB_SCALE, LabCase
from vbi.study.report import Table, figure, mean_std, pm, save_figure

__all__ = ["LAB_SPEEDS", "LAB_VEHICLES", "lab_case", "lab_cases", "lab_report"]

LAB_VEHICLES = ("lab-v1", "lab-v2")
#: Paper §2.2: S1, S2, S3 [m/s].
LAB_SPEEDS = (0.46, 0.93, 1.63)
SEEDS = {True: 2, False: 10}
_TITLE = {"lab-v1": "V1", "lab-v2": "V2"}
#: Paper figure numbers (profiles, PSDs) per vehicle.
_FIGURES = {"lab-v1": (12, 13), "lab-v2": (14, 15)}


def lab_case(vehicle: str, speed: float, index: int, **extra) -> LabCase:
    """Seed index ``index`` of one vehicle and speed (the profile depends on the index only)."""
    return LabCase(
        vehicle=vehicle, speed=speed, profile_seed=derived_seed("lab profile", index),
        noise_seed=derived_seed("lab noise", vehicle, speed, index),
        keep_arrays=index == 0, **extra,
    )


def lab_cases(quick: bool) -> list[LabCase]:
    """Every vehicle, speed and seed."""
    return [lab_case(v, s, k) for v in LAB_VEHICLES for s in LAB_SPEEDS
            for k in range(SEEDS[bool(quick)])]


def _metric(results, quick: bool, vehicle: str, speed: float, name: str) -> np.ndarray:
    return np.array([results[lab_case(vehicle, speed, k)].metrics[name]
                     for k in range(SEEDS[bool(quick)])])


def _better(a: np.ndarray, b: np.ndarray) -> tuple[bool, bool]:
    """(mean of a < mean of b, and by more than twice the standard error of the difference)."""
    difference = b.mean() - a.mean()
    if a.size < 2:
        return bool(difference > 0.0), False
    error = math.sqrt(a.var(ddof=1) / a.size + b.var(ddof=1) / b.size)
    return bool(difference > 0.0), bool(difference > 2.0 * error)


def _verdict(checks: list[tuple[bool, bool]]) -> str:
    if all(holds for holds, _ in checks):
        strong = all(significant for _, significant in checks)
        return "holds" + (" (every step by more than 2 standard errors)" if strong else
                          " (but not every step by more than 2 standard errors)")
    failed = sum(not holds for holds, _ in checks)
    return f"does not hold ({failed} of {len(checks)} comparisons go the other way)"


def _trends(results, quick: bool, metric: str) -> list[str]:
    lines = []
    for vehicle in LAB_VEHICLES:
        values = [_metric(results, quick, vehicle, s, metric) for s in LAB_SPEEDS]
        checks = [_better(values[i], values[i + 1]) for i in range(len(values) - 1)]
        means = ", ".join(f"{s} m/s: {v.mean():.3g}" for s, v in zip(LAB_SPEEDS, values,
                                                                     strict=True))
        lines.append(f"- Lower speed better, {_TITLE[vehicle]} ({means}): {_verdict(checks)}.")
    checks = []
    parts = []
    for speed in LAB_SPEEDS:
        v1 = _metric(results, quick, "lab-v1", speed, metric)
        v2 = _metric(results, quick, "lab-v2", speed, metric)
        checks.append(_better(v1, v2))
        parts.append(f"{speed} m/s: {v1.mean():.3g} vs {v2.mean():.3g}")
    lines.append(f"- V1 better than V2 ({'; '.join(parts)}): {_verdict(checks)}.")
    return lines


def _figures(results, folder: Path) -> list[str]:
    from vbi.plotting import plot_psd
    from vbi.profiles import Profile

    lines = []
    for vehicle in LAB_VEHICLES:
        number_profile, number_psd = _FIGURES[vehicle]
        fig_p, axes_p = figure(len(LAB_SPEEDS), 1, size=(7.0, 2.6))
        fig_s, axes_s = figure(1, len(LAB_SPEEDS), size=(4.5, 4.0))
        for i, speed in enumerate(LAB_SPEEDS):
            arrays = results[lab_case(vehicle, speed, 0)].arrays
            ax = axes_p[i, 0]
            x = arrays["scored_x_axle2"]
            ax.plot(x, 1e3 * arrays["scored_true_axle2"], label="true")
            ax.plot(x, 1e3 * arrays["scored_identified_axle2"], label="identified")
            ax.set_ylabel("height [mm]")
            ax.set_title(f"{_TITLE[vehicle]}, {speed} m/s")
            ax.legend()
            profiles = [Profile(arrays["scored_x_axle2"], arrays["scored_true_axle2"]),
                        Profile(arrays["scored_x_axle2"], arrays["scored_identified_axle2"])]
            plot_psd(profiles, ["true", "identified"], ax=axes_s[0, i], iso_limits=False)
            axes_s[0, i].set_title(f"{_TITLE[vehicle]}, {speed} m/s")
        axes_p[-1, 0].set_xlabel("road coordinate [m] (beam from 1.0 to 6.4 m)")
        profile_name = f"figure{number_profile}_{vehicle}_profiles.png"
        psd_name = f"figure{number_psd}_{vehicle}_psd.png"
        save_figure(fig_p, folder / profile_name)
        save_figure(fig_s, folder / psd_name)
        lines += [f"![Figure {number_profile}]({profile_name})", "",
                  f"![Figure {number_psd}]({psd_name})", ""]
    return lines


def lab_report(results, folder: Path, quick: bool) -> str:
    """Tables, Figures 12–15 and the trend checks of the simulated lab experiment."""
    seeds = SEEDS[bool(quick)]
    table = Table(["vehicle", "speed [m/s]", "spatial step [mm]", "profile RMSE [mm]",
                   "profile RMSE [% of rms]", "correlation", "PSD log10 error",
                   "PSD resolution [cycle/m]", "λ used (median)", "L-curve fallbacks"])
    for vehicle in LAB_VEHICLES:
        for speed in LAB_SPEEDS:
            def get(name, v=vehicle, s=speed):
                return _metric(results, quick, v, s, name)
            table.add(_TITLE[vehicle], speed, f"{1e3 * get('spatial_step')[0]:.1f}",
                      pm(1e3 * get("profile_rmse_axle2"), 3),
                      pm(get("profile_rmse_percent_axle2"), 1),
                      pm(get("profile_correlation"), 3), pm(get("psd_log_error"), 3),
                      f"{get('psd_resolution')[0]:.3f}", f"{np.median(get('lam')):.3g}",
                      f"{int(get('lcurve_fallback').sum())} / {seeds}")
    rms = [_metric(results, quick, v, s, "profile_rmse_percent_axle2") for v in LAB_VEHICLES
           for s in LAB_SPEEDS]
    mean_all, std_all = mean_std(np.concatenate(rms))
    cases = lab_cases(quick)
    fallbacks = sum(int(results[c].metrics["lcurve_fallback"]) for c in cases)
    sensitivity = max(results[c].metrics["lam_sensitivity_percent"] for c in cases)
    lines = [
        "Simulated laboratory experiment (Wilson-θ, 10 substeps per sample): lab-v1 / lab-v2 "
        "over the 5.4 m lab beam, 100 Hz, SNR 20 dB, accelerometers at the axle centres, the "
        "record starting when the front axle enters the beam (identification with "
        "`initial_state=\"unknown\"` and the linear drift correction between bridge entry and "
        "exit), L-curve λ.", "",
        f"**Stand-in profile.** The paper's Figure 3 profile is not available as data: each seed "
        f"uses an ISO 8608 class A realisation scaled by {LAB_SCALE:.4f} (= 0.4 / 4.75 m) in "
        "length and height, with a 1 m track before the beam. Numbers are therefore not "
        "comparable one to one with the paper's Figures 12–15, only the trends are.", "",
        "**Scores** (profile under wheel 2 on the beam: road + beam deflection, each referenced "
        "to its chord between bridge entry and exit, the paper's drift correction): RMSE, RMSE "
        "in % of the true profile's rms, correlation, and the mean |log10| ratio of the Welch "
        f"PSDs over {LAB_PSD_BAND[0]:.2f}–{LAB_PSD_BAND[1]:g} cycle/m; mean ± std over {seeds} "
        "seeds.", "",
        table.write(folder, "lab"), "",
        f"All runs: profile RMSE {mean_all:.1f} ± {std_all:.1f} % of the true rms. L-curve "
        f"corner fallback (no clear corner) in {fallbacks} of {len(cases)} runs"
        + (": λ is the identification's fallback choice there, and the scores and trends below "
           "are those of that λ." if fallbacks else "."),
        f"Dividing or multiplying λ by {LAB_LAM_FACTOR:g} changes the profile RMSE of a run by "
        f"at most {sensitivity:.2g} % of itself: with the two accelerometers on the body above "
        "the axles of a vehicle without unsprung masses, the two body DOF give the two forces "
        "algebraically (M_v ÿ = −L F), so the regularisation has nothing to trade and the "
        "L-curve no corner. The profile error is then that of integrating the noisy "
        "accelerations twice from an unknown start, expected to grow with the length of the record "
        "(lower speed: longer record).", "",
        "## The paper's trends, checked on these numbers", "",
        "Profile RMSE [% of rms]:", "",
        *_trends(results, quick, "profile_rmse_percent_axle2"), "",
        "PSD log10 error:", "",
        *_trends(results, quick, "psd_log_error"), "",
        "## Figures", "",
        *_figures(results, folder),
    ]
    return "\n".join(lines)
