"""Study ``driveby`` (issue 14): bridge frequency from the passing vehicle, per estimator.

Each case is one simulated crossing (a :class:`~vbi.crossing.Crossing`, identified with the
smoother at the marginal-likelihood λ) of a bridge, healthy or with a stiffness loss (global,
or in a mid-span zone of :data:`ZONE_LENGTH` of the span, the issue's local damage), on which
every estimator of :data:`vbi.driveby.ESTIMATORS` is run; the nominal bridge model given to
the joint identification is always the healthy one. The report gives, per estimator, the median
and 90th percentile of ``|f1 error|`` over the crossings, the coverage of the 90 % intervals,
the failures (an estimator that refuses the data: no made-up peak), the same per cell, the
issue's targets for the joint identification, per cell and damage the campaign comparison
healthy against damaged (pooled estimates, one-sided p-value), and the smallest stiffness loss
that 10 + 10 crossings would detect with 95 % power at a 5 % false-alarm rate, from the
measured scatter of the estimates (:func:`vbi.driveby.detectable_drop`, converted to a loss on
the FE model by :func:`loss_for_drop`).

Sizes: quick (about a minute of CPU, 64 s measured): span 25 m, class A, 20 m/s, the half-car,
2 seeds healthy and 2 with a 10 % global stiffness loss. Full: the half-car and the single-axle
test vehicle of Yang, Lin & Yau (2004) (:data:`VEHICLES`), spans 15 / 25 / 35 m and the
two-span bridge, classes A–C, speeds 5 / 10 / 15 / 20 m/s, 10 seeds, healthy, 10 % global loss
and 10 % loss in the mid-span zone (2 880 crossings).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from vbi.bridge import Bridge, Damage
from vbi.errors import ParameterError
from vbi.study.cache import CaseResult

if TYPE_CHECKING:
    from vbi.crossing import Crossing

__all__ = ["DriveByCase", "compute_driveby", "crossing_of", "damage_of", "driveby_cases",
           "driveby_report", "loss_for_drop"]

#: Estimators compared, in report order.
METHODS = ("vehicle", "contact", "residual", "joint")
#: The spectral estimators among them (the joint's comparison of issue 14).
SPECTRAL = ("vehicle", "contact", "residual")
#: Vehicles of the full grid: the paper's half-car and the light single-axle test vehicle of
#: the drive-by literature (Yang, Lin & Yau 2004; ``models/yang-cart.toml``).
VEHICLES = ("halfcar", "yang-cart")
#: Crossings per campaign of the detection-power table (issue 14: 10 + 10).
CAMPAIGN_SIZE = 10
#: Largest stiffness loss :func:`loss_for_drop` searches [-].
MAX_LOSS = 0.9
#: Time of record before the front wheel reaches the bridge [s] (the joint's lead time, plus
#: the identification's start-up).
APPROACH_TIME = 2.5
#: Length of the damaged zone of ``damage="zone"``, centred on each span's midspan [-, of the
#: span] (issue 14: a mid-span zone of 10 % of the span).
ZONE_LENGTH = 0.1
#: Damage kinds of the study.
DAMAGE_KINDS = ("global", "zone")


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
        Loss of flexural rigidity of the simulated bridge (0: healthy).
    damage : {"global", "zone"}
        Where the loss is: the whole deck, or a zone of :data:`ZONE_LENGTH` of the span
        centred on the midspan of the first span.
    snr_db : float [dB]
        Noise as an SNR (the issue's 20 dB: relative to the whole signal, mostly the road's).
    noise_std : float or None [m/s²]
        Noise as the accelerometers' standard deviation instead (``snr_db`` then unused): the
        sensor's own noise, whatever the road (e.g. a noise density ``e`` [m/s²/√Hz] at 1000
        Hz sampling: ``σ = e √500``).
    """

    bridge: str = "span25"
    road_class: str = "A"
    speed: float = 20.0
    vehicle: str = "halfcar"
    seed: int = 0
    stiffness_loss: float = 0.0
    damage: str = "global"
    snr_db: float = 20.0
    noise_std: float | None = None

    def __post_init__(self) -> None:
        if self.damage not in DAMAGE_KINDS:
            raise ParameterError(f"damage={self.damage!r}; accepted: {', '.join(DAMAGE_KINDS)}")


