"""Model-to-model study: the Exudyn multibody simulator against the Wilson-θ reference.

Both simulators solve the same coupled equations (docs/architecture.md) with different models
(Exudyn items with a user-function contact, against assembled matrices) and different
second-order integrators (generalised-α with ρ∞ = 0.9, against Wilson-θ with θ = 1.421). Their
difference is therefore time-integration error: it should be small at the paper's 1 ms step and
shrink about 4× when the step is halved (observed order ≈ 2).

Cases (issue #3):

* the half-car over span15, span25 and span35 on ISO 8608 classes A, C and E at 22 m/s, 100 m
  approach, sampled at 1000 Hz (the paper's rate) and integrated at 1 ms (``substeps = 1``) and
  0.5 ms (``substeps = 2``);
* the laboratory vehicles lab-v1 and lab-v2 over the 5.4 m lab beam at the experiment's speeds
  0.46, 0.93 and 1.63 m/s, 1 m approach, sampled at 100 Hz as in the experiment. A 10 ms step
  would be a poor reference (Wilson-θ elongates the 4-5 Hz pitch period by about 1.5 % there,
  SPEC §5), so the lab cases are integrated at 1 ms (``substeps = 10``) and 0.5 ms
  (``substeps = 20``), the same steps as the half-car; the outputs stay on the 100 Hz grid.

Every case has its own ISO 8608 realisation (``seed = base seed + case index``, smoothed by the
0.24 m tyre-patch average of ``Scenario.from_names``): with one seed for all, the classes would
only scale one profile and the rows would repeat each other.

For every tyre force, sensor acceleration and the mid-span displacement (total, static
included) it reports ``max|exudyn − wilson| / max|wilson|`` at both steps and the observed order
``log2(difference at Δt / difference at Δt/2)``; it writes ``model_to_model.csv`` and
``model_to_model.md`` to ``--out`` (atomically, :mod:`vbi.io`). Each crossing is a
:class:`vbi.Crossing` with the solver named; only its forward stage runs here.

Usage::

    python studies/model_to_model.py --out DIR [--quick] [--seed N]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from vbi import io
from vbi.crossing import Crossing
from vbi.response import Response
from vbi.scenario import Scenario


@dataclasses.dataclass(frozen=True)
class Case:
    """One crossing of the study, integrated at ``1 / (fs · substeps)`` and at half of it."""

    vehicle: str
    bridge: str
    road_class: str
    speed: float  # [m/s]
    approach_length: float  # [m]
    fs: float  # [Hz], output sampling
    substeps: int  # integration steps per sample at the coarse step
    distance: float | None = None  # [m], default approach + span


HALF_CAR_CASES = tuple(Case("halfcar", span, road_class, 22.0, 100.0, 1000.0, 1)
                       for span in ("span15", "span25", "span35")
                       for road_class in ("A", "C", "E"))
LAB_CASES = tuple(Case(vehicle, "lab-beam", "A", speed, 1.0, 100.0, 10)
                  for vehicle in ("lab-v1", "lab-v2") for speed in (0.46, 0.93, 1.63))
#: CI size: a 10 m approach instead of 100 m, and the fastest lab crossing.
QUICK_CASES = (Case("halfcar", "span25", "A", 22.0, 10.0, 1000.0, 1),
               Case("lab-v1", "lab-beam", "A", 1.63, 1.0, 100.0, 10))

#: Target for the half-car at 1 ms (issue #3): max difference <= 0.2 % of the peak.
HALF_CAR_TARGET = 0.2e-2

FIELDS = ["vehicle", "bridge", "road_class", "speed", "seed", "fs", "substeps", "step",
          "quantity", "peak", "max_abs_difference", "relative_difference", "order",
          "wilson_time", "exudyn_time"]


def quantities(response: Response) -> dict[str, np.ndarray]:
    """The compared signals of one response, by name."""
    signals = {f"tyre_force_{i + 1}": response.tyre_force[:, i]
               for i in range(response.tyre_force.shape[1])}
    signals.update({f"acceleration_{name}": response.sensor_acceleration[:, k]
                    for k, name in enumerate(response.sensors)})
    if response.midspan_displacement is not None:
        signals["midspan_displacement"] = response.midspan_displacement
    return signals


def compare(scenario: Scenario) -> list[dict]:
    """Run both simulators on ``scenario`` and with half its step; one row per signal and step.

    ``order`` is filled in on the rows of the finer step (NaN on the coarse ones).
    """
    rows, coarse = [], {}
    for substeps in (scenario.substeps, 2 * scenario.substeps):
        case = dataclasses.replace(scenario, substeps=substeps)
        started = time.perf_counter()
        wilson = Crossing(case, solver="wilson").simulate()
        middle = time.perf_counter()
        exudyn = Crossing(case, solver="exudyn").simulate()
        timing = (middle - started, time.perf_counter() - middle)
        reference, other = quantities(wilson), quantities(exudyn)
        for name, signal in reference.items():
            peak = float(np.abs(signal).max())
            difference = float(np.abs(other[name] - signal).max())
            order = math.log2(coarse[name] / difference) if name in coarse else math.nan
            coarse.setdefault(name, difference)
            rows.append({"fs": case.fs, "substeps": substeps, "step": case.step,
                         "quantity": name, "peak": peak, "max_abs_difference": difference,
                         "relative_difference": difference / peak, "order": order,
                         "wilson_time": timing[0], "exudyn_time": timing[1]})
    return rows


def run(cases: Sequence[Case], *, seed: int = 2026, progress: bool = True) -> list[dict]:
    """All rows of the study for ``cases``; case ``k`` uses the profile seed ``seed + k``."""
    rows = []
    for k, case in enumerate(cases):
        started = time.perf_counter()
        scenario = Crossing.from_names(
            case.vehicle, case.bridge, road_class=case.road_class, seed=seed + k,
            speed=case.speed, approach_length=case.approach_length, fs=case.fs,
            substeps=case.substeps, distance=case.distance).scenario
        for row in compare(scenario):
            rows.append({"vehicle": case.vehicle, "bridge": case.bridge,
                         "road_class": case.road_class, "speed": case.speed, "seed": seed + k,
                         **row})
        if progress:
            print(f"[{k + 1}/{len(cases)}] {case.vehicle} on {case.bridge}, class "
                  f"{case.road_class}, {case.speed:g} m/s: {time.perf_counter() - started:.1f} s",
                  file=sys.stderr, flush=True)
    return rows


def _case_key(row: dict) -> tuple:
    return row["vehicle"], row["bridge"], row["road_class"], row["speed"]


def markdown(rows: list[dict]) -> str:
    """Summary per vehicle, then one line per case and signal."""
    cases = list(dict.fromkeys(_case_key(r) for r in rows))
    lines = [
        "# Exudyn against Wilson-θ (model-to-model)", "",
        "Difference = max|exudyn − wilson| / max|wilson| over the crossing, in % of the peak, "
        "at the coarse step Δt and at Δt/2; order = log2 of the ratio of the two differences "
        "(2 for second-order integrators). Tyre forces are the dynamic forces of the contact "
        "elements (Eq. 3): the tyres of the half-car, the suspensions of the rigid-wheel "
        "laboratory vehicles. The mid-span displacement is total (static included). "
        "Exudyn: generalised-α, ρ∞ = 0.9; Wilson-θ: θ = 1.421. The laboratory cases are "
        "sampled at 100 Hz, as the experiment, and integrated with substeps 10 and 20 "
        "(1 ms and 0.5 ms).", "",
        "## Summary", "",
        "| vehicle | cases | fs [Hz] | Δt [ms] | worst at Δt [%] | worst at Δt/2 [%] "
        "| order: min / median | wall time at Δt, Wilson / Exudyn [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for vehicle in dict.fromkeys(r["vehicle"] for r in rows):
        mine = [r for r in rows if r["vehicle"] == vehicle]
        coarse_step = max(r["step"] for r in mine)
        coarse = [r for r in mine if r["step"] == coarse_step]
        fine = [r for r in mine if r["step"] != coarse_step]
        orders = [r["order"] for r in fine]
        n_cases = len({_case_key(r) for r in mine})
        per_case = {_case_key(r): (r["wilson_time"], r["exudyn_time"]) for r in coarse}
        lines.append(
            f"| {vehicle} | {n_cases} | {mine[0]['fs']:g} | {coarse_step * 1e3:g} | "
            f"{100 * max(r['relative_difference'] for r in coarse):.3f} | "
            f"{100 * max(r['relative_difference'] for r in fine):.4f} | "
            f"{min(orders):.2f} / {float(np.median(orders)):.2f} | "
            f"{max(t[0] for t in per_case.values()):.2f} / "
            f"{max(t[1] for t in per_case.values()):.2f} (slowest case) |")
    lines += ["", "## Every case", "",
              "| vehicle | bridge | class | speed [m/s] | signal | peak | Δt [ms] | at Δt [%] "
              "| at Δt/2 [%] | order |", "|---|---|---|---|---|---|---|---|---|---|"]
    for case in cases:
        mine = [r for r in rows if _case_key(r) == case]
        coarse_step = max(r["step"] for r in mine)
        for name in dict.fromkeys(r["quantity"] for r in mine):
            coarse = next(r for r in mine if r["quantity"] == name and r["step"] == coarse_step)
            fine = next(r for r in mine if r["quantity"] == name and r["step"] != coarse_step)
            lines.append(
                f"| {case[0]} | {case[1]} | {case[2]} | {case[3]:g} | {name} | "
                f"{coarse['peak']:.4g} | {coarse_step * 1e3:g} | "
                f"{100 * coarse['relative_difference']:.4f} | "
                f"{100 * fine['relative_difference']:.4f} | {fine['order']:.2f} |")
    lines.append("")
    lines.append("Peaks: tyre forces [N], accelerations [m/s²], mid-span displacement [m].")
    return "\n".join(lines) + "\n"


def write(rows: list[dict], out: Path) -> tuple[Path, Path]:
    """Write ``model_to_model.csv`` and ``model_to_model.md`` to ``out``; return their paths."""
    out.mkdir(parents=True, exist_ok=True)
    csv_path, md_path = out / "model_to_model.csv", out / "model_to_model.md"
    io.write_table_csv(csv_path, FIELDS, rows, force=True)
    io.write_text(md_path, markdown(rows), force=True)
    return csv_path, md_path


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True,
                        help="folder for model_to_model.csv and model_to_model.md")
    parser.add_argument("--quick", action="store_true",
                        help="two short cases (CI size) instead of the 15 of the issue")
    parser.add_argument("--seed", type=int, default=2026,
                        help="base seed of the road profiles (case k uses seed + k)")
    args = parser.parse_args(argv)
    rows = run(QUICK_CASES if args.quick else HALF_CAR_CASES + LAB_CASES, seed=args.seed)
    _, md_path = write(rows, args.out)
    print(md_path.read_text(encoding="utf-8"))
    half_car = [r for r in rows if r["vehicle"] == "halfcar"]
    if half_car:
        coarse_step = max(r["step"] for r in half_car)
        worst = max(r["relative_difference"] for r in half_car if r["step"] == coarse_step)
        verdict = "meets" if worst <= HALF_CAR_TARGET else "MISSES"
        print(f"half-car at {coarse_step * 1e3:g} ms: worst difference {100 * worst:.3f} % of "
              f"peak, {verdict} the target of {100 * HALF_CAR_TARGET:.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
