"""``vbi run``: simulate, measure, identify and score one crossing (the paper's scenario)."""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import vbi
from vbi.cli.bridge_report import bridge_summary, moment_envelope_figure, print_bridge
from vbi.cli.common import InputError, identification_work, lcurve_fallback
from vbi.cli.figures import (
    Background,
    force_figure,
    lcurve_figure,
    profile_psd_figure,
    pyplot,
    render,
    save,
)
from vbi.cli.options import (
    DEFAULT_LAM,
    DEFAULT_METHOD,
    add_identification_options,
    add_outputs,
    add_verbosity,
    lam_option,
    non_negative,
    non_negative_integer,
    positive,
    positive_integer,
    real,
    snr_db,
    speed,
    text_option,
)
from vbi.cli.progress import Stages
from vbi.cli.report import fmt, lam_text, table
from vbi.cli.road import is_generated, road_profile
from vbi.crossing import CrossingResult, noise_seed
from vbi.identification._kernels import numpy_unless_it_pays
from vbi.scenario import default_substeps
from vbi.solvers import DEFAULT_SOLVER

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

#: ``vbi run`` defaults: the paper's scenario (§3.1), half-car on span25 over a class A road.
RUN_DEFAULTS: dict[str, Any] = {
    "vehicle": "halfcar",
    "bridge": "span25",
    "road_class": "A",
    "speed": 22.0,
    "seed": 0,
    "noise_seed": None,
    "snr_db": 20.0,
    "solver": DEFAULT_SOLVER,
    "fs": 1000.0,
    "approach": 100.0,
    "substeps": None,
    "lam": DEFAULT_LAM,
    "method": DEFAULT_METHOD,
    "profile": "iso",
    "tyre_patch": 0.24,
}


def add_parser(commands: argparse._SubParsersAction) -> None:
    """Add the ``run`` subcommand to ``commands``."""
    run = commands.add_parser(
        "run", help="simulate, measure, identify and score one crossing (the paper's scenario)",
        description="Simulate a vehicle crossing a bridge over an ISO 8608 road, add noise to "
                    "its accelerometers, identify the axle forces and the road profile, and "
                    "score them against the truth. Options override the --scenario file, "
                    "which overrides the defaults.")
    add_verbosity(run)
    run.add_argument("--scenario", type=Path, metavar="FILE.toml",
                     help="TOML file with any of the keys " + ", ".join(RUN_DEFAULTS)
                          + ", and [[traffic]] tables: other vehicles on the bridge "
                          "(vbi.parameters.load_traffic)")
    run.add_argument("--measured", type=non_negative_integer, metavar="K",
                     help="the vehicle that carries the accelerometers: 0 the scenario's "
                          "vehicle, K the K-th [[traffic]] table of --scenario (default: 0)")
    run.add_argument("--vehicle", type=text_option, metavar="NAME_OR_PATH",
                     help="shipped vehicle name or TOML file (default: halfcar)")
    run.add_argument("--bridge", type=text_option, metavar="NAME_OR_PATH",
                     help="shipped bridge name, TOML file, or 'none' for a rigid road only "
                          "(default: span25)")
    run.add_argument("--road-class", type=text_option, metavar="A-H",
                     help="ISO 8608 road class (default: A)")
    run.add_argument("--seed", type=non_negative_integer,
                     help="seed of the road profile (default: 0)")
    run.add_argument("--noise-seed", type=non_negative_integer, metavar="N",
                     help="seed of the accelerometer noise (default: an independent stream "
                          "derived from --seed, vbi.crossing.noise_seed)")
    run.add_argument("--speed", type=speed, metavar="V",
                     help="vehicle speed [m/s], 0.1 to 60 (default: 22)")
    run.add_argument("--fs", type=positive, metavar="F",
                     help="sampling frequency [Hz] (default: 1000)")
    run.add_argument("--approach", type=non_negative, metavar="L",
                     help="road length before the bridge [m] (default: 100); without a bridge, "
                          "the distance travelled")
    run.add_argument("--substeps", type=positive_integer, metavar="N",
                     help="integration steps per sample (default: the fewest that keep the "
                          "step <= 1 ms: 1 at 1000 Hz, 10 at 100 Hz)")
    run.add_argument("--snr-db", type=snr_db, metavar="DB",
                     help="signal-to-noise ratio of the accelerometer noise [dB], -10 to 80 "
                          "(default: 20)")
    run.add_argument("--solver", choices=tuple(vbi.SOLVERS),
                     help="forward solver: wilson (Wilson-θ reference) or exudyn (multibody "
                          f"engine) (default: {DEFAULT_SOLVER})")
    run.add_argument("--profile", type=text_option, metavar="SPEC",
                     help="the road: iso (ISO 8608 of --road-class and --seed), flat, "
                          "step:X:H, ramp:X1:X2:H, bump:X:L:H[:cosine|half-sine], "
                          "sine:WAVELENGTH:AMPLITUDE [m], or a profile file (CSV x,z [m] or "
                          "NPZ) (default: iso)")
    run.add_argument("--tyre-patch", type=non_negative, metavar="L",
                     help="length of the tyre-patch moving average [m]; 0 switches it off "
                          "(default: 0.24, the paper's)")
    run.add_argument("--effects-at", type=real, nargs="+", metavar="X",
                     help="bridge coordinates [m] (0 at the left end of the deck) at which the "
                          "load-effect maxima and DAF are reported (default: the middle of "
                          "each span)")
    add_identification_options(run, defaults=False)
    add_outputs(run, "vbi-output")
    run.add_argument("--no-plots", action="store_true",
                     help="write the data files and summary only, no figures (matplotlib is "
                          "then not imported)")
    run.set_defaults(handler=command_run)