def compute_driveby(case: DriveByCase) -> CaseResult:
    """Simulate, identify and run every estimator on one case.

    Metrics: ``f1_true`` [Hz] (FE f1 of the simulated bridge) and, per estimator ``m``,
    ``m_f1`` [Hz], ``m_std`` [Hz], ``m_low``, ``m_high`` [Hz] (90 % interval), ``m_failed``
    (1 if the estimator refused the data, its values then NaN), ``time_m`` [s].
    """
    import time

    from vbi.driveby import ESTIMATORS, drive_by_record

    result = crossing_of(case).run()
    record = drive_by_record(result)  # nominal bridge: the healthy one (damage stripped)
    simulated = result.crossing.scenario.bridge  # with the case's damage
    metrics: dict[str, float] = {"f1_true": float(simulated.natural_frequencies(1)[0])}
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


def crossing_of(case: DriveByCase) -> Crossing:
    """The :class:`~vbi.crossing.Crossing` of ``case`` (the simulated bridge damaged as the
    case says; identified with the smoother at the marginal-likelihood λ)."""
    from vbi.crossing import Crossing
    from vbi.parameters import load_bridge

    bridge = load_bridge(case.bridge)
    if case.stiffness_loss > 0.0:
        bridge = bridge.with_damage(damage_of(case, bridge))
    noise = ({"snr_db": case.snr_db} if case.noise_std is None
             else {"snr_db": None, "noise_std": case.noise_std})
    return Crossing.from_names(
        case.vehicle, bridge, road_class=case.road_class, seed=case.seed, speed=case.speed,
        approach_length=max(APPROACH_TIME * case.speed, 10.0),
        identification={"method": "smoother", "lam": "ml"}, **noise)


def damage_of(case: DriveByCase, bridge: Bridge) -> Damage:
    """The :class:`~vbi.bridge.Damage` of ``case`` on ``bridge`` (zone: around the first span's
    midspan, :data:`ZONE_LENGTH` of that span long)."""
    if case.damage == "global":
        return Damage("global", case.stiffness_loss)
    left, right = sorted(support.position for support in bridge.supports)[:2]
    centre, half = 0.5 * (left + right), 0.5 * ZONE_LENGTH * (right - left)
    return Damage("zone", case.stiffness_loss, start=centre - half, end=centre + half)


def driveby_cases(quick: bool) -> list[DriveByCase]:
    """The grid of the module docstring."""
    if quick:
        cells = [("halfcar", "span25", "A", 20.0)]
        seeds, states = range(2), ((0.0, "global"), (0.1, "global"))
    else:
        # the reference span first, so that a study stopped early (it resumes from its cache)
        # has whole cells of it
        cells = [(vehicle, b, c, v) for vehicle in VEHICLES
                 for b in ("span25", "span15", "span35", "span2x20")
                 for c in "ABC" for v in (5.0, 10.0, 15.0, 20.0)]
        seeds, states = range(10), ((0.0, "global"), (0.1, "global"), (0.1, "zone"))
    return [DriveByCase(vehicle=vehicle, bridge=b, road_class=c, speed=v, seed=s,
                        stiffness_loss=loss, damage=kind)
            for vehicle, b, c, v in cells for loss, kind in states for s in seeds]


Cell = tuple[str, str, str, float]  # vehicle, bridge, road class, speed [m/s]


def _cell(case: DriveByCase) -> Cell:
    return case.vehicle, case.bridge, case.road_class, case.speed


def _state(case: DriveByCase) -> tuple[str, float]:
    """``("healthy", 0)`` or ``(damage kind, loss)``."""
    return ("healthy", 0.0) if case.stiffness_loss == 0.0 else (case.damage, case.stiffness_loss)


def _estimates(results: Mapping[DriveByCase, CaseResult], method: str) -> list[tuple]:
    """``(case, f1 [Hz], low, high, f1_true)`` of every crossing ``method`` did not refuse."""
    return [(case, r.metrics[f"{method}_f1"], r.metrics[f"{method}_low"],
             r.metrics[f"{method}_high"], r.metrics["f1_true"])
            for case, r in results.items() if not r.metrics[f"{method}_failed"]]


