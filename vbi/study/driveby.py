"""Study ``driveby`` (issue 14): bridge frequency from the passing vehicle, per estimator.

Each case is one simulated crossing (a :class:`~vbi.crossing.Crossing`, identified with the
smoother at the marginal-likelihood λ) of a bridge, healthy or with a global stiffness loss,
on which every estimator of :data:`vbi.driveby.ESTIMATORS` is run; the nominal bridge model
given to the joint identification is always the healthy one. The report gives, per estimator,
the median and 90th percentile of ``|f1 error|`` on the healthy crossings, the coverage of the
90 % intervals, the failures (an estimator that refuses the data: no made-up peak), and per
cell the campaign comparison healthy against damaged (pooled estimates, one-sided p-value).

Sizes: quick (CI, under about a minute on one core): span 25 m, class A, 20 m/s, the half-car,
2 seeds healthy and 2 with a 10 % global stiffness loss. Full: spans 15 / 25 / 35 m and the
two-span bridge, classes A–C, speeds 5 / 10 / 15 / 20 m/s, 10 seeds, losses 0 and 10 %.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vbi.errors import ParameterError
from vbi.study.cache import CaseResult

__all__ = ["DriveByCase", "compute_driveby", "driveby_cases", "driveby_report"]

#: Estimators compared, in report order.
METHODS = ("vehicle", "contact", "residual", "joint")
#: Time of record before the front wheel reaches the bridge [s] (the joint's lead time, plus
#: the identification's start-up).
APPROACH_TIME = 2.5


@dataclass(frozen=True)
class DriveByCase:
    """One crossing of the drive-by study (plain values: the cache key).

    Attributes
    ----------
    bridge : str
        Shipped bridge name.
    road_class : str
    speed : float [m/s]
    vehicle : str
    seed : int
        Road seed (noise seed derived from it).
    stiffness_loss : float [-]
        Global loss of flexural rigidity of the simulated bridge (0: healthy).
    snr_db : float [dB]
    """

    bridge: str = "span25"
    road_class: str = "A"
    speed: float = 20.0
    vehicle: str = "halfcar"
    seed: int = 0
    stiffness_loss: float = 0.0
    snr_db: float = 20.0


def compute_driveby(case: DriveByCase) -> CaseResult:
    """Simulate, identify and run every estimator on one case.

    Metrics: ``f1_true`` [Hz] (FE f1 of the simulated bridge) and, per estimator ``m``,
    ``m_f1`` [Hz], ``m_std`` [Hz], ``m_low``, ``m_high`` [Hz] (90 % interval), ``m_failed``
    (1 if the estimator refused the data, its values then NaN), ``time_m`` [s].
    """
    import time

    from vbi.bridge import Damage
    from vbi.crossing import Crossing
    from vbi.driveby import ESTIMATORS, drive_by_record
    from vbi.parameters import load_bridge

    bridge = load_bridge(case.bridge)
    if case.stiffness_loss > 0.0:
        bridge = bridge.with_damage(Damage("global", case.stiffness_loss))
    crossing = Crossing.from_names(
        case.vehicle, bridge, road_class=case.road_class, seed=case.seed, speed=case.speed,
        approach_length=max(APPROACH_TIME * case.speed, 10.0), snr_db=case.snr_db,
        identification={"method": "smoother", "lam": "ml"})
    result = crossing.run()
    record = drive_by_record(result)  # nominal bridge: the healthy one (damage stripped)
    metrics: dict[str, float] = {"f1_true": float(bridge.natural_frequencies(1)[0])}
    for method in METHODS:
        started = time.perf_counter()
        try:
            estimate = ESTIMATORS[method](record, n_modes=1)
            values = (estimate.f1, float(estimate.std[0]), *map(float, estimate.interval[0]), 0.0)
        except ParameterError:
            values = (math.nan,) * 4 + (1.0,)
        for name, value in zip(("f1", "std", "low", "high", "failed"), values, strict=True):
            metrics[f"{method}_{name}"] = value
        metrics[f"time_{method}"] = time.perf_counter() - started
    return CaseResult(metrics=metrics)


def driveby_cases(quick: bool) -> list[DriveByCase]:
    """The grid of the module docstring."""
    if quick:
        cells = [("span25", "A", 20.0)]
        seeds, losses = range(2), (0.0, 0.1)
    else:
        cells = [(b, c, v) for b in ("span15", "span25", "span35", "span2x20")
                 for c in "ABC" for v in (5.0, 10.0, 15.0, 20.0)]
        seeds, losses = range(10), (0.0, 0.1)
    return [DriveByCase(bridge=b, road_class=c, speed=v, seed=s, stiffness_loss=loss)
            for b, c, v in cells for loss in losses for s in seeds]


def driveby_report(results: Mapping[DriveByCase, CaseResult], folder: Path, quick: bool) -> str:
    """Tables of f1 error, coverage, failures and campaign comparison (Markdown)."""
    from vbi.driveby import compare_campaigns

    lines = ["## f1 error per estimator (all crossings, healthy and damaged)", "",
             "| estimator | crossings | failed | median abs error [%] | 90th pct [%] | "
             "90 % interval coverage | mean time [s] |", "|---|---|---|---|---|---|---|"]
    for method in METHODS:
        errors, covered, failed, times = [], [], 0, []
        for result in results.values():
            m = result.metrics
            times.append(m[f"time_{method}"])
            if m[f"{method}_failed"]:
                failed += 1
                continue
            errors.append(abs(100.0 * (m[f"{method}_f1"] - m["f1_true"]) / m["f1_true"]))
            covered.append(m[f"{method}_low"] <= m["f1_true"] <= m[f"{method}_high"])
        if errors:
            median, p90 = np.median(errors), np.percentile(errors, 90)
            cover = f"{100.0 * np.mean(covered):.0f} %"
            stats = f"{median:.2f} | {p90:.2f} | {cover}"
        else:
            stats = "– | – | –"
        lines.append(f"| {method} | {len(results)} | {failed} | {stats} | {np.mean(times):.1f} |")
    lines += ["", "## Campaigns: healthy against 10 % global stiffness loss, per cell", "",
              "| bridge | class | speed [m/s] | estimator | f1 healthy [Hz] | f1 later [Hz] | "
              "relative drop | p-value |", "|---|---|---|---|---|---|---|---|"]
    cells = sorted({(c.bridge, c.road_class, c.speed) for c in results})
    for bridge, road_class, speed in cells:
        for method in METHODS:
            campaigns = {}
            for loss in (0.0, 0.1):
                campaigns[loss] = [
                    (r.metrics[f"{method}_f1"], r.metrics[f"{method}_std"])
                    for c, r in results.items()
                    if (c.bridge, c.road_class, c.speed, c.stiffness_loss)
                    == (bridge, road_class, speed, loss) and not r.metrics[f"{method}_failed"]
                    and r.metrics[f"{method}_std"] > 0]
            if not campaigns[0.0] or not campaigns[0.1]:
                lines.append(f"| {bridge} | {road_class} | {speed:g} | {method} | – | – | – | – |")
                continue
            comparison = compare_campaigns(campaigns[0.0], campaigns[0.1])
            lines.append(
                f"| {bridge} | {road_class} | {speed:g} | {method} | "
                f"{comparison.healthy.frequency:.4f} | {comparison.later.frequency:.4f} | "
                f"{100 * comparison.relative_drop:.2f} % | {comparison.p_value:.3g} |")
    lines += ["", "Failed: the estimator refused the record (e.g. the joint likelihood's maximum "
              "on the edge of the ±25 % search band); no value is invented for it."]
    if quick:
        lines += ["", "Quick size: one cell, 2 + 2 crossings; detection power needs the full "
                  "size (10 + 10 per cell)."]
    return "\n".join(lines)