@dataclass(frozen=True)
class RunSettings:
    """The merged settings of ``vbi run`` (defaults < scenario file < options)."""

    vehicle: str
    bridge: str | None
    road_class: str
    speed: float
    seed: int
    noise_seed: int | None
    snr_db: float
    solver: str
    fs: float
    approach: float
    substeps: int | None
    lam: str | float | None  # None: vbi.identify's default rule
    method: str | None  # None: the rule's own method
    profile: str
    tyre_patch: float
    initial_state: str = "rest"
    drift_correction: tuple[float, float] | None = None
    traffic: tuple[dict[str, Any], ...] = ()
    scenario_folder: str | None = None
    measured: int = 0


_FILE_CONVERTERS: dict[str, Callable[[Any], Any]] = {
    "vehicle": text_option, "bridge": text_option, "road_class": text_option,
    "speed": speed, "seed": non_negative_integer, "noise_seed": non_negative_integer,
    "snr_db": snr_db, "solver": text_option, "fs": positive,
    "approach": non_negative, "substeps": positive_integer, "lam": lam_option,
    "method": text_option, "profile": text_option, "tyre_patch": non_negative,
}


def _scenario_file(path: Path) -> dict[str, Any]:
    """The checked values of a ``--scenario`` TOML file."""
    try:
        with path.open("rb") as stream:
            document = tomllib.load(stream)
    except FileNotFoundError:
        raise InputError(f"scenario file {str(path)!r}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"scenario file {str(path)!r} is a folder") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"scenario file {str(path)!r} is not valid TOML: {exc}") from None
    unknown = sorted(set(document) - set(_FILE_CONVERTERS) - {"traffic"})
    if unknown:
        raise InputError(f"scenario file {str(path)!r}: unknown key(s) {', '.join(unknown)}; "
                         f"accepted: {', '.join(_FILE_CONVERTERS)}, traffic")
    values: dict[str, Any] = {}
    if "traffic" in document:  # checked when the crossing is built (load_traffic)
        traffic = document.pop("traffic")
        values["traffic"] = tuple(traffic) if isinstance(traffic, list) else traffic
        values["scenario_folder"] = str(path.parent)
    for key, value in document.items():
        try:
            values[key] = _FILE_CONVERTERS[key](value)
        except argparse.ArgumentTypeError as exc:
            raise InputError(f"scenario file {str(path)!r}: {key} {exc}") from None
    return values


def run_settings(args: argparse.Namespace) -> RunSettings:
    """Merge the defaults, the ``--scenario`` file and the command-line options."""
    values = dict(RUN_DEFAULTS)
    if args.scenario is not None:
        values.update(_scenario_file(args.scenario))
    for key in RUN_DEFAULTS:
        given = getattr(args, key)
        if given is not None:
            values[key] = given
    if values["solver"] not in vbi.SOLVERS:
        raise InputError(f"solver must be one of {', '.join(vbi.SOLVERS)}, "
                         f"got {values['solver']!r}")
    from vbi.identification.registry import METHODS

    if values["method"] is not None and values["method"] not in METHODS:
        raise InputError(f"method must be one of {', '.join(METHODS)}, "
                         f"got {values['method']!r}")
    if values["bridge"].lower() == "none":
        values["bridge"] = None
    drift = None if args.drift_correction is None else tuple(args.drift_correction)
    measured = 0 if args.measured is None else args.measured
    if measured > len(values.get("traffic", ())):
        raise InputError(f"--measured {measured}: the scenario has "
                         f"{len(values.get('traffic', ()))} traffic vehicle(s); give 0 (the "
                         "scenario's vehicle) or the number of a [[traffic]] table, from 1")
    return RunSettings(**values, initial_state=args.initial_state, drift_correction=drift,
                       measured=measured)


_RUN_FIGURES = ("accelerations.png", "forces.png", "profiles.png", "lcurve.png",
                "moment_envelope.png")


def models(settings: RunSettings) -> tuple[Any, Any]:
    """The vehicle and the bridge (None for ``bridge = none``) the settings name, loaded."""
    vehicle = vbi.load_vehicle(settings.vehicle)
    return vehicle, None if settings.bridge is None else vbi.load_bridge(settings.bridge)


def crossing(settings: RunSettings, loaded: tuple[Any, Any] | None = None):
    """The :class:`vbi.Crossing` of the merged settings.

    ``loaded`` is :func:`models` of the settings if the caller has loaded them already (they
    are read once). With ``[[traffic]]`` tables the crossing is built once without them, for
    the record's duration that a generated track of the traffic must cover
    (:func:`vbi.parameters.load_traffic`), then with them.
    """
    loaded = models(settings) if loaded is None else loaded
    if not settings.traffic:
        return _crossing(settings, (), loaded)
    from vbi.parameters import load_traffic

    duration = _crossing(dataclasses.replace(settings, measured=0), (),
                         loaded).scenario.duration
    traffic = load_traffic(list(settings.traffic) if isinstance(settings.traffic, tuple)
                           else settings.traffic, duration=duration,
                           folder=settings.scenario_folder)
    return _crossing(settings, traffic, loaded)


def _crossing(settings: RunSettings, traffic: tuple, loaded: tuple[Any, Any]) -> vbi.Crossing:
    options = {"lam": settings.lam, "method": settings.method,
               "initial_state": settings.initial_state}
    if settings.drift_correction is not None:
        options["drift_correction"] = settings.drift_correction
    noise = "derived" if settings.noise_seed is None else settings.noise_seed
    common = {"solver": settings.solver, "snr_db": settings.snr_db, "identification": options,
              "measured": settings.measured}
    vehicle, bridge = loaded
    if is_generated(settings.profile):
        return vbi.Crossing.from_names(
            vehicle, bridge, road_class=settings.road_class,
            seed=settings.seed, speed=settings.speed, approach_length=settings.approach,
            fs=settings.fs, substeps=settings.substeps,
            tyre_patch=settings.tyre_patch or None, noise_seed=noise, traffic=traffic, **common)
    travel = settings.approach + (0.0 if bridge is None else bridge.span)
    profile = road_profile(settings.profile, travel + vehicle.axle_spacing + 1.0,
                           settings.tyre_patch)
    scenario = vbi.Scenario(vehicle, bridge, profile, speed=settings.speed,
                            approach_length=settings.approach, fs=settings.fs,
                            substeps=settings.substeps, traffic=traffic)
    return vbi.Crossing(scenario, noise_seed=noise_seed(settings.seed) if noise == "derived"
                        else noise, **common)


#: Largest memory a ``vbi run`` may need [bytes] (4 GB); larger runs are refused before
#: anything is allocated, with the estimate (:func:`memory_estimate`).
MEMORY_LIMIT = 4e9
#: Peak bytes per output sample and per DOF of the coupled system: the response holds the
#: displacement, velocity and acceleration of every DOF (24 B), the identification and the
#: written tables add about a third of that. Measured: the default run (half-car on span25,
#: 44 DOFs) peaks at 168 MB resident, the same run with a 1000 m approach (40 900 samples more)
#: at 227 MB: 1.44 kB per sample, 33 B per sample and DOF.
_BYTES_PER_SAMPLE_DOF = 4 * 8
#: Memory that does not grow with the record [bytes]: the work arrays of the blocked Wilson-θ
#: integration (:data:`vbi.integrators.BLOCK_BYTES`, a few of them) and of the identification.
_FIXED_BYTES = 4 * 16 * 2**20


def memory_estimate(settings: RunSettings,
                    loaded: tuple[Any, Any] | None = None) -> tuple[float, int]:
    """Estimated peak memory of a run [bytes] and its number of integration steps.

    ``loaded``: :func:`models` of the settings, if loaded already.

    ``n_samples × n_dof × 32`` bytes (:data:`_BYTES_PER_SAMPLE_DOF`) plus the work arrays
    (:data:`_FIXED_BYTES`) and the profile (8 bytes per 1 cm), with
    ``n_samples = (distance / speed) fs`` and ``n_dof`` the DOFs of every vehicle (the
    ``[[traffic]]`` ones included) plus the bridge's free DOFs. The blocked integration keeps
    one state per output sample, whatever the substeps.
    """
    vehicle, bridge = models(settings) if loaded is None else loaded
    distance = settings.approach + (0.0 if bridge is None else bridge.span)
    substeps = settings.substeps or default_substeps(settings.fs)
    n_samples = int(distance / settings.speed * settings.fs) + 1
    n_steps = (n_samples - 1) * substeps + 1
    n_dof = vehicle.n_dof + (0 if bridge is None else bridge.n_free)
    n_dof += sum(_traffic_dofs(table, settings.scenario_folder) for table in settings.traffic)
    profile = 8.0 * 8.0 * (distance + vehicle.axle_spacing) / 0.01
    return n_samples * n_dof * _BYTES_PER_SAMPLE_DOF + _FIXED_BYTES + profile, n_steps


def _traffic_dofs(table: Any, folder: str | None) -> int:
    """DOFs of a ``[[traffic]]`` table's vehicle (0 when it does not name one: the table is
    checked, with its message, when the crossing is built)."""
    name = table.get("vehicle") if isinstance(table, dict) else None
    if not isinstance(name, str):
        return 0
    path = Path(folder or ".") / name
    try:
        return vbi.load_vehicle(path if path.suffix == ".toml" and path.exists() else name).n_dof
    except (ValueError, TypeError, OSError):
        return 0


def command_run(args: argparse.Namespace, stages: Stages) -> dict[str, Any]:
    """``vbi run``: simulate, measure, identify and score one crossing."""
    from vbi.crossing import WRITTEN_FILES

    settings = run_settings(args)
    loaded = models(settings)  # read once, for the estimate and the crossing
    needed, n_steps = memory_estimate(settings, loaded)
    if needed > MEMORY_LIMIT:
        raise InputError(
            f"this run would need about {needed / 1e9:.3g} GB of memory ({n_steps} integration "
            f"steps: {settings.approach:g} m approach at {settings.speed:g} m/s, fs = "
            f"{settings.fs:g} Hz); vbi run accepts up to {MEMORY_LIMIT / 1e9:g} GB: lower --fs "
            "or --approach"
        )
    figures = () if args.no_plots else _RUN_FIGURES
    paths = args.outputs.plan(("summary.json", *WRITTEN_FILES, *figures))
    with stages.stage("scenario"):
        chain = crossing(settings, loaded)
    scenario = chain.scenario
    work = identification_work(scenario.n_samples, settings.lam, settings.method)
    early: Background | None = None

    def start_figures(response, measurement) -> None:
        """The figures that need only the simulation, drawn (where forking pays) by a child
        while this process identifies; between two stages, so no drawing thread runs."""
        nonlocal early
        partial = CrossingResult(chain, response, measurement, None, {})
        early = Background(_simulation_figures(paths, partial, args.force))

    try:
        with numpy_unless_it_pays(work):  # one record: numba's import may cost more than it saves
            # the one chain, its stages on the progress line
            result = chain.run(stage=stages.stage,
                               before_identify=None if args.no_plots else start_figures)
        measurement, identification = result.measurement, result.identification
        scores = result.scores()
        axles = []
        for i in range(chain.measured_vehicle.n_axles):
            iri_true, iri_found = _number(scores.iri_true[i]), _number(scores.iri_identified[i])
            span = scores.scored_range[i]
            axles.append({"axle": i + 1,
                          "force_rmse_percent": _number(scores.force_rmse_percent[i]),
                          "profile_rmse": _number(scores.profile_rmse[i]),
                          "iri_true": iri_true, "iri_identified": iri_found,
                          "iri_error_percent": _number(scores.iri_error_percent[i]),
                          "iri_note": scores.notes[i] or None,
                          "iri_range": (None if np.isnan(span).any()
                                        else [float(v) for v in span])})
        with stages.stage("bridge"):
            bridge = bridge_summary(result, args.effects_at)
        with stages.stage("write", str(args.out)):
            result.write(paths["summary.json"].parent, force=args.force)
        if early is not None:
            jobs = _identification_figures(paths, result, args.force)
            with stages.stage("figures", ticking=False):  # it may fork: no drawing thread
                render(jobs)
                early.wait()
    except BaseException:
        if early is not None:  # its child must not write into a folder being removed
            early.abandon()
        raise
    summary = {
        "command": "run",
        "settings": {**vars(settings), "substeps": scenario.substeps,
                     "noise_seed": chain.noise_seed},
        "scenario": {"n_samples": scenario.n_samples,
                     "duration": scenario.duration, "distance": scenario.distance},
        "noise_std": measurement.noise_std,
        "lam": identification.lam, "lam_rule": identification.lam_rule,
        "lcurve_fallback": lcurve_fallback(identification),
        "axles": axles,
        "bridge": bridge,
        "times": dict(stages.times),
        "vbi_version": vbi.__version__,
    }
    return summary


def _number(value: float) -> float | None:
    """``value``, or None for NaN (a score that could not be computed)."""
    return None if np.isnan(value) else float(value)


def _simulation_figures(paths, result: CrossingResult, force: bool) -> list[Callable[[], None]]:
    """The figure jobs of ``vbi run`` that need no identification (``result.identification``
    may be None): accelerations.png, and moment_envelope.png with a bridge."""
    plt = pyplot()
    measurement = result.measurement

    def accelerations() -> None:
        from vbi.plotting import plot_acceleration

        clean = result.truth_arrays()["true_signals"]
        n = len(measurement.sensors)
        figure, axes = plt.subplots(n, 1, sharex=True, figsize=(8, 2.6 * n), squeeze=False)
        for k, ax in enumerate(axes[:, 0]):
            plot_acceleration(measurement.time, measurement.signals[:, k], clean[:, k],
                              sensor=measurement.sensors[k], ax=ax)
        snr = "no noise" if measurement.snr_db is None else f"SNR {measurement.snr_db:g} dB"
        axes[0, 0].set_title(snr, fontsize=9)
        save(plt, figure, paths["accelerations.png"], force, layout="fixed")

    jobs = [accelerations]
    if result.crossing.scenario.bridge is not None:
        jobs.append(lambda: moment_envelope_figure(plt, result, paths["moment_envelope.png"],
                                                   force))
    return jobs


def _identification_figures(paths, result: CrossingResult, force: bool
                            ) -> list[Callable[[], None]]:
    """The other figure jobs of ``vbi run``, largest first: profiles.png (if a wheel is on the
    scored stretch of a rough road), forces.png and lcurve.png (if there is an L-curve)."""
    plt = pyplot()
    measurement, identification = result.measurement, result.identification
    jobs = []
    pairs = []
    for i in range(measurement.axle_positions.shape[1]):
        scored = result.scored_profiles(i)
        if scored is not None:
            pairs += [(profile, profile.name) for profile in scored]
    if any(np.any(profile.z != 0.0) for profile, _ in pairs):  # a PSD needs a rough road
        jobs.append(lambda: profile_psd_figure(plt, pairs, paths["profiles.png"], force))
    jobs.append(lambda: force_figure(plt, identification, paths["forces.png"], force,
                                     true=result.truth("tyre_force")))
    jobs.append(lambda: lcurve_figure(plt, identification, paths["lcurve.png"], force))
    return jobs


def print_run(summary: dict[str, Any], total: float, out: Path) -> None:
    """Print the settings, λ, the per-axle scores and the stage times of ``vbi run``."""
    settings = summary["settings"]
    bridge = settings["bridge"] or "no bridge"
    road = (f"ISO 8608 class {settings['road_class']} (seed {settings['seed']})"
            if is_generated(settings["profile"]) else f"road {settings['profile']}")
    print(f"vbi run: {settings['vehicle']} on {bridge}, {road}, "
          f"{settings['approach']:g} m approach, "
          f"{settings['speed']:g} m/s, {settings['fs']:g} Hz, SNR {settings['snr_db']:g} dB, "
          f"solver {settings['solver']}, {summary['scenario']['n_samples']} samples")
    print(lam_text(summary["lam"], summary["lam_rule"], summary["lcurve_fallback"]))
    rows = [["axle", "force RMSE [%]", "IRI true [m/km]", "IRI identified [m/km]",
             "IRI error [%]", "on x [m]"]]
    for axle in summary["axles"]:
        span = axle["iri_range"]
        rows.append([str(axle["axle"]), fmt(axle["force_rmse_percent"]),
                     fmt(axle["iri_true"]), fmt(axle["iri_identified"]),
                     "n/a" if axle["iri_error_percent"] is None
                     else f"{axle['iri_error_percent']:+.1f}",
                     "n/a" if span is None else f"{span[0]:.1f}-{span[1]:.1f}"])
    print(table(rows))
    for axle in summary["axles"]:
        if axle["iri_note"]:
            print(f"axle {axle['axle']}: {axle['iri_note']}")
    print_bridge(summary.get("bridge"))
    times = ", ".join(f"{name} {seconds:.2f}" for name, seconds in summary["times"].items()
                      if name != "total")
    print(f"times [s]: {times}; total {total:.2f}")
    print(f"outputs in {out}{os.sep}")