def _error_stats(rows: list[tuple]) -> tuple[float, float, float, float]:
    """Median and 90th percentile of |f1 error| [%], 90 % coverage [%], median width [% of f1]."""
    errors = [abs(100.0 * (f - true) / true) for _, f, _, _, true in rows]
    covered = [low <= true <= high for _, _, low, high, true in rows]
    widths = [100.0 * (high - low) / true for _, _, low, high, true in rows]
    return (float(np.median(errors)), float(np.percentile(errors, 90)),
            100.0 * float(np.mean(covered)), float(np.median(widths)))


def _campaign(results: Mapping[DriveByCase, CaseResult], method: str, state: tuple[str, float]
              ) -> list[tuple[float, float]]:
    """``(f1, std)`` [Hz] of ``method`` on the crossings of damage ``state`` it did not refuse."""
    return [(r.metrics[f"{method}_f1"], r.metrics[f"{method}_std"])
            for c, r in results.items() if _state(c) == state
            and not r.metrics[f"{method}_failed"] and r.metrics[f"{method}_std"] > 0]


@functools.cache
def _healthy(bridge: str) -> tuple[Bridge, float]:
    """The shipped bridge ``bridge`` and its FE f1 [Hz], loaded once per process (the report
    asks for them once per cell, damage kind and estimator)."""
    from vbi.parameters import load_bridge

    model = load_bridge(bridge)
    return model, float(model.natural_frequencies(1)[0])


def loss_for_drop(bridge: str, kind: str, relative_drop: float) -> float:
    """Stiffness loss of ``kind`` (:func:`damage_of`) that lowers the FE f1 of ``bridge`` by
    ``relative_drop`` [-]; ``inf`` beyond what a loss of :data:`MAX_LOSS` does.

    Solved on the FE model itself (``brentq`` on the loss), so it holds for the zone damage,
    whose effect on f1 has no closed form (for the global loss, ``1 − (1 − d)²`` exactly).
    """
    from scipy.optimize import brentq

    healthy, f_healthy = _healthy(bridge)

    def drop(loss: float) -> float:
        case = DriveByCase(bridge=bridge, stiffness_loss=loss, damage=kind)
        damaged = healthy.with_damage(damage_of(case, healthy))
        return 1.0 - float(damaged.natural_frequencies(1)[0]) / f_healthy - relative_drop

    if relative_drop <= 0.0:
        return 0.0
    if drop(MAX_LOSS) < 0.0:
        return math.inf
    return float(brentq(drop, 0.0, MAX_LOSS, xtol=1e-6))


def _detectable_losses(results: Mapping[DriveByCase, CaseResult], method: str, cell: Cell,
                       kind: str) -> tuple[float, float, float, int, int]:
    """Detectable relative f1 drop [-] and stiffness loss [-] of ``kind`` for
    :data:`CAMPAIGN_SIZE` + :data:`CAMPAIGN_SIZE` crossings of ``cell`` (95 % power, 5 % false
    alarm), the estimator's gain, and the numbers of healthy and damaged crossings used.

    Two things of ``method`` are measured on the cell's healthy and damaged campaigns: the
    scatter ``s`` of single-crossing estimates about their campaign's mean, and the gain
    ``g = (mean f̂_healthy − mean f̂_damaged) / (f_healthy − f_damaged)``, how much of a true
    drop the estimates follow (1: all of it; an estimator held by its prior follows little).
    A true drop is detected when its expected estimated drop ``g Δ`` reaches
    :func:`vbi.driveby.detectable_drop` of ``s``, so the detectable true drop is that over
    ``g`` (linear response assumed between healthy and the simulated loss); ``g ≤ 0``: none.
    """
    from vbi.driveby import detectable_drop

    groups: dict[str, list[float]] = {"healthy": [], kind: []}
    truth: dict[str, float] = {}
    for case, f, *_, true in _estimates(results, method):
        state = _state(case)[0]
        if _cell(case) == cell and state in groups:
            groups[state].append(f)
            truth[state] = true
    n_h, n_d = len(groups["healthy"]), len(groups[kind])
    if n_h < 2 or n_d < 2:
        return math.nan, math.nan, math.nan, n_h, n_d
    gain = ((np.mean(groups["healthy"]) - np.mean(groups[kind]))
            / (truth["healthy"] - truth[kind]))
    spread = math.sqrt(((n_h - 1) * np.var(groups["healthy"], ddof=1)
                        + (n_d - 1) * np.var(groups[kind], ddof=1)) / (n_h + n_d - 2))
    if gain <= 0.0:
        return math.inf, math.inf, float(gain), n_h, n_d
    if spread == 0.0:
        return 0.0, 0.0, float(gain), n_h, n_d
    drop = detectable_drop(spread, CAMPAIGN_SIZE, CAMPAIGN_SIZE) / gain / truth["healthy"]
    return drop, loss_for_drop(cell[1], kind, drop), float(gain), n_h, n_d


