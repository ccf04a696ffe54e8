"""The paper's theoretical grid (§3.1): Table 4, Table 5 and the identification accuracy study.

The grid is the half-car over a 100 m approach and a 15, 25 or 35 m bridge at 22 m/s, 1000 Hz,
ISO 8608 classes A–E, SNR 20 dB, with the "measured" accelerations from the Wilson-θ and the
Exudyn simulator. Each cell is run for several seeds; seed index ``k`` of class ``c`` gives the
same profile on every span and for both simulators (``derived_seed("profile", c, k)``), and the
noise depends on class, span and index (``derived_seed("noise", c, span, k)``), so the two
simulators see identical inputs. Table 5 and the accuracy study reuse these cases (and their
cache entries): Table 5 is the 25 m span with Wilson-θ data.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from vbi.profiles import ISO8608_CLASSES
from vbi.seeds import derived_seed
from vbi.study.cache import CaseResult
from vbi.study.cases import CrossingCase
from vbi.study.paper import (
    PAPER_SOURCE,
    PAPER_TABLE4,
    PAPER_TABLE4_SUMMARY,
    PAPER_TABLE5,
)
from vbi.study.report import Table, figure, mean_std, pm, save_figure

__all__ = ["CLASSES", "SOLVERS", "SPANS", "grid_cases", "seed_count"]

SPANS = (15, 25, 35)
CLASSES = ("A", "B", "C", "D", "E")
SOLVERS = ("wilson", "exudyn")
#: Seeds per cell: quick (CI) and full size.
SEEDS = {True: 2, False: 10}
#: IRI [m/km] per sqrt(G_d(n0) [m³]) of a Gaussian ISO 8608 profile (derived;
#: docs/architecture.md, "Derived reference values").
_GAUSSIAN_IRI = 543.0
#: The span of Table 5 (the paper's profile figures use the 25 m bridge, §3.1).
TABLE5_SPAN = 25


def seed_count(quick: bool) -> int:
    """Seeds per cell for the size."""
    return SEEDS[bool(quick)]


def grid_case(road_class: str, span: int, index: int, solver: str, **extra) -> CrossingCase:
    """The case of seed index ``index`` in cell (``road_class``, ``span``)."""
    return CrossingCase(
        vehicle="halfcar", bridge=f"span{span}", road_class=road_class,
        profile_seed=derived_seed("profile", road_class, index),
        noise_seed=derived_seed("noise", road_class, span, index),
        solver=solver, **extra,
    )


def grid_cases(quick: bool, solvers: tuple[str, ...] = SOLVERS,
               spans: tuple[int, ...] = SPANS) -> list[CrossingCase]:
    """Every case of the grid, solver by solver, class by class, span by span."""
    return [
        grid_case(c, span, k, solver)
        for solver in solvers for c in CLASSES for span in spans
        for k in range(seed_count(quick))
    ]


def _values(results: Mapping[CrossingCase, CaseResult], quick: bool, solver: str, road_class: str,
            span: int, metric: str) -> np.ndarray:
    return np.array([
        results[grid_case(road_class, span, k, solver)].metrics[metric]
        for k in range(seed_count(quick))
    ])


_SOLVER_TITLE = {"wilson": "Wilson-θ", "exudyn": "Exudyn"}
_MARKER = {"wilson": "o", "exudyn": "x"}


# ---------------------------------------------------------------------------------- Table 4
def table4_cases(quick: bool) -> list[CrossingCase]:
    """The Table 4 grid with both simulators."""
    return grid_cases(quick)


def _force_table(results, quick: bool, solver: str) -> tuple[Table, np.ndarray]:
    """Table 4 for one simulator, and the cell means, shape (classes, spans, axles) [%]."""
    header = ["class"] + [f"{s} m axle {a}" for s in SPANS for a in (1, 2)] + ["mean", "paper mean"]
    table = Table(header)
    means = np.zeros((len(CLASSES), len(SPANS), 2))
    for i, c in enumerate(CLASSES):
        cells = []
        for j, span in enumerate(SPANS):
            for a in (0, 1):
                values = _values(results, quick, solver, c, span, f"force_rmse_axle{a + 1}")
                means[i, j, a] = values.mean()
                cells.append(f"{pm(values)} ({PAPER_TABLE4[(c, span)][a]:.2f})")
        paper_mean = np.mean([PAPER_TABLE4[(c, s)] for s in SPANS])
        table.add(c, *cells, f"{means[i].mean():.2f}", f"{paper_mean:.2f}")
    return table, means


def _all_values(results, quick: bool, solver: str, metric_prefix: str) -> np.ndarray:
    """Every seed of every cell and axle, shape (classes, spans, 2, seeds)."""
    return np.array([[[
        _values(results, quick, solver, c, span, f"{metric_prefix}{a}") for a in (1, 2)]
        for span in SPANS] for c in CLASSES])


def table4_report(results, folder: Path, quick: bool) -> str:
    """Tables (per simulator), the comparison figure and the Markdown body of Table 4."""
    seeds = seed_count(quick)
    paper = np.array([[PAPER_TABLE4[(c, s)] for s in SPANS] for c in CLASSES])
    lines = [
        f"Force RMSE [%] of the identified dynamic axle forces (% of the peak true dynamic "
        f"force, the paper's measure): half-car, 100 m "
        f"approach, 22 m/s, 1000 Hz, SNR 20 dB, L-curve λ; mean ± std over {seeds} "
        f"profile/noise seeds per cell; in brackets the paper's value from a single profile "
        f"(source: {PAPER_SOURCE}).", "",
    ]
    summary = Table(["measured data", "grand mean [%]", "std of the 30 cell means [%]",
                     "std over all runs [%]", "max cell mean [%]", "cells > paper"])
    fig, axes = figure(1, 1, size=(6.0, 5.0))
    ax = axes[0, 0]
    for solver in SOLVERS:
        table, means = _force_table(results, quick, solver)
        lines += [f"## 'Measured' accelerations from {_SOLVER_TITLE[solver]}", "",
                  table.write(folder, f"table4_{solver}"), ""]
        every = _all_values(results, quick, solver, "force_rmse_axle")
        summary.add(_SOLVER_TITLE[solver], f"{means.mean():.2f}", f"{means.std(ddof=1):.2f}",
                    f"{every.std(ddof=1):.2f}", f"{means.max():.2f}",
                    f"{int((means > paper).sum())} / {means.size}")
        ax.plot(paper.ravel(), means.ravel(), _MARKER[solver], label=_SOLVER_TITLE[solver],
                fillstyle="none")
    summary.add("paper (one profile per cell)", f"{PAPER_TABLE4_SUMMARY['mean']:.2f}",
                f"{PAPER_TABLE4_SUMMARY['std']:.2f}", "—", f"{paper.max():.2f}", "—")
    limit = max(ax.get_xlim()[1], ax.get_ylim()[1])
    ax.plot([0, limit], [0, limit], color="0.5", linewidth=0.8, label="equal")
    ax.set_xlabel("paper's RMSE [%] (one profile)")
    ax.set_ylabel(f"our RMSE [%] (mean of {seeds} seeds)")
    ax.set_title("Table 4: force RMSE per cell and axle")
    ax.legend()
    save_figure(fig, folder / "table4_vs_paper.png")
    wilson = _all_values(results, quick, "wilson", "force_rmse_axle")
    exudyn = _all_values(results, quick, "exudyn", "force_rmse_axle")
    fallbacks = sum(int(results[c].metrics["lcurve_fallback"]) for c in table4_cases(quick))
    grand = wilson.mean()
    relation = "below" if grand < PAPER_TABLE4_SUMMARY["mean"] else "above"
    lines += [
        "## Summary", "", summary.write(folder, "table4_summary"), "",
        "![ours against the paper](table4_vs_paper.png)", "",
        "## Differences from the paper", "",
        f"- Our grand mean (Wilson-θ data) is {grand:.2f} %, {relation} the paper's "
        f"{PAPER_TABLE4_SUMMARY['mean']} %. The paper gives one profile per cell, so its "
        "spread over cells mixes the profile-to-profile scatter that our ± columns show; "
        "beyond that, the cause of a difference is not known (the paper does not give its "
        "λ values, grid or profiles).",
        f"- Wilson-θ against Exudyn data: the RMSE of the same run differs by "
        f"{np.abs(wilson - exudyn).mean():.3f} % on average (at most "
        f"{np.abs(wilson - exudyn).max():.3f} %): the two simulators' difference is far below "
        "the identification error.",
        f"- L-curve corner fallback (no clear corner) in {fallbacks} of "
        f"{len(table4_cases(quick))} runs.", "",
    ]
    return "\n".join(lines)


# ------------------------------------------------------------------------- accuracy (issue 4)
def accuracy_report(results, folder: Path, quick: bool) -> str:
    """Force RMSE and approach-profile RMSE per axle over the Table 4 grid."""
    seeds = seed_count(quick)
    lines = [
        f"Identification accuracy over the Table 4 grid (half-car, 22 m/s, 1000 Hz, SNR 20 dB, "
        f"L-curve λ), mean ± std over {seeds} seeds per cell. Force RMSE as Table 4 (the "
        "paper's value in brackets); profile RMSE of the identified profile under each wheel "
        "on the 100 m approach against the true road profile, in mm and in % of the true "
        "profile's rms (the paper gives no profile RMSE).", "",
    ]
    summary = Table(["measured data", "force RMSE grand mean [%]", "axle 1 [%]", "axle 2 [%]",
                     "profile RMSE axle 1 [mm]", "profile RMSE axle 2 [mm]",
                     "profile RMSE [% of rms]", "target met (≤ 7.77 / ≤ 5 %)"])
    for solver in SOLVERS:
        force = _all_values(results, quick, solver, "force_rmse_axle")
        profile = 1e3 * _all_values(results, quick, solver, "profile_rmse_axle")
        percent = _all_values(results, quick, solver, "profile_rmse_percent_axle")
        header = ["class", "span [m]", "force axle 1 [%]", "force axle 2 [%]",
                  "profile axle 1 [mm]", "profile axle 2 [mm]",
                  "profile axle 1 [%]", "profile axle 2 [%]"]
        table = Table(header)
        for i, c in enumerate(CLASSES):
            for j, span in enumerate(SPANS):
                paper = PAPER_TABLE4[(c, span)]
                table.add(c, span,
                          *(f"{pm(force[i, j, a])} ({paper[a]:.2f})" for a in (0, 1)),
                          *(pm(profile[i, j, a]) for a in (0, 1)),
                          *(pm(percent[i, j, a], 1) for a in (0, 1)))
        lines += [f"## 'Measured' accelerations from {_SOLVER_TITLE[solver]}", "",
                  table.write(folder, f"accuracy_{solver}"), ""]
        grand = force.mean()
        summary.add(_SOLVER_TITLE[solver], f"{grand:.2f}", pm(force[:, :, 0].ravel()),
                    pm(force[:, :, 1].ravel()), pm(profile[:, :, 0].ravel()),
                    pm(profile[:, :, 1].ravel()), pm(percent.ravel(), 1),
                    f"{'yes' if grand <= 7.77 else 'no'} / {'yes' if grand <= 5.0 else 'no'}")
    lines += ["## Summary (± is the std over all runs)", "",
              summary.write(folder, "accuracy_summary"), "",
              f"Paper: grand mean {PAPER_TABLE4_SUMMARY['mean']} %, std "
              f"{PAPER_TABLE4_SUMMARY['std']} % over its 30 values ({PAPER_SOURCE}).", ""]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------- Table 5
def table5_cases(quick: bool) -> list[CrossingCase]:
    """The 25 m span with Wilson-θ data (shared with Table 4)."""
    return grid_cases(quick, solvers=("wilson",), spans=(TABLE5_SPAN,))


def table5_report(results, folder: Path, quick: bool) -> str:
    """IRI of the true and identified profile under wheel 2 on the approach."""
    seeds = seed_count(quick)
    table = Table(["class", "true IRI [m/km]", "identified IRI [m/km]", "error [%]",
                   "abs. error [%]", "underestimated", "paper true", "paper identified",
                   "paper error [%]", "class-mean IRI ≈ 543 √G_d(n0)"])
    errors_all = []
    for c in CLASSES:
        true = _values(results, quick, "wilson", c, TABLE5_SPAN, "iri_true_axle2")
        found = _values(results, quick, "wilson", c, TABLE5_SPAN, "iri_identified_axle2")
        error = 100.0 * (found - true) / true
        errors_all.append(error)
        paper = PAPER_TABLE5[c]
        table.add(c, pm(true), pm(found), pm(error, 1), pm(np.abs(error), 1),
                  f"{int((found < true).sum())} / {seeds}", f"{paper[0]:.2f}",
                  f"{paper[1]:.2f}", f"-{paper[2]:.1f}",
                  f"{_GAUSSIAN_IRI * np.sqrt(ISO8608_CLASSES[c][1]):.2f}")
    errors_all = np.concatenate(errors_all)
    ratios = []
    for c in CLASSES:
        expected = _GAUSSIAN_IRI * np.sqrt(ISO8608_CLASSES[c][1])
        ours = _values(results, quick, "wilson", c, TABLE5_SPAN, "iri_true_axle2").mean()
        ratios.append(f"{c} {ours / expected:.2f} / {PAPER_TABLE5[c][0] / expected:.2f}")
    mean_abs, std_abs = mean_std(np.abs(errors_all))
    paper_mean = np.mean([v[2] for v in PAPER_TABLE5.values()])
    lines = [
        f"IRI (ASTM E1926) of the true and identified profile under wheel 2 on the 100 m "
        f"approach, half-car over the {TABLE5_SPAN} m bridge, Wilson-θ data, SNR 20 dB; "
        f"mean ± std over {seeds} seeds per class. Error = (identified − true) / true; the "
        f"paper ({PAPER_SOURCE}) reports one profile per class, all underestimated.", "",
        table.write(folder, "table5"), "",
        f"Mean absolute error over all runs: {mean_abs:.2f} ± {std_abs:.2f} % "
        f"(paper: {paper_mean:.1f} %, from one profile per class). Underestimated in "
        f"{int((errors_all < 0).sum())} of {errors_all.size} runs.", "",
        "Our true IRIs differ from the paper's because the profiles are other realisations of "
        "the classes. The last column is the IRI expected for a Gaussian profile at the "
        "class's geometric mean G_d(n0) (derived: docs/architecture.md, 'Derived reference "
        "values'); the true IRI over that value is, "
        f"ours (mean over seeds) / the paper's: {'; '.join(ratios)}. The relative error of "
        "the identified IRI is the comparable figure.",
        "",
    ]
    return "\n".join(lines)
