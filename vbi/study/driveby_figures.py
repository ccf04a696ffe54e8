"""Figures and the per-bridge summary of the drive-by study (issue 14).

Kept apart from :mod:`vbi.study.driveby`, which defines the cases and the tables: these read
the same per-crossing metrics (``m_f1``, ``m_failed``, ``f1_true``) and the detectable losses
the tables computed, and draw them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from vbi.study.driveby import _estimates, _state
from vbi.study.report import figure, save_figure

__all__ = ["bridge_summary", "detection_figure", "error_figure", "state_summary"]

#: Marker per road class in :func:`detection_figure`.
_CLASS_MARKERS = {"A": "o", "B": "s", "C": "^"}


def _signed_errors(results: Mapping, method: str) -> list[tuple]:
    """``(case, f1 error [%])``, estimate − truth over truth, of every crossing ``method`` did
    not refuse (:func:`vbi.study.driveby._estimates`)."""
    return [(case, 100.0 * (f - true) / true)
            for case, f, _, _, true in _estimates(results, method)]


def _abs_errors(results: Mapping, method: str) -> list[tuple]:
    """``(case, |f1 error| [%])`` of every crossing ``method`` did not refuse."""
    return [(case, abs(error)) for case, error in _signed_errors(results, method)]


def bridge_summary(results: Mapping, methods: Sequence[str]) -> list[str]:
    """Markdown table: per vehicle and bridge, each estimator's median |f1 error| [%] over the
    crossings it did not refuse (classes, speeds and damage states pooled) and the share it
    refused [%]."""
    lines = ["| vehicle | bridge | crossings | "
             + " | ".join(f"{m}: median [%] (refused)" for m in methods) + " |",
             "|---|---|---|" + "---|" * len(methods)]
    for vehicle, bridge in sorted({(c.vehicle, c.bridge) for c in results}):
        group = {c: r for c, r in results.items() if (c.vehicle, c.bridge) == (vehicle, bridge)}
        entries = []
        for method in methods:
            errors = [e for _, e in _abs_errors(group, method)]
            refused = 100.0 * (1.0 - len(errors) / len(group))
            entries.append(f"{np.median(errors):.2f} ({refused:.0f} %)" if errors
                           else f"– ({refused:.0f} %)")
        lines.append(f"| {vehicle} | {bridge} | {len(group)} | " + " | ".join(entries) + " |")
    return lines


def state_summary(results: Mapping, methods: Sequence[str]) -> list[str]:
    """Markdown table: per vehicle and damage state (healthy, or kind and loss), each
    estimator's median |f1 error| [%] and its median signed error [%] (estimate − truth).

    An estimator held by its nominal (healthy) model is accurate on the healthy crossings and
    wrong by the whole frequency drop on the damaged ones: pooled medians hide that, this
    table shows it."""
    def state(case) -> str:  # the label of :func:`vbi.study.driveby._state`
        kind, loss = _state(case)
        return kind if loss == 0.0 else f"{kind} {100 * loss:g} %"

    lines = ["| vehicle | state | crossings | "
             + " | ".join(f"{m}: median abs / signed [%]" for m in methods) + " |",
             "|---|---|---|" + "---|" * len(methods)]
    for vehicle, label in sorted({(c.vehicle, state(c)) for c in results}):
        group = {c: r for c, r in results.items() if (c.vehicle, state(c)) == (vehicle, label)}
        entries = []
        for method in methods:
            signed = [error for _, error in _signed_errors(group, method)]
            entries.append(f"{np.median(np.abs(signed)):.2f} / {np.median(signed):+.2f}"
                           if signed else "–")
        lines.append(f"| {vehicle} | {label} | {len(group)} | " + " | ".join(entries) + " |")
    return lines


def error_figure(results: Mapping, methods: Sequence[str], path: Path,
                 target: float = 1.0) -> Path:
    """Median |f1 error| [%] against speed, one line per estimator, one panel per vehicle (rows)
    and bridge (columns); classes and damage states pooled; ``target`` [%] dashed."""
    vehicles = sorted({c.vehicle for c in results})
    bridges = sorted({c.bridge for c in results})
    fig, axes = figure(len(vehicles), len(bridges), size=(3.6, 3.0))
    for row, vehicle in enumerate(vehicles):
        for col, bridge in enumerate(bridges):
            ax = axes[row, col]
            group = {c: r for c, r in results.items()
                     if (c.vehicle, c.bridge) == (vehicle, bridge)}
            speeds = sorted({c.speed for c in group})
            ax.set_title(f"{vehicle}, {bridge}", fontsize=9)
            if not group:
                ax.text(0.5, 0.5, "no crossings", transform=ax.transAxes, ha="center")
                ax.set_axis_off()
                continue
            for method in methods:
                errors = _abs_errors(group, method)
                medians = [np.median([e for c, e in errors if c.speed == v] or [math.nan])
                           for v in speeds]
                ax.plot(speeds, medians, "o-", label=method)
            ax.axhline(target, color="k", linestyle="--", linewidth=0.8)
            ax.set_yscale("log")
            ax.set_ylim(0.1, 100.0)
            ax.set_xticks(speeds)
            ax.set_xlabel("speed [m/s]")
            ax.set_ylabel("median |f1 error| [%]")
    axes[0, 0].legend(fontsize=8)
    return save_figure(fig, path)


def detection_figure(best: Mapping[tuple, tuple[float, str]], kinds: Sequence[str],
                     path: Path, cap: float) -> Path:
    """Smallest detectable stiffness loss [%] (best estimator per cell) against speed: one panel
    per vehicle (rows) and damage kind (columns), a colour per bridge, a marker per class.

    ``best`` maps ``((vehicle, bridge, class, speed), kind)`` to ``(loss [-], estimator)``;
    cells with no finite loss are drawn at ``cap`` [-] (open markers: not detectable). The
    bridges are set side by side about each speed so that their markers do not hide each
    other (and the classes a little apart within a bridge)."""
    vehicles = sorted({cell[0] for cell, _ in best} | {"halfcar"})
    bridges = sorted({cell[1] for cell, _ in best})
    colours = {b: f"C{i}" for i, b in enumerate(bridges)}
    speeds = sorted({cell[3] for cell, _ in best})
    spacing = min(np.diff(speeds), default=1.0)
    offsets = {b: spacing * 0.12 * (i - 0.5 * (len(bridges) - 1)) for i, b in enumerate(bridges)}
    shifts = {k: spacing * 0.03 * (i - 1) for i, k in enumerate(_CLASS_MARKERS)}
    fig, axes = figure(len(vehicles), len(kinds), size=(4.2, 3.2))
    for row, vehicle in enumerate(vehicles):
        for col, kind in enumerate(kinds):
            ax = axes[row, col]
            for (cell, k), (loss, _) in sorted(best.items()):
                if cell[0] != vehicle or k != kind:
                    continue
                _, bridge, road_class, speed = cell
                shown = math.isfinite(loss)
                x = speed + offsets[bridge] + shifts.get(road_class, 0.0)
                ax.plot(x, 100.0 * (loss if shown else cap),
                        _CLASS_MARKERS.get(road_class, "x"), color=colours[bridge],
                        fillstyle="full" if shown else "none")
            ax.axhline(10.0, color="k", linestyle="--", linewidth=0.8)
            ax.set_ylim(0.0, 100.0 * cap * 1.05)
            ax.set_xticks(speeds)
            ax.set_title(f"{vehicle}, {kind} loss", fontsize=9)
            ax.set_xlabel("speed [m/s]")
            ax.set_ylabel("detectable stiffness loss [%]")
    handles = [axes[0, 0].plot([], [], "o", color=c, label=b)[0] for b, c in colours.items()]
    handles += [axes[0, 0].plot([], [], m, color="grey", label=f"class {k}")[0]
                for k, m in _CLASS_MARKERS.items()]
    axes[0, 0].legend(handles=handles, fontsize=7)
    return save_figure(fig, path)