def driveby_report(results: Mapping[DriveByCase, CaseResult], folder: Path, quick: bool) -> str:
    """Tables of f1 error, coverage, failures, campaigns and detectable damage (Markdown).

    Writes ``driveby_cells.md``/``.csv`` (error and coverage per cell and estimator),
    ``driveby_campaigns.md``/``.csv`` (healthy against each damage state),
    ``driveby_detection.md``/``.csv`` (detectable loss per cell and estimator) and the figures
    ``driveby_f1_error.png`` (median error against speed) and ``driveby_detection.png``
    (detectable loss against speed) into ``folder``.
    """
    from vbi.driveby import compare_campaigns
    from vbi.study.driveby_figures import (
        bridge_summary,
        detection_figure,
        error_figure,
        state_summary,
    )
    from vbi.study.report import Table

    lines = ["## f1 error per estimator (all crossings, healthy and damaged)", "",
             "| estimator | crossings | failed | median abs error [%] | 90th pct [%] | "
             "90 % interval coverage | median interval width [% of f1] | mean time [s] |",
             "|---|---|---|---|---|---|---|---|"]
    for method in METHODS:
        rows = _estimates(results, method)
        times = [r.metrics[f"time_{method}"] for r in results.values()]
        if rows:
            median, p90, cover, width = _error_stats(rows)
            stats = f"{median:.2f} | {p90:.2f} | {cover:.0f} % | {width:.2f}"
        else:
            stats = "– | – | – | –"
        lines.append(f"| {method} | {len(results)} | {len(results) - len(rows)} | {stats} | "
                     f"{np.mean(times):.1f} |")

    error_figure(results, METHODS, folder / "driveby_f1_error.png")
    lines += ["", "Per vehicle and bridge (classes, speeds and damage states pooled):", "",
              *bridge_summary(results, METHODS), "",
              "Per vehicle and damage state (the true f1 is the damaged bridge's):", "",
              *state_summary(results, METHODS), "",
              "![median f1 error per estimator and speed](driveby_f1_error.png)"]

    cells = sorted({_cell(c) for c in results})
    table = Table(["vehicle", "bridge", "class", "speed [m/s]", "estimator", "crossings",
                   "failed", "median abs error [%]", "90th pct [%]", "coverage [%]",
                   "median width [% of f1]"])
    best_spectral_beaten, compared = 0, 0
    for cell in cells:
        in_cell = {c: r for c, r in results.items() if _cell(c) == cell}
        medians = {}
        for method in METHODS:
            rows = _estimates(in_cell, method)
            if not rows:
                table.add(*cell, method, len(in_cell), len(in_cell), *(math.nan,) * 4)
                continue
            stats = _error_stats(rows)
            medians[method] = stats[0]
            table.add(*cell, method, len(in_cell), len(in_cell) - len(rows), *stats)
        spectral = [medians[m] for m in SPECTRAL if m in medians]
        if "joint" in medians and spectral:
            compared += 1
            best_spectral_beaten += medians["joint"] < min(spectral)
    table.write(folder, "driveby_cells")

    lines += ["", "## Targets (joint identification)", "",
              "| vehicle | crossings (classes A–B, ≤ 15 m/s) | refused | median abs f1 error | "
              "90 % interval coverage |", "|---|---|---|---|---|"]
    for vehicle in sorted({c.vehicle for c in results}):
        target = {c: r for c, r in results.items() if c.vehicle == vehicle
                  and c.road_class in "AB" and c.speed <= 15.0}
        rows = _estimates(target, "joint")
        if rows:
            median, _, cover, _ = _error_stats(rows)
            lines.append(f"| {vehicle} | {len(target)} | {len(target) - len(rows)} | "
                         f"{median:.2f} % (target ≤ 1 %) | {cover:.0f} % (target 85–95 %) |")
        else:
            lines.append(f"| {vehicle} | {len(target)} | {len(target)} | – | – |")
    lines += ["", f"Joint better than the best spectral estimator on median error in "
              f"{best_spectral_beaten} of {compared} cells where both gave estimates "
              f"(target: all). Per cell: `driveby_cells.md`."]

    campaigns = Table(["vehicle", "bridge", "class", "speed [m/s]", "damage", "estimator",
                       "f1 healthy [Hz]", "f1 later [Hz]", "relative drop [%]", "p-value"])
    detection = Table(["vehicle", "bridge", "class", "speed [m/s]", "damage", "estimator",
                       "healthy crossings", "damaged crossings", "gain",
                       "detectable f1 drop [%]",
                       "detectable stiffness loss [%]", "10 % loss detected (p < 0.05)"])
    damaged = sorted({_state(c) for c in results} - {("healthy", 0.0)})
    best: dict[tuple, tuple[float, str]] = {}
    for cell in cells:
        in_cell = {c: r for c, r in results.items() if _cell(c) == cell}
        for kind, loss in damaged:
            for method in METHODS:
                healthy = _campaign(in_cell, method, ("healthy", 0.0))
                later = _campaign(in_cell, method, (kind, loss))
                detected = "–"
                if healthy and later:
                    comparison = compare_campaigns(healthy, later)
                    detected = "yes" if comparison.detected() else "no"
                    campaigns.add(*cell, f"{kind} {100 * loss:g} %", method,
                                  comparison.healthy.frequency, comparison.later.frequency,
                                  100 * comparison.relative_drop, f"{comparison.p_value:.3g}")
                drop, needed, gain, n_h, n_d = _detectable_losses(in_cell, method, cell, kind)
                detection.add(*cell, kind, method, n_h, n_d, gain, 100 * drop, 100 * needed,
                              detected)
                key = (cell, kind)
                best.setdefault(key, (math.inf, ""))  # "": no estimator detects any loss
                if math.isfinite(needed) and needed < best.get(key, (math.inf, ""))[0]:
                    best[key] = (needed, method)
    campaigns.write(folder, "driveby_campaigns", digits=4)
    detection.write(folder, "driveby_detection")
    if damaged:
        detection_figure(best, DAMAGE_KINDS, folder / "driveby_detection.png", cap=MAX_LOSS)

    lines += ["", f"## Smallest stiffness loss detected by {CAMPAIGN_SIZE} + {CAMPAIGN_SIZE} "
              "crossings (95 % power, 5 % false alarm; best estimator per cell)", "",
              "From the scatter of each estimator's single-crossing estimates in the cell "
              "(healthy and damaged campaigns about their own means; two-sample t-test, "
              "`vbi.driveby.detectable_drop`) and the share of the simulated drop its "
              "estimates follow (the gain), turned into a loss on the FE model "
              "(`loss_for_drop`). ∞: beyond a loss of "
              f"{100 * MAX_LOSS:g} %. Per estimator: `driveby_detection.md`; the campaign "
              "comparisons of the simulated 10 % losses: `driveby_campaigns.md`.", "",
              "| vehicle | bridge | class | speed [m/s] | global loss | zone loss |",
              "|---|---|---|---|---|---|"]
    if damaged:
        lines[-2:-2] = ["![detectable loss per cell](driveby_detection.png) (open markers: "
                        f"no loss up to {100 * MAX_LOSS:g} % detected)", ""]
    for cell in cells:
        entries = []
        for kind in DAMAGE_KINDS:
            needed, method = best.get((cell, kind), (math.nan, ""))
            entries.append(f"{100 * needed:.1f} % ({method})" if method else "–")
        lines.append(f"| {cell[0]} | {cell[1]} | {cell[2]} | {cell[3]:g} | "
                     f"{entries[0]} | {entries[1]} |")
    lines += ["", "Failed: the estimator refused the record (e.g. the joint likelihood's maximum "
              "on the edge of the ±25 % search band); no value is invented for it."]
    if quick:
        lines += ["", "Quick size: one cell, 2 + 2 crossings; the detectable loss rests on the "
                  "scatter of 2 + 2 estimates only."]
    return "\n".join(lines)
