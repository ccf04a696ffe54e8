"""Uncertainty study (issue 16): priors and λ rules, their accuracy and the calibration of bands.

On the Table 4 grid (half-car at 22 m/s over the 15, 25 and 35 m bridge, ISO 8608 classes
A–E, Wilson-θ data, SNR 20 dB, the seeds of :func:`vbi.study.grid.grid_case`) and on a speed
sweep (10, 20, 30 m/s, classes A and C, 25 m span), every crossing is identified with the
random-walk prior of Eq. (11) under each λ rule (L-curve, GCV, marginal likelihood; smoother)
and with the road-driven prior (:mod:`vbi.identification.road`, G_d(n0) by maximum
likelihood). :class:`~vbi.study.cases.UncertaintyCase` lists the metrics.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from vbi.study.cache import CaseResult
from vbi.study.cases import BAND_LEVEL, IRI_LEVEL, UNCERTAINTY_VARIANTS, UncertaintyCase
from vbi.study.grid import CLASSES, SPANS, grid_case
from vbi.study.report import Table

__all__ = ["uncertainty_cases", "uncertainty_report"]

_SPANS = {True: (25,), False: SPANS}
_CLASSES = {True: ("A",), False: CLASSES}
_SEEDS = {True: 1, False: 10}
#: Speed sweep [m/s] and its classes (full size only).
SPEEDS = (10.0, 20.0, 30.0)
SPEED_CLASSES = ("A", "C")


def _case(road_class: str, span: int, index: int, speed: float = 22.0) -> UncertaintyCase:
    grid = grid_case(road_class, span, index, "wilson")
    return UncertaintyCase(bridge=grid.bridge, road_class=road_class,
                           profile_seed=grid.profile_seed, noise_seed=grid.noise_seed,
                           speed=speed)


def _grid(quick: bool) -> list[UncertaintyCase]:
    return [_case(c, span, k) for span in _SPANS[quick] for c in _CLASSES[quick]
            for k in range(_SEEDS[quick])]


def _sweep(quick: bool) -> list[UncertaintyCase]:
    if quick:
        return []
    return [_case(c, 25, k, speed) for speed in SPEEDS for c in SPEED_CLASSES
            for k in range(_SEEDS[quick])]


def uncertainty_cases(quick: bool) -> list[UncertaintyCase]:
    """Grid (full: 3 spans × 5 classes × 10 seeds; quick: 25 m, class A, 1 seed) + sweep."""
    return _grid(bool(quick)) + _sweep(bool(quick))


def _values(results, cases, name) -> np.ndarray:
    return np.array([results[case].metrics[name] for case in cases])


def _summary(results, cases) -> Table:
    table = Table(["prior / rule", "force RMSE [%]", "|IRI error| [%]", "IRI error [%]",
                   f"coverage F [%] (nominal {100 * BAND_LEVEL:.0f})",
                   "coverage profile [%]", "time [s]"])
    for name in UNCERTAINTY_VARIANTS:
        iri_error = _values(results, cases, f"{name}_iri_error")
        table.add(name, f"{np.mean(_values(results, cases, f'{name}_force_rmse')):.2f}",
                  f"{np.mean(np.abs(iri_error)):.2f}", f"{np.mean(iri_error):+.2f}",
                  f"{100 * np.mean(_values(results, cases, f'{name}_coverage_force')):.1f}",
                  f"{100 * np.mean(_values(results, cases, f'{name}_coverage_profile')):.1f}",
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


def _per_cell(results, cases) -> Table:
    names = tuple(UNCERTAINTY_VARIANTS)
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


def uncertainty_report(results: Mapping[UncertaintyCase, CaseResult], folder: Path,
                       quick: bool) -> str:
    """Tables (CSV + Markdown) and the Markdown body."""
    grid, sweep = _grid(bool(quick)), _sweep(bool(quick))
    parts = [
        f"Half-car, Wilson-θ data, SNR 20 dB, 100 m approach; {len(grid)} crossings of the "
        f"Table 4 grid at 22 m/s" + (f" and {len(sweep)} of a speed sweep" if sweep else "")
        + ". Variants: " + ", ".join(f"`{n}` (lam={lam!r}, method={m!r})"
                                     for n, (lam, m) in UNCERTAINTY_VARIANTS.items()) + ".", "",
        "## Per prior / rule (Table 4 grid, means over every crossing)", "",
        _summary(results, grid).write(folder, "uncertainty_summary"), "",
        "## Road prior: roughness, IRI intervals, bands (Table 4 grid, per class)", "",
        _road(results, grid).write(folder, "uncertainty_road"), "",
        "## Per cell (means over seeds)", "",
        _per_cell(results, grid + sweep).write(folder, "uncertainty_cells"), "",
        "Coverage F: share of samples whose true tyre force lies within ±1.96 σ. Coverage "
        "profile: road prior, the 95 % band of the chord-referenced posterior draws against "
        "the chord-referenced true w_v on the approach (both wheels); random-walk prior (no "
        "draws), ±1.96 σ of the raw w_v against the raw truth. IRI error: signed, "
        "100 (IRI identified − IRI true) / IRI true, wheel 2 on the approach.", "",
    ]
    return "\n".join(parts)
