"""The uncertainty studies' cases and report (vbi.study.uncertainty): sizes, variants, tables.

The report is written from synthetic metrics (each a known function of the case), so the
tables' means can be checked exactly against the numbers put in.
"""

from __future__ import annotations

import pytest

from vbi.errors import ParameterError
from vbi.study.cache import CaseResult
from vbi.study.cases import (
    UNCERTAINTY_SUBSTEPS,
    UNCERTAINTY_VARIANTS,
    LambdaRulesCase,
    UncertaintyCase,
    crossing_of,
    simulation_key,
)
from vbi.study.runner import STUDIES
from vbi.study.uncertainty import SUBSET_VARIANTS, subset_cases, subset_report


def test_subset_is_the_grid_and_the_sweep_with_three_seeds():
    cases = STUDIES["uncertainty_subset"].cases(False)
    assert cases == subset_cases(False)
    assert len(set(cases)) == 3 * 5 * 3 + 3 * 2 * 3  # spans × classes × seeds + sweep
    assert {c.variants for c in cases} == {SUBSET_VARIANTS}
    assert {c.speed for c in cases} == {10.0, 20.0, 22.0, 30.0}
    full = {(c.bridge, c.road_class, c.profile_seed, c.noise_seed, c.speed)
            for c in STUDIES["uncertainty"].cases(False)}
    assert {(c.bridge, c.road_class, c.profile_seed, c.noise_seed, c.speed)
            for c in cases} <= full  # the same crossings as the full study
    # every variant but the f⁻² tail of the Matérn prior (run only on request)
    assert set(STUDIES["uncertainty"].cases(True)[0].variants) == set(UNCERTAINTY_VARIANTS) - {
        "matern-tail"}
    # quick: the full study's one quick case, so `vbi study all --quick` computes it once
    assert subset_cases(True) == STUDIES["uncertainty"].cases(True)


def test_variants_are_checked():
    with pytest.raises(ParameterError, match="variants"):
        UncertaintyCase(variants=("gcv", "kalman"))
    with pytest.raises(ParameterError, match="variants"):
        UncertaintyCase(variants=())


def test_substeps_are_checked():
    for bad in (0, -1, 2.5):
        with pytest.raises((ParameterError, TypeError), match="substeps"):
            UncertaintyCase(substeps=bad)


def test_the_uncertainty_crossings_have_their_own_finer_step():
    case = UncertaintyCase(bridge="span15", road_class="C", profile_seed=5, noise_seed=6)
    scenario = crossing_of(case).scenario
    assert scenario.substeps == UNCERTAINTY_SUBSTEPS > 1
    assert scenario.fs == 1000.0  # the data are still the 1000 Hz samples
    assert scenario.step == pytest.approx(1e-3 / UNCERTAINTY_SUBSTEPS)
    # shared by the cases of one crossing whatever their variants; not with the grid's
    # one-step-per-sample crossing of the λ rules, nor with another step
    assert simulation_key(case) == simulation_key(UncertaintyCase(
        bridge="span15", road_class="C", profile_seed=5, noise_seed=7, variants=("gcv",)))
    rules = LambdaRulesCase(bridge="span15", road_class="C", profile_seed=5, noise_seed=6)
    assert crossing_of(rules).scenario.substeps == 1
    assert len({simulation_key(case), simulation_key(rules),
                simulation_key(UncertaintyCase(bridge="span15", road_class="C", profile_seed=5,
                                               noise_seed=6, substeps=1))}) == 3


def _metrics(case: UncertaintyCase) -> dict[str, float]:
    metrics = {"iri_true": 2.0, "gd_true": 16e-6}
    for k, name in enumerate(case.variants):
        metrics |= {f"{name}_force_rmse": 4.0 + k, f"{name}_iri_error": -1.0 + k,
                    f"{name}_coverage_force": 0.9, f"{name}_coverage_profile": 0.5,
                    f"{name}_profile_rmse": 1e-3, f"{name}_time": 2.0}
        if name != "gcv":
            metrics |= {f"{name}_iri_covered": 1.0, f"{name}_profile_std": 1e-3}
    metrics |= {"road_gd": 20e-6, "road_gd_covered": 1.0, "road_class_correct": 1.0,
                "matern_corner_frequency": case.speed / 2.0}
    return metrics


def test_report_tables(tmp_path):
    cases = subset_cases(False)
    results = {case: CaseResult(metrics=_metrics(case)) for case in cases}
    text = subset_report(results, tmp_path, quick=False)
    assert "45 crossings of the Table 4 grid at 22 m/s and 18 of a speed sweep" in text
    # means of the synthetic numbers: RMSE 4 + k, signed IRI error −1 + k per variant k
    assert "| gcv | 4.00 | 1.00 | -1.00 | 90.0 | 50.0 (raw) | 1.00 | – | 2.00 |" in text
    assert "| matern | 6.00 | 1.00 | +1.00 | 90.0 | 50.0 (to chord) | 1.00 | 100 | 2.00 |" in text
    assert "| 30 | 15.0 | 15.0–15.0 | 0.50 |" in text  # f_c = v / 2 in the synthetic data
    for name in ("summary", "sweep_summary", "road", "matern", "cells"):
        assert (tmp_path / f"uncertainty_subset_{name}.csv").exists()


def test_report_of_the_tail_prior_counts_its_zeros(tmp_path, monkeypatch):
    """A study of matern and matern-tail (the variants restricted as the tail's section of
    docs/uncertainty.md runs it): the tail's corner table gives the share of crossings whose
    chosen model has a zero and the ratios f_z / f_c chosen, from synthetic f_c / f_z of 1/8
    on the speed sweep's 10 m/s crossings and 0 (no zero) elsewhere."""
    import dataclasses

    from vbi.study import uncertainty

    design = dataclasses.replace(uncertainty._DESIGNS["subset", False],
                                 variants=("matern", "matern-tail"))
    monkeypatch.setitem(uncertainty._DESIGNS, ("subset", False), design)
    cases = subset_cases(False)
    results = {}
    for case in cases:
        metrics = _metrics(case) | {"matern-tail_corner_frequency": 7.5,
                                    "matern-tail_corner_over_zero":
                                        0.125 if case.speed == 10.0 else 0.0}
        results[case] = CaseResult(metrics=metrics)
    text = subset_report(results, tmp_path, quick=False)
    assert "| 10 | 7.5 | 7.5–7.5 | 0.75 | 100 | 8: 6 |" in text
    assert "| 22 | 7.5 | 7.5–7.5 | 0.34 | 0 | – |" in text
    assert (tmp_path / "uncertainty_subset_matern-tail.csv").exists()
