"""The paper's Figures 5–11: accelerations, forces and profiles of one crossing per class.

The half-car over the 25 m bridge, Wilson-θ data, SNR 20 dB, the first seed of each class of
the Table 4 grid (the same profile and noise as that grid's seed 0).
"""

from __future__ import annotations

from pathlib import Path

from vbi.study.cases import CrossingCase
from vbi.study.grid import CLASSES, TABLE5_SPAN, grid_case
from vbi.study.report import Table, figure, save_figure

__all__ = ["figures_cases", "figures_report"]

#: Paper figure numbers of the profile figures, per class.
_PROFILE_FIGURE = {"A": 7, "B": 8, "C": 9, "D": 10, "E": 11}


def figures_cases(quick: bool) -> list[CrossingCase]:
    """One case per class with its time series (same for both sizes)."""
    return [grid_case(c, TABLE5_SPAN, 0, "wilson", keep_arrays=True) for c in CLASSES]


def _acceleration_figure(arrays, path: Path) -> None:
    fig, axes = figure(1, 1, size=(8.0, 3.5))
    ax = axes[0, 0]
    time = arrays["time"]
    ax.plot(time, arrays["signals"][:, 0], linewidth=0.5, label="noisy (SNR 20 dB)")
    ax.plot(time, arrays["true_signals"][:, 0], linewidth=0.8, label="clean")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("body acceleration above axle 1 [m/s²]")
    ax.set_title("Figure 5: measured acceleration, 25 m bridge, class A")
    ax.legend()
    save_figure(fig, path)


def _force_figure(arrays, path: Path) -> None:
    fig, axes = figure(2, 1, size=(8.0, 3.0))
    time = arrays["time"]
    for axle in (0, 1):
        ax = axes[axle, 0]
        ax.plot(time, 1e-3 * arrays["true_force"][:, axle], linewidth=0.8, label="true")
        ax.plot(time, 1e-3 * arrays["force"][:, axle], linewidth=0.8,
                label="identified")
        ax.set_ylabel(f"axle {axle + 1} dynamic force [kN]")
        ax.legend()
    axes[1, 0].set_xlabel("time [s]")
    axes[0, 0].set_title("Figure 6: dynamic axle forces, 25 m bridge, class A")
    save_figure(fig, path)


def _profile_figure(arrays, road_class: str, path: Path) -> None:
    from vbi.plotting import plot_profiles, plot_psd
    from vbi.profiles import Profile

    x = arrays["scored_x_axle2"]
    profiles = [Profile(x, arrays["scored_true_axle2"]),
                Profile(x, arrays["scored_identified_axle2"])]
    fig, axes = figure(1, 2, size=(6.0, 4.0))
    plot_profiles(profiles, ["true", "identified"], ax=axes[0, 0])
    plot_psd(profiles, ["true", "identified"], ax=axes[0, 1])
    axes[0, 0].set_title(f"Figure {_PROFILE_FIGURE[road_class]}(a): class {road_class}, wheel 2")
    axes[0, 1].set_title(f"Figure {_PROFILE_FIGURE[road_class]}(b): PSD")
    save_figure(fig, path)


def _lcurve_figure(arrays, path: Path) -> None:
    from vbi.plotting import plot_lcurve

    fig, axes = figure(1, 1, size=(5.0, 4.0))
    ax = axes[0, 0]
    corner = int(arrays["lcurve_corner"])
    plot_lcurve(arrays["lcurve_residual_norm"], arrays["lcurve_solution_norm"], corner=corner,
                ax=ax)
    ax.set_title(f"L-curve, 25 m bridge, class A; corner λ = {arrays['lcurve_lam'][corner]:.3g}")
    save_figure(fig, path)


def figures_report(results, folder: Path, quick: bool) -> str:
    """Draw Figures 5–11 (and the L-curve of Figure 6's run); list them in the report."""
    cases = figures_cases(quick)
    first = results[cases[0]].arrays
    _acceleration_figure(first, folder / "figure05_acceleration.png")
    _force_figure(first, folder / "figure06_forces.png")
    lines = ["Half-car over the 25 m bridge, Wilson-θ data, SNR 20 dB, seed 0 of each class of "
             "the Table 4 grid. Compare with the paper's Figures 5–11 (shapes only: the paper's "
             "profiles are other realisations of the same classes).", "",
             "![Figure 5](figure05_acceleration.png)", "", "![Figure 6](figure06_forces.png)", ""]
    if "lcurve_lam" in first:
        _lcurve_figure(first, folder / "lcurve_class_A.png")
        lines += ["![L-curve](lcurve_class_A.png)", ""]
    table = Table(["class", "figure", "force RMSE axle 1 [%]", "force RMSE axle 2 [%]",
                   "profile RMSE wheel 2 [mm]", "IRI true [m/km]", "IRI identified [m/km]"])
    for case in cases:
        result = results[case]
        name = f"figure{_PROFILE_FIGURE[case.road_class]:02d}_class_{case.road_class}.png"
        _profile_figure(result.arrays, case.road_class, folder / name)
        lines += [f"![class {case.road_class}]({name})", ""]
        m = result.metrics
        table.add(case.road_class, _PROFILE_FIGURE[case.road_class], m["force_rmse_axle1"],
                  m["force_rmse_axle2"], 1e3 * m["profile_rmse_axle2"], m["iri_true_axle2"],
                  m["iri_identified_axle2"])
    lines[2:2] = [table.write(folder, "figures_runs"), ""]
    return "\n".join(lines)
