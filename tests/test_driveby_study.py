"""The drive-by study's detection power, damage conversion and vehicles (issue 14)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.stats import ttest_ind

from vbi.driveby import detectable_drop
from vbi.errors import ParameterError
from vbi.parameters import load_bridge, load_vehicle
from vbi.study.cache import CaseResult
from vbi.study.driveby import (
    METHODS,
    VEHICLES,
    DriveByCase,
    driveby_cases,
    driveby_report,
    loss_for_drop,
)
from vbi.study.driveby_figures import bridge_summary, state_summary


def test_detectable_drop_has_the_stated_power_and_false_alarm_rate():
    # Independent check: scipy's two-sample t-test on normal samples with the drop the
    # function returns rejects in 95 % of campaigns, and in 5 % without a drop. 40 000
    # campaigns: binomial standard error 0.0011, tolerance 4 of them.
    rng = np.random.default_rng(14)
    spread, n = 0.03, 10
    drop = detectable_drop(spread, n, n)
    healthy = rng.normal(4.0, spread, (40_000, n))
    for shift, expected in ((drop, 0.95), (0.0, 0.05)):
        later = rng.normal(4.0 - shift, spread, (40_000, n))
        rejected = ttest_ind(healthy, later, axis=1, alternative="greater").pvalue < 0.05
        assert abs(np.mean(rejected) - expected) < 0.0045
    # scales with the spread and shrinks with more crossings, as 1/sqrt(n) for large n
    assert_allclose(detectable_drop(2 * spread, n, n), 2 * drop, rtol=1e-9)
    assert detectable_drop(spread, 40, 40) < drop
    # the normal limit: (z_0.95 + z_0.95) s sqrt(2/n) for many crossings
    assert_allclose(detectable_drop(spread, 2000, 2000), 2 * 1.6448536 * spread * math.sqrt(2 / 2000),
                    rtol=1e-3)


@pytest.mark.parametrize("call, name", [
    ((0.0, 10, 10), "spread"), ((math.nan, 10, 10), "spread"), ((0.1, 1, 10), "n_healthy"),
    ((0.1, 10, 2.5), "n_later"), ((0.1, 10, 10, 0.7), "alpha"), ((0.1, 10, 10, 0.05, 0.01), "power"),
])
def test_detectable_drop_rejects_bad_input(call, name):
    with pytest.raises(ParameterError, match=name):
        detectable_drop(*call)


def test_loss_for_drop_inverts_the_fe_frequency():
    # Global loss: f1 ∝ √(EJ) with the mass unchanged, so the loss is 1 − (1 − d)² exactly.
    for drop in (0.01, 0.0513, 0.2):
        assert_allclose(loss_for_drop("span25", "global", drop), 1 - (1 - drop) ** 2, atol=2e-6)
    # Zone loss: the FE f1 of the bridge with the loss found gives the drop back.
    loss = loss_for_drop("span25", "zone", 0.005)
    bridge = load_bridge("span25")
    from vbi.study.driveby import damage_of

    damaged = bridge.with_damage(damage_of(DriveByCase(stiffness_loss=loss, damage="zone"),
                                           bridge))
    ratio = damaged.natural_frequencies(1)[0] / bridge.natural_frequencies(1)[0]
    assert_allclose(1 - ratio, 0.005, rtol=1e-4)
    assert loss_for_drop("span25", "zone", 0.5) == math.inf  # a 10 % zone cannot drop f1 50 %
    assert loss_for_drop("span25", "global", 0.0) == 0.0


def test_yang_cart_is_the_published_test_vehicle():
    # Yang, Lin & Yau (2004): m_v = 1200 kg on k_v = 500 kN/m, f_v = √(k/m) / 2π = 3.2487 Hz.
    vehicle = load_vehicle("yang-cart")
    assert vehicle.n_axles == 1
    assert_allclose(vehicle.natural_frequencies(), [math.sqrt(500e3 / 1200) / (2 * math.pi)],
                    rtol=1e-12)


def test_full_grid_has_both_vehicles_and_ten_seeds():
    cases = driveby_cases(False)
    assert len(cases) == len(VEHICLES) * 4 * 3 * 4 * 3 * 10
    assert {c.vehicle for c in cases} == set(VEHICLES)
    assert len(set(cases)) == len(cases)


def _synthetic(scatter: dict[str, float], follows: dict[str, float], seeds: int = 10) -> dict:
    """Results of one cell: estimates about ``f_healthy + follows · (f_true − f_healthy)``
    (the true f1 of the FE bridge; ``follows`` 0: an estimator blind to the damage) with normal
    scatter."""
    rng = np.random.default_rng(3)
    bridge = load_bridge("span25")
    f_healthy = float(bridge.natural_frequencies(1)[0])
    results = {}
    for loss in (0.0, 0.1):
        for seed in range(seeds):
            case = DriveByCase(bridge="span25", road_class="A", speed=10.0, seed=seed,
                               stiffness_loss=loss)
            true = f_healthy * math.sqrt(1 - loss)
            metrics = {"f1_true": true}
            for method in METHODS:
                f = (f_healthy + follows[method] * (true - f_healthy)
                     + scatter[method] * rng.standard_normal())
                metrics |= {f"{method}_f1": f, f"{method}_std": scatter[method],
                            f"{method}_low": f - 1.645 * scatter[method],
                            f"{method}_high": f + 1.645 * scatter[method],
                            f"{method}_failed": 0.0, f"time_{method}": 0.5}
            results[case] = CaseResult(metrics=metrics)
    return results


def test_report_states_targets_and_detection(tmp_path):
    scatter = {"vehicle": 0.4, "contact": 0.3, "residual": 0.01, "joint": 0.01}
    follows = {"vehicle": 1.0, "contact": 1.0, "residual": 0.0, "joint": 1.0}
    report = driveby_report(_synthetic(scatter, follows), tmp_path, quick=False)
    assert "Joint better than the best spectral estimator on median error in 1 of 1 cells" in report
    detection = (tmp_path / "driveby_detection.csv").read_text().splitlines()
    joint = next(line for line in detection if ",global,joint," in line).split(",")
    # the detectable drop follows from the sample scatter: close to the figure for s = 0.01 Hz
    # (sampling error of a 20-sample standard deviation: ±16 %; of the gain: ±0.3 %)
    expected = detectable_drop(0.01, 10, 10) / load_bridge("span25").natural_frequencies(1)[0]
    assert_allclose(float(joint[8]), 1.0, atol=0.02)  # the gain: these estimates follow f1
    assert_allclose(float(joint[9]) / 100, expected, rtol=0.35)
    assert joint[11] == "yes"  # a 10 % loss (5.1 % drop) is far above 1 % of scatter
    # an estimator blind to the damage, with the joint's scatter: its gain is near 0 (standard
    # error 0.01 · √0.2 / 0.21 Hz = 0.02), so its detectable loss is many times the joint's
    # (or none at all) though the scatter alone would say the same
    blind = next(line for line in detection if ",global,residual," in line).split(",")
    assert abs(float(blind[8])) < 0.1
    assert blind[10] == "inf" or float(blind[10]) > 5 * float(joint[10])
    assert (tmp_path / "driveby_cells.md").exists() and (tmp_path / "driveby_campaigns.md").exists()
    assert (tmp_path / "driveby_f1_error.png").stat().st_size > 0
    assert (tmp_path / "driveby_detection.png").stat().st_size > 0


def test_bridge_summary_gives_medians_and_refusals():
    results = _synthetic({m: 0.05 for m in METHODS}, {m: 1.0 for m in METHODS})
    refused = list(results)[:5]  # the joint refuses 5 of the 20 crossings
    for case in refused:
        results[case].metrics["joint_failed"] = 1.0
    errors = [abs(r.metrics["joint_f1"] / r.metrics["f1_true"] - 1) * 100
              for c, r in results.items() if c not in refused]
    row = bridge_summary(results, METHODS)[2].split(" | ")
    assert row[:3] == ["| halfcar", "span25", "20"]
    assert row[-1] == f"{np.median(errors):.2f} (25 %) |"


def test_state_summary_shows_an_estimator_held_by_its_nominal_model():
    # the residual's estimates do not follow the damage (follows 0): exact on the healthy
    # crossings up to scatter, low by the whole drop (1 − √0.9 = 5.13 %) on the damaged ones
    results = _synthetic({m: 1e-4 for m in METHODS}, {"vehicle": 1.0, "contact": 1.0,
                                                       "residual": 0.0, "joint": 1.0})
    rows = {line.split(" | ")[1]: line.split(" | ") for line in state_summary(results, METHODS)[2:]}
    drop = 100 * (1 / math.sqrt(0.9) - 1)  # (f_healthy − f_true) / f_true [%]
    residual = METHODS.index("residual") + 3
    assert rows["global 10 %"][residual].split(" / ")[1] == f"{drop:+.2f}"
    assert float(rows["healthy"][residual].split(" / ")[0]) < 0.01
    assert float(rows["global 10 %"][METHODS.index("joint") + 3].split(" / ")[0]) < 0.01


def test_case_crossing_states_the_noise_and_the_damage():
    from vbi.study.driveby import crossing_of

    by_snr = crossing_of(DriveByCase())
    assert by_snr.snr_db == 20.0 and by_snr.noise_std is None
    # the accelerometers' own noise instead of an SNR (issue 14: the SNR is relative to a
    # road-dominated signal), and the simulated bridge carries the case's damage
    case = DriveByCase(stiffness_loss=0.1, noise_std=0.0055)
    crossing = crossing_of(case)
    assert crossing.snr_db is None and crossing.noise_std == 0.0055
    healthy = load_bridge("span25").natural_frequencies(1)[0]
    assert_allclose(crossing.scenario.bridge.natural_frequencies(1)[0],
                    healthy * math.sqrt(0.9), rtol=1e-9)  # f1 ∝ √EJ
