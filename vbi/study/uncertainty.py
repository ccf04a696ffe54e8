"""Uncertainty study (issue 16): priors and λ rules, their accuracy and the calibration of bands.

On the Table 4 grid (half-car at 22 m/s over the 15, 25 and 35 m bridge, ISO 8608 classes
A–E, Wilson-θ data, SNR 20 dB, the seeds of :func:`vbi.study.grid.grid_case`) and on a speed
sweep (10, 20, 30 m/s, classes A and C, 25 m span), every crossing is identified with the
random-walk prior of Eq. (11) under each λ rule (L-curve, GCV, marginal likelihood; smoother)
and with the two physical priors: the road-driven prior (:mod:`vbi.identification.road`,
G_d(n0) by maximum likelihood) and the latent-force prior (:mod:`vbi.identification.latent`,
λ and the corner frequency by maximum likelihood, with the random-walk or the Matérn-3/2
low-frequency shape). :class:`~vbi.study.cases.UncertaintyCase`
lists the metrics. ``vbi study uncertainty_subset`` runs the Table 4 grid and the sweep with 3
seeds and only GCV, the road and the Matérn-3/2 prior. The Matérn force with an ``f⁻²`` tail
(``"matern-tail"``) is a variant of the cases and of the reports, in neither study by default.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vbi.study.cache import CaseResult
from vbi.study.cases import BAND_LEVEL, IRI_LEVEL, UNCERTAINTY_VARIANTS, UncertaintyCase
from vbi.study.grid import CLASSES, SPANS, grid_case
from vbi.study.report import Table

__all__ = ["CHECK_GROUPS", "SUBSET_VARIANTS", "crossing_case", "subset_cases", "subset_report",
           "uncertainty_cases", "uncertainty_report"]

#: Speed sweep [m/s] and its classes.
SPEEDS = (10.0, 20.0, 30.0)
SPEED_CLASSES = ("A", "C")
#: Crossings of the studies/ scripts that check the study's data and search (integration
#: step, maximum-likelihood refinement): (speed [m/s], class, span [m]): the default cell, the
#: sweep's fastest and a rough class on the short span.
CHECK_GROUPS = ((22.0, "A", 25), (30.0, "A", 25), (22.0, "C", 15))
#: Variants of the subset study: GCV (the default until session 10) beside the road prior and the
#: Matérn-3/2 force prior (the latent-force family's best fit, benchmarks/compare_force_priors.py).
SUBSET_VARIANTS = ("gcv", "road", "matern")


@dataclass(frozen=True)
class _Design:
    """Which crossings and variants a study runs: the grid (spans × classes × seeds at 22 m/s)
    and the speed sweep (25 m span, ``speed_classes`` × ``speeds`` × seeds)."""

    spans: tuple[int, ...]
    classes: tuple[str, ...]
    seeds: int
    speeds: tuple[float, ...]
    speed_classes: tuple[str, ...]
    variants: tuple[str, ...]


#: Variants of the full study: every one but ``"matern-tail"``, which equals the Matérn prior
#: on every target of issue 16 (docs/uncertainty.md, session 9) and is run by giving a design
#: its variants (that section states how).
_ALL = tuple(name for name in UNCERTAINTY_VARIANTS if name != "matern-tail")
_DESIGNS = {
    # name, quick: full (issue 16: Table 4 grid × 10 seeds + sweep), quick (one crossing)
    ("full", False): _Design(SPANS, CLASSES, 10, SPEEDS, SPEED_CLASSES, _ALL),
    ("full", True): _Design((25,), ("A",), 1, (), (), _ALL),
    # subset: the Table 4 grid × 3 seeds + sweep × 3 seeds, GCV and the physical priors
    ("subset", False): _Design(SPANS, CLASSES, 3, SPEEDS, SPEED_CLASSES, SUBSET_VARIANTS),
    # (quick: the full study's quick case itself, so that `vbi study all --quick` runs it once)
    ("subset", True): _Design((25,), ("A",), 1, (), (), _ALL),
}


def crossing_case(road_class: str, span: int, index: int, speed: float = 22.0,
                  **fields) -> UncertaintyCase:
    """The uncertainty study's case of crossing ``index`` of a cell: the Table 4 grid's road
    and noise seeds (:func:`vbi.study.grid.grid_case`) at ``speed`` [m/s]; ``fields``: other
    :class:`~vbi.study.cases.UncertaintyCase` fields (``variants``, ``substeps``)."""
    grid = grid_case(road_class, span, index, "wilson")
    return UncertaintyCase(bridge=grid.bridge, road_class=road_class,
                           profile_seed=grid.profile_seed, noise_seed=grid.noise_seed,
                           speed=speed, **fields)


def _case(design: _Design, road_class: str, span: int, index: int,
          speed: float = 22.0) -> UncertaintyCase:
    return crossing_case(road_class, span, index, speed, variants=design.variants)


def _grid(design: _Design) -> list[UncertaintyCase]:
    return [_case(design, c, span, k) for span in design.spans for c in design.classes
            for k in range(design.seeds)]


def _sweep(design: _Design) -> list[UncertaintyCase]:
    return [_case(design, c, 25, k, speed) for speed in design.speeds
            for c in design.speed_classes for k in range(design.seeds)]


def uncertainty_cases(quick: bool) -> list[UncertaintyCase]:
    """Grid (full: 3 spans × 5 classes × 10 seeds; quick: 25 m, class A, 1 seed) + sweep
    (full: 3 speeds × classes A, C × 10 seeds), every variant."""
    design = _DESIGNS["full", bool(quick)]
    return _grid(design) + _sweep(design)


def subset_cases(quick: bool) -> list[UncertaintyCase]:
    """Grid (3 spans × 5 classes × 3 seeds) + sweep (3 speeds × classes A, C × 3 seeds),
    variants :data:`SUBSET_VARIANTS`: about 40 min of CPU; quick: the one case of
    :func:`uncertainty_cases` (25 m, class A, 1 seed, every variant)."""
    design = _DESIGNS["subset", bool(quick)]
    return _grid(design) + _sweep(design)


def _values(results, cases, name) -> np.ndarray:
    return np.array([results[case].metrics[name] for case in cases])


def _summary(results, cases, variants) -> Table:
    table = Table(["prior / rule", "force RMSE [%]", "|IRI error| [%]", "IRI error [%]",
                   f"coverage F [%] (nominal {100 * BAND_LEVEL:.0f})",
                   "coverage profile [%]", "profile RMSE to chord [mm]",
                   f"{100 * IRI_LEVEL:.0f} % IRI interval holds truth [%]", "time [s]"])
    for name in variants:
        iri_error = _values(results, cases, f"{name}_iri_error")
        has_draws = f"{name}_iri_covered" in results[cases[0]].metrics
        table.add(name, f"{np.mean(_values(results, cases, f'{name}_force_rmse')):.2f}",
                  f"{np.mean(np.abs(iri_error)):.2f}", f"{np.mean(iri_error):+.2f}",
                  f"{100 * np.mean(_values(results, cases, f'{name}_coverage_force')):.1f}",
                  f"{100 * np.mean(_values(results, cases, f'{name}_coverage_profile')):.1f}"
                  + (" (to chord)" if has_draws else " (raw)"),
                  f"{1e3 * np.mean(_values(results, cases, f'{name}_profile_rmse')):.2f}",
                  f"{100 * np.mean(_values(results, cases, f'{name}_iri_covered')):.0f}"
                  if has_draws else "–",
                  f"{np.mean(_values(results, cases, f'{name}_time')):.2f}")
    return table


def _road(results, cases) -> Table:
    table = Table(["class", "G_d(n0) true [1e-6 m³]", "G_d(n0) estimated (mean) [1e-6 m³]",
                   "95 % interval holds truth [%]", "class right [%]",
                   f"{100 * IRI_LEVEL:.0f} % IRI interval holds truth [%]",
                   "coverage F [%]", "coverage profile [%] (to chord)"])
    for c in sorted({case.road_class for case in cases}):
        cell = [case for case in cases if case.road_class == c]

        def mean(name, cell=cell):
            return float(np.mean(_values(results, cell, name)))

        table.add(c, f"{1e6 * mean('gd_true'):.0f}", f"{1e6 * mean('road_gd'):.1f}",
                  f"{100 * mean('road_gd_covered'):.0f}", f"{100 * mean('road_class_correct'):.0f}",
                  f"{100 * mean('road_iri_covered'):.0f}",
                  f"{100 * mean('road_coverage_force'):.1f}",
                  f"{100 * mean('road_coverage_profile'):.1f}")
    return table


def _latent(results, cases, name) -> Table:
    """The corner chosen per speed; for a prior with a zero (``<name>_corner_over_zero`` in
    every case) also the share of crossings whose chosen model has one and its ``f_z / f_c``."""
    zeros = all(f"{name}_corner_over_zero" in results[case].metrics for case in cases)
    table = Table(["speed [m/s]", "corner frequency f_c (median) [Hz]",
                   "f_c range [Hz]", "f_c / v [1/m]"]
                  + (["zero chosen [% of crossings]", "f_z / f_c chosen (counts)"]
                     if zeros else []))
    for speed in sorted({case.speed for case in cases}):
        cell = [case for case in cases if case.speed == speed]
        corner = _values(results, cell, f"{name}_corner_frequency")
        row = [f"{speed:g}", f"{np.median(corner):.1f}",
               f"{corner.min():.1f}–{corner.max():.1f}", f"{np.median(corner) / speed:.2f}"]
        if zeros:
            inverse = _values(results, cell, f"{name}_corner_over_zero")  # f_c / f_z, 0: none
            ratios, counts = np.unique(np.round(1.0 / inverse[inverse > 0.0], 6),
                                       return_counts=True)
            row += [f"{100 * np.mean(inverse > 0.0):.0f}",
                    ", ".join(f"{r:g}: {c}" for r, c in zip(ratios, counts, strict=True))
                    or "–"]
        table.add(*row)
    return table


def _per_cell(results, cases, variants) -> Table:
    names = tuple(variants)
    table = Table(["span", "class", "speed [m/s]",
                   *(f"RMSE {n} [%]" for n in names), *(f"IRI error {n} [%]" for n in names),
                   *(f"cov F {n} [%]" for n in names), *(f"cov w {n} [%]" for n in names)])
    cells = dict.fromkeys((case.bridge, case.road_class, case.speed) for case in cases)
    for bridge, c, speed in cells:
        cell = [case for case in cases
                if (case.bridge, case.road_class, case.speed) == (bridge, c, speed)]

        def mean(name, cell=cell):
            return float(np.mean(_values(results, cell, name)))

        table.add(bridge, c, f"{speed:g}", *(f"{mean(f'{n}_force_rmse'):.2f}" for n in names),
                  *(f"{mean(f'{n}_iri_error'):+.2f}" for n in names),
                  *(f"{100 * mean(f'{n}_coverage_force'):.1f}" for n in names),
                  *(f"{100 * mean(f'{n}_coverage_profile'):.1f}" for n in names))
    return table


def _report(design: _Design, results: Mapping[UncertaintyCase, CaseResult], folder: Path,
            prefix: str) -> str:
    grid, sweep = _grid(design), _sweep(design)
    variants = design.variants
    parts = [
        f"Half-car, Wilson-θ data, SNR 20 dB, 100 m approach; {len(grid)} crossings of the "
        f"Table 4 grid at 22 m/s" + (f" and {len(sweep)} of a speed sweep" if sweep else "")
        + ". Variants: " + ", ".join(f"`{n}` (lam={UNCERTAINTY_VARIANTS[n][0]!r}, "
                                     f"method={UNCERTAINTY_VARIANTS[n][1]!r})"
                                     for n in variants) + ".", "",
        "## Per prior / rule (Table 4 grid, means over every crossing)", "",
        _summary(results, grid, variants).write(folder, f"{prefix}_summary"), "",
    ]
    if sweep:
        parts += ["## Per prior / rule (speed sweep, means over every crossing)", "",
                  _summary(results, sweep, variants).write(folder, f"{prefix}_sweep_summary"),
                  ""]
    if "road" in variants:
        parts += ["## Road prior: roughness, IRI intervals, bands (Table 4 grid, per class)", "",
                  _road(results, grid).write(folder, f"{prefix}_road"), ""]
    for name in ("latent", "matern", "matern-tail", "matern-shared"):
        if name in variants:
            parts += [f"## Prior `{name}`: the corner frequency chosen by maximum likelihood",
                      "", _latent(results, grid + sweep, name).write(folder, f"{prefix}_{name}"),
                      ""]
    parts += [
        "## Per cell (means over seeds)", "",
        _per_cell(results, grid + sweep, variants).write(folder, f"{prefix}_cells"), "",
        "Coverage F: share of samples whose true tyre force lies within ±1.96 σ. Coverage "
        "profile: priors with posterior draws (road, latent), the 95 % band of the "
        "chord-referenced draws against the chord-referenced true w_v on the approach (both "
        "wheels); random-walk prior (no draws), ±1.96 σ of the raw w_v against the raw truth. "
        "IRI error: signed, 100 (IRI identified − IRI true) / IRI true, wheel 2 on the "
        "approach. Time: wall time of the identification on the shared machine.", "",
    ]
    return "\n".join(parts)


def uncertainty_report(results: Mapping[UncertaintyCase, CaseResult], folder: Path,
                       quick: bool) -> str:
    """Tables (CSV + Markdown) and the Markdown body of ``vbi study uncertainty``."""
    return _report(_DESIGNS["full", bool(quick)], results, folder, "uncertainty")


def subset_report(results: Mapping[UncertaintyCase, CaseResult], folder: Path,
                  quick: bool) -> str:
    """Tables (CSV + Markdown) and the Markdown body of ``vbi study uncertainty_subset``."""
    return _report(_DESIGNS["subset", bool(quick)], results, folder, "uncertainty_subset")
