"""The chain of one crossing: simulate → measure → identify → score, in one place.

A :class:`Crossing` holds everything that defines a numerical experiment of vbi: the
:class:`~vbi.scenario.Scenario` (vehicle, bridge, road, speed, sampling), the forward solver,
the noise model of the accelerometers (SNR and seed) and the options of the identification.
:meth:`Crossing.run` simulates it, takes the noisy record, identifies the forces and profiles
and returns a :class:`CrossingResult` holding the three results and the stage timings. The
result scores itself (:meth:`CrossingResult.scores`) and writes itself
(:meth:`CrossingResult.to_arrays`, :meth:`CrossingResult.write`) with the one array vocabulary
of vbi (:data:`ARRAY_NAMES`). ``vbi run``, every study case and the model-to-model study drive
this object; nothing else strings the chain together.

Rules held here once:

* **Solver**: :data:`vbi.solvers.DEFAULT_SOLVER` unless one is named.
* **Noise seed**: the noise of a crossing built by :meth:`Crossing.from_names` from road seed
  ``s`` comes from :func:`noise_seed` ``(s)`` unless a noise seed is given; the studies derive
  theirs with the same function of more parts (:func:`vbi.seeds.derived_seed`). The noise
  stream is ``np.random.default_rng(noise_seed)``.
* **Drift reference of scored profiles**: on the scored stretch of each wheel the true and the
  identified profile are each referenced to their chord between the stretch's ends
  (:func:`vbi.profiles.remove_chord`, the paper's linear correction, §3.2.1).

Units SI; array shapes as in docs/architecture.md (time along axis 0, axles front to rear).
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from collections.abc import Callable, Mapping
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from vbi import _checks
from vbi.errors import ParameterError, ParameterTypeError
from vbi.profiles import Profile, remove_chord
from vbi.response import Measurement, Response, VehicleResponse
from vbi.scenario import Scenario
from vbi.seeds import derived_seed
from vbi.solvers import DEFAULT_SOLVER, Solver, simulate, solver_name
from vbi.vehicle import Vehicle

__all__ = ["ARRAY_NAMES", "Crossing", "CrossingResult", "Scores", "noise_seed"]

#: Options of :func:`vbi.identify` that a crossing passes on.
IDENTIFY_OPTIONS = ("lam", "lam_grid", "method", "initial_state", "drift_correction",
                    "noise_std", "draws")

#: The one array vocabulary of vbi: name -> meaning [unit]; shape (n_samples,),
#: (n_samples, n_axles) or (n_samples, n_sensors) unless stated. In CSV files a per-axle array
#: ``NAME`` becomes the columns ``NAME_axle1``, ``NAME_axle2``, ... (``axle_positions``:
#: ``x_axle1``, ...) and a per-sensor array one column per sensor name.
ARRAY_NAMES: Mapping[str, str] = MappingProxyType({
    "time": "sample times [s]",
    "fs": "sampling frequency [Hz] (scalar)",
    "speed": "vehicle speed [m/s] (scalar)",
    "axle_positions": "road coordinate of each axle [m]",
    "sensors": "sensor names, one per column of the signals (n_sensors,)",
    "signals": "measured (noisy) accelerations [m/s²]",
    "noise_std": "standard deviation of the added noise per channel [m/s²] (n_sensors,)",
    "snr_db": "signal-to-noise ratio of the added noise [dB] (scalar; NaN: none, or stated "
              "by noise_std)",
    "true_signals": "noise-free simulated accelerations [m/s²]",
    "true_force": "simulated dynamic tyre force, Eq. (3), positive in extension [N]",
    "contact_force": "simulated total contact force P − F, compression positive [N]",
    "road_height": "road profile under each wheel [m]",
    "bridge_displacement": "simulated bridge deflection under each wheel, y up [m]",
    "true_contact_displacement": "simulated w_v = w_b + r under each wheel, Eq. (4) [m]",
    "true_states": "simulated vehicle state {y, ẏ} from static equilibrium (n_samples, 2 n_dof)",
    "midspan_displacement": "simulated mid-span deflection, static included, y up [m]",
    "force": "identified dynamic tyre force, positive in extension [N]",
    "force_std": "posterior standard deviation of the identified force [N]",
    "contact_displacement": "identified w_v under each wheel (drift corrected if asked) [m]",
    "contact_displacement_std": "posterior standard deviation of the identified w_v [m]",
    "states": "identified vehicle state {y, ẏ} (n_samples, 2 n_dof)",
    "lam": "regularisation parameter used [(m/s²)²/N²] (scalar)",
    "lcurve_lam": "λ grid of the L-curve [(m/s²)²/N²] (n_lam,)",
    "lcurve_residual_norm": "E_norm of Eq. (12) on the grid [m/s²] (n_lam,)",
    "lcurve_solution_norm": "F_norm of Eq. (13) on the grid [N] (n_lam,)",
    "lcurve_corner": "index of the L-curve corner in the grid (scalar)",
    "scored_x_axle{a}": "road coordinate of the scored stretch of wheel a [m]",
    "scored_true_axle{a}": "true profile of wheel a on its scored stretch, chord removed [m]",
    "scored_identified_axle{a}": "identified profile of wheel a there, chord removed [m]",
})


def noise_seed(road_seed: int | None) -> int | None:
    """The noise seed of a crossing whose road was generated with ``road_seed``.

    An independent stream (:func:`vbi.seeds.derived_seed` of ``"noise"`` and the road seed),
    so that the road and the noise never share random numbers; ``None`` (an unseeded road)
    gives ``None`` (unseeded noise).
    """
    return None if road_seed is None else derived_seed("noise", road_seed)


@dataclass(frozen=True)
class Crossing:
    """One numerical experiment: a scenario, a forward solver, a noise model, an identification.

    Parameters
    ----------
    scenario : Scenario
    solver : str or callable
        Forward solver (:func:`vbi.simulate`); default :data:`vbi.solvers.DEFAULT_SOLVER`.
    snr_db : float or None
        Signal-to-noise ratio of the white noise on each accelerometer [dB] (the paper's
        "SNR of 20", §3.1); ``None`` for a noise-free record, or with ``noise_std``.
    noise_seed : int or None
        Seed of the noise, ``np.random.default_rng(noise_seed)``.
    sensors : tuple of str, optional
        Channels recorded (a subset of the scenario's sensors); default all of them.
    identification : mapping, optional
        Keyword arguments of :func:`vbi.identify` (:data:`IDENTIFY_OPTIONS`: ``lam``,
        ``lam_grid``, ``method``, ``initial_state``, ``drift_correction``, ``noise_std``).
    model : Vehicle, optional
        The vehicle model given to the identification (e.g. with a tyre-stiffness error);
        default the scenario's vehicle. The simulation always uses the scenario's.
    record_start : float, optional
        Road coordinate [m] that triggers the record: it starts at the last sample before the
        front axle reaches it (the laboratory's strain sensor at the bridge entry). Default: the
        whole simulated record.
    scored_range : (float, float), optional
        Road-coordinate stretch ``(x_a, x_b)`` [m] on which profiles are scored; default the
        approach ``(0, approach_length)`` (with no bridge, the whole road travelled).
    solver_options : mapping, optional
        Options of the forward solver.
    measured : int
        The vehicle whose accelerometers are recorded and whose forces and profiles are
        identified and scored: 0 (default) the scenario's own vehicle, k its
        ``traffic[k − 1]`` (:mod:`vbi.traffic`); the other vehicles load the bridge only.
    noise_std : float or tuple of float, optional
        The accelerometers' noise as a standard deviation [m/s²] (one value, or one per
        channel), whatever the signal, instead of an SNR (:meth:`vbi.Response.measure`):
        give ``snr_db=None`` with it.
    """

    scenario: Scenario
    solver: str | Solver = DEFAULT_SOLVER
    snr_db: float | None = 20.0
    noise_seed: int | None = 0
    sensors: tuple[str, ...] | None = None
    identification: Mapping[str, Any] = field(default_factory=dict)
    model: Vehicle | None = None
    record_start: float | None = None
    scored_range: tuple[float, float] | None = None
    solver_options: Mapping[str, Any] = field(default_factory=dict)
    measured: int = 0
    noise_std: float | tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.scenario, Scenario):
            raise ParameterTypeError(
                f"scenario must be a vbi.Scenario, got {type(self.scenario).__name__}")
        if not (isinstance(self.solver, str) or callable(self.solver)):
            raise ParameterTypeError(
                f"solver must be a registered name or a callable, got "
                f"{type(self.solver).__name__}")
        if self.snr_db is not None:
            object.__setattr__(self, "snr_db", _checks.real("snr_db", self.snr_db))
        if self.noise_std is not None:
            if self.snr_db is not None:
                raise ParameterError(
                    f"snr_db={self.snr_db!r} and noise_std={self.noise_std!r}: the noise is "
                    "stated one way, give snr_db=None with noise_std (or noise_std=None)")
            values = _checks.channel_values("noise_std", self.noise_std,
                                            max(np.size(self.noise_std), 1))
            object.__setattr__(self, "noise_std", float(values[0]) if np.ndim(self.noise_std)
                               == 0 else tuple(float(v) for v in values))
        if self.noise_seed is not None and (
                isinstance(self.noise_seed, bool) or not isinstance(self.noise_seed, int)):
            raise ParameterTypeError(
                f"noise_seed must be an int or None, got {self.noise_seed!r}")
        if self.noise_seed is not None and self.noise_seed < 0:
            raise ParameterError(f"noise_seed must be >= 0, got {self.noise_seed}")
        if self.sensors is not None:
            object.__setattr__(self, "sensors", tuple(self.sensors))
        if not isinstance(self.identification, Mapping):
            raise ParameterTypeError(
                f"identification must be a mapping of vbi.identify options, got "
                f"{type(self.identification).__name__}")
        unknown = sorted(set(self.identification) - set(IDENTIFY_OPTIONS))
        if unknown:
            raise ParameterTypeError(
                f"identification got unknown option(s) {', '.join(unknown)}; accepted: "
                f"{', '.join(IDENTIFY_OPTIONS)}")
        object.__setattr__(self, "identification", MappingProxyType(dict(self.identification)))
        object.__setattr__(self, "solver_options", MappingProxyType(dict(self.solver_options)))
        if self.model is not None and not isinstance(self.model, Vehicle):
            raise ParameterTypeError(
                f"model must be a vbi Vehicle or None, got {type(self.model).__name__}")
        if self.record_start is not None:
            object.__setattr__(self, "record_start",
                               _checks.real("record_start", self.record_start))
        if self.scored_range is not None:
            x_a, x_b = _pair("scored_range", self.scored_range)
            object.__setattr__(self, "scored_range", (x_a, x_b))
        if isinstance(self.measured, bool) or not isinstance(self.measured, (int, np.integer)):
            raise ParameterTypeError(
                f"measured must be the int index of a vehicle, got {self.measured!r}")
        if not 0 <= self.measured < self.scenario.n_vehicles:
            raise ParameterError(
                f"measured={self.measured} is not a vehicle of the scenario: 0 is its vehicle, "
                f"1..{self.scenario.n_vehicles - 1} its traffic "
                f"({len(self.scenario.traffic)} vehicles)")

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_names(
        cls,
        vehicle: str | Path | Vehicle = "halfcar",
        bridge: str | Path | Any | None = "span25",
        *,
        noise_seed: int | None | str = "derived",
        **options: Any,
    ) -> Crossing:
        """A crossing over a generated ISO 8608 road.

        Keyword arguments that are fields of :class:`Crossing` (``solver``, ``snr_db``,
        ``identification``, ...) go to it; the others (``road_class``, ``seed``, ``speed``,
        ``approach_length``, ``fs``, ``substeps``, ``distance``, ...) to
        :meth:`vbi.Scenario.from_names`. ``noise_seed="derived"`` (default) takes
        :func:`noise_seed` of the road seed (``seed``, default 0).
        """
        fields = {f.name for f in dataclasses.fields(cls)} - {"scenario", "noise_seed"}
        crossing_options = {key: options.pop(key) for key in list(options) if key in fields}
        scenario = Scenario.from_names(vehicle, bridge, **options)
        if isinstance(noise_seed, str):
            if noise_seed != "derived":
                raise ParameterError(
                    f"noise_seed must be an int, None or 'derived', got {noise_seed!r}")
            noise_seed = globals()["noise_seed"](options.get("seed", 0))
        return cls(scenario, noise_seed=noise_seed, **crossing_options)

    # ------------------------------------------------------------------ the stages
    def simulate(self) -> Response:
        """The forward simulation (:func:`vbi.simulate` with this crossing's solver)."""
        return simulate(self.scenario, self.solver, **self.solver_options)

    def measure(self, response: Response) -> Measurement:
        """The noisy record of ``response``, cut at :attr:`record_start` if given."""
        measurement = response.measure(self.snr_db, noise_std=self.noise_std,
                                       seed=self.noise_seed, sensors=self.sensors,
                                       vehicle=self.measured)
        if self.record_start is None:
            return measurement
        front = measurement.axle_positions[:, 0]
        ahead = self.scenario.direction(self.measured) * (front - self.record_start) >= 0.0
        if not ahead[-1]:
            raise ParameterError(
                f"record_start={self.record_start} m is never reached by the front axle "
                f"(it ends at {front[-1]:.6g} m)")
        first = max(int(np.argmax(ahead)) - 1, 0)
        return Measurement(
            measurement.signals[first:], measurement.fs, measurement.speed,
            measurement.sensors, measurement.axle_positions[first:],
            snr_db=measurement.snr_db, noise_std=measurement.noise_std)

    def identify(self, measurement: Measurement, **overrides: Any) -> Any:
        """:func:`vbi.identify` of ``measurement`` with this crossing's options.

        ``overrides`` replace single options (e.g. ``lam=...``) for this call.
        """
        from vbi.identification import identify

        options = {**self.identification, **overrides}
        return identify(measurement, self.model or self.measured_vehicle, **options)

    def run(self, stage: Callable[[str, str], AbstractContextManager[Any]] | None = None,
            *, simulated: tuple[Response, float] | None = None,
            before_identify: Callable[[Response, Measurement], None] | None = None
            ) -> CrossingResult:
        """Simulate, measure and identify; the result with the stage timings [s].

        ``stage(name, detail)``, if given, is entered around each stage (``"simulate"``,
        ``"measure"``, ``"identify"``), e.g. the command line's progress display
        (:meth:`vbi.cli.progress.Stages.stage`); library code itself draws nothing.
        ``simulated``: this crossing's response, simulated already, and its wall time [s]
        (several crossings that differ only after the simulation share one, e.g. the
        studies' :func:`vbi.study.cases.compute_sharing`); the simulate stage is then skipped.
        ``before_identify(response, measurement)``, if given, is called between the measure
        and the identify stages (``vbi run`` starts there the figures that need no
        identification).
        """
        stage = stage or (lambda name, detail: nullcontext())
        times: dict[str, float] = {}

        def timed(name: str, detail: str, work: Callable[[], Any]) -> Any:
            started = _time.perf_counter()
            with stage(name, detail):
                value = work()
            times[name] = _time.perf_counter() - started
            return value

        if simulated is None:
            response = timed("simulate", self.solver_label, self.simulate)
        else:
            response, times["simulate"] = simulated
        measurement = timed("measure", "", lambda: self.measure(response))
        if before_identify is not None:
            before_identify(response, measurement)
        identification = timed("identify", f"{measurement.n_samples} samples",
                               lambda: self.identify(measurement))
        return CrossingResult(self, response, measurement, identification, times)

    @property
    def measured_vehicle(self) -> Vehicle:
        """The model of the measured vehicle (:attr:`measured`) in the simulation."""
        return self.scenario.vehicles[self.measured]

    @property
    def solver_label(self) -> str:
        """The solver's name (registry name or the callable's name)."""
        return solver_name(self.solver)


@dataclass(frozen=True)
class Scores:
    """Scores of one identified crossing, per axle (front to rear).

    Attributes
    ----------
    force_rmse_percent : ndarray, shape (n_axles,) [%]
        RMSE of the identified dynamic tyre force over the record, % of the peak true dynamic
        force (paper Table 4); NaN where the true dynamic force is zero throughout.
    profile_rmse : ndarray, shape (n_axles,) [m]
        RMSE of the identified against the true profile on each wheel's scored stretch, both
        referenced to their chord between the stretch's ends; NaN where the wheel has fewer
        than 2 samples there.
    profile_rmse_percent : ndarray, shape (n_axles,) [%]
        The same in % of the rms of the (chord-referenced) true profile.
    iri_true, iri_identified : ndarray, shape (n_axles,) [m/km]
        IRI of the true and identified profile on the scored stretch (NaN where it cannot be
        computed: :attr:`notes` says why).
    iri_error_percent : ndarray, shape (n_axles,) [%]
        ``100 (IRI_identified − IRI_true) / IRI_true``.
    scored_range : ndarray, shape (n_axles, 2) [m]
        First and last road coordinate scored per wheel (NaN: none).
    notes : tuple of str
        Per axle, why a score is missing ("" if none is).
    """

    force_rmse_percent: np.ndarray
    profile_rmse: np.ndarray
    profile_rmse_percent: np.ndarray
    iri_true: np.ndarray
    iri_identified: np.ndarray
    iri_error_percent: np.ndarray
    scored_range: np.ndarray
    notes: tuple[str, ...]

    def as_dict(self) -> dict[str, float]:
        """Flat scalar scores ``<name>_axle<a>`` (a = 1 front), as the study cache holds them.

        Names: ``force_rmse`` [%], ``profile_rmse`` [m], ``profile_rmse_percent`` [%],
        ``iri_true``, ``iri_identified`` [m/km], ``iri_error`` [%].
        """
        flat: dict[str, float] = {}
        for name, values in (("force_rmse", self.force_rmse_percent),
                             ("profile_rmse", self.profile_rmse),
                             ("profile_rmse_percent", self.profile_rmse_percent),
                             ("iri_true", self.iri_true), ("iri_identified", self.iri_identified),
                             ("iri_error", self.iri_error_percent)):
            for axle, value in enumerate(values):
                flat[f"{name}_axle{axle + 1}"] = float(value)
        return flat


@dataclass(frozen=True)
class CrossingResult:
    """What :meth:`Crossing.run` gives: the response, the record, the identification.

    Attributes
    ----------
    crossing : Crossing
    response : Response
        Forward simulation (the truth).
    measurement : Measurement
        The noisy record given to the identification.
    identification : Identification
    times : dict of str to float [s]
        Wall time of the stages ``simulate``, ``measure``, ``identify``.
    """

    crossing: Crossing
    response: Response
    measurement: Measurement
    identification: Any
    times: dict[str, float]

    # ------------------------------------------------------------------ alignment
    @property
    def _first(self) -> int:
        """Index in the response of the measurement's first sample."""
        return self.response.time.size - self.measurement.n_samples

    def truth(self, name: str) -> np.ndarray:
        """A per-sample array of the response on the measurement's samples: the measured
        vehicle's (:attr:`Crossing.measured`) for the per-vehicle arrays."""
        source = self.response
        if name in _VEHICLE_ARRAYS:
            source = self.response.vehicle_response(self.crossing.measured)
        return np.asarray(getattr(source, name))[self._first:]

    def with_identification(self, **overrides: Any) -> CrossingResult:
        """The same simulation and record identified again with some options changed."""
        started = _time.perf_counter()
        identification = self.crossing.identify(self.measurement, **overrides)
        times = dict(self.times, identify=_time.perf_counter() - started)
        crossing = replace(self.crossing,
                           identification={**self.crossing.identification, **overrides})
        return replace(self, crossing=crossing, identification=identification, times=times)

    # ------------------------------------------------------------------ scoring
    def scored_range(self) -> tuple[float, float]:
        """The road-coordinate stretch ``(x_a, x_b)`` [m] on which profiles are scored."""
        if self.crossing.scored_range is not None:
            return self.crossing.scored_range
        scenario, measured = self.crossing.scenario, self.crossing.measured
        if measured == 0:
            if scenario.bridge is None:
                return 0.0, float(self.measurement.axle_positions[:, -1].max() + 0.0)
            return 0.0, scenario.approach_length
        # a traffic vehicle: the road it drives before the bridge, else its whole path
        positions = self.measurement.axle_positions
        low, high = float(positions.min()), float(positions.max())
        if scenario.bridge is not None:
            bridge_end = scenario.bridge_start + scenario.bridge.span
            if scenario.direction(measured) > 0 and low < scenario.bridge_start:
                return low, min(high, scenario.bridge_start)
            if scenario.direction(measured) < 0 and high > bridge_end:
                return max(low, bridge_end), high
        return low, high

    def scored_profiles(self, axle: int) -> tuple[Profile, Profile] | None:
        """True and identified profile of wheel ``axle`` (0 = front) on its scored stretch.

        Both are referenced to their chord between the stretch's ends ``max(x_a, first x)``
        and ``min(x_b, last x)`` of the wheel's path (:func:`vbi.profiles.remove_chord`). The
        true profile is the simulated ``w_v = w_b + r`` (the road on the approach). ``None``
        if the wheel has fewer than 2 samples on the stretch.
        """
        x_a, x_b = self.scored_range()
        x = self.measurement.axle_positions[:, axle]
        true = self.truth("contact_displacement")[:, axle]
        found = self.identification.contact_displacement[:, axle]
        if x[-1] < x[0]:  # a vehicle travelling in -x: along increasing x
            x, true, found = x[::-1], true[::-1], found[::-1]
        inside = (x >= x_a) & (x <= x_b)
        if inside.sum() < 2:
            return None
        low, high = max(x_a, float(x[0])), min(x_b, float(x[-1]))
        true = remove_chord(x, true, low, high)
        found = remove_chord(x, found, low, high)
        return (Profile(x[inside], true[inside], name=f"true, axle {axle + 1}"),
                Profile(x[inside], found[inside], name=f"identified, axle {axle + 1}"))

    def scores(self) -> Scores:
        """Force RMSE, profile RMSE and IRI per axle (:class:`Scores`)."""
        from vbi.metrics import force_rmse_percent, iri

        n_axles = self.measurement.axle_positions.shape[1]
        nan = np.full(n_axles, math.nan)
        true_force = self.truth("tyre_force")
        moving = np.abs(true_force).max(axis=0) > 0.0  # a flat rigid road: no dynamic force
        rmse = nan.copy()
        if moving.any():
            rmse[moving] = force_rmse_percent(self.identification.forces[:, moving],
                                              true_force[:, moving])
        profile_rmse, profile_percent = nan.copy(), nan.copy()
        iri_true, iri_found, ranges = nan.copy(), nan.copy(), np.full((n_axles, 2), math.nan)
        notes = []
        for axle in range(n_axles):
            pair = self.scored_profiles(axle)
            still = [] if moving[axle] else ["no dynamic force: force RMSE undefined"]
            if pair is None:
                notes.append("; ".join([*still, "the wheel is not on the scored stretch"]))
                continue
            true, found = pair
            ranges[axle] = true.start, true.end
            error = _rms(found.z - true.z)
            profile_rmse[axle] = error
            rms = _rms(true.z)
            profile_percent[axle] = 100.0 * error / rms if rms > 0.0 else math.nan
            try:
                iri_true[axle], iri_found[axle] = iri(true), iri(found)
                notes.append("; ".join(still))
            except ParameterError as exc:
                notes.append("; ".join([*still, f"IRI n/a: {exc}"]))
        with np.errstate(divide="ignore", invalid="ignore"):
            iri_error = 100.0 * (iri_found - iri_true) / iri_true
        return Scores(rmse, profile_rmse, profile_percent, iri_true, iri_found, iri_error,
                      ranges, tuple(notes))

    def load_effects(self, positions: Any = "mesh") -> Any:
        """Displacement, moment, shear and acceleration of the deck during the crossing, with
        their static parts (:func:`vbi.load_effects.compute_load_effects`).

        ``positions``: bridge coordinates [m] (0 at the left end of the deck), or ``"mesh"``.
        """
        from vbi.load_effects import compute_load_effects

        return compute_load_effects(self.response, positions)

    # ------------------------------------------------------------------ output
    def to_arrays(self) -> dict[str, np.ndarray]:
        """Every array of the crossing under the names of :data:`ARRAY_NAMES`."""
        arrays = self.measurement_arrays()
        arrays.update(self.truth_arrays())
        arrays.update(self.identification.to_arrays())
        for axle in range(self.measurement.axle_positions.shape[1]):
            pair = self.scored_profiles(axle)
            if pair is not None:
                arrays[f"scored_x_axle{axle + 1}"] = pair[0].x
                arrays[f"scored_true_axle{axle + 1}"] = pair[0].z
                arrays[f"scored_identified_axle{axle + 1}"] = pair[1].z
        return arrays

    def measurement_arrays(self) -> dict[str, np.ndarray]:
        """The record: time, fs, speed, axle positions, sensors, signals, noise."""
        m = self.measurement
        return {"time": m.time, "fs": np.asarray(m.fs),
                "speed": np.asarray(m.speed), "axle_positions": m.axle_positions,
                "sensors": np.array(m.sensors), "signals": m.signals,
                "noise_std": m.noise_std,
                "snr_db": np.asarray(math.nan if m.snr_db is None else m.snr_db)}

    def truth_arrays(self) -> dict[str, np.ndarray]:
        """The simulated truth on the record's samples."""
        response = self.response
        sensors = response.vehicle_response(self.crossing.measured).sensors
        columns = [sensors.index(name) for name in self.measurement.sensors]
        arrays = {
            "true_signals": self.truth("sensor_acceleration")[:, columns],
            "true_force": self.truth("tyre_force"),
            "contact_force": self.truth("contact_force"),
            "road_height": self.truth("road_height"),
            "bridge_displacement": self.truth("bridge_displacement"),
            "true_contact_displacement": self.truth("contact_displacement"),
            "true_states": np.hstack([self.truth("vehicle_displacement"),
                                      self.truth("vehicle_velocity")]),
        }
        if response.midspan_displacement is not None:
            arrays["midspan_displacement"] = self.truth("midspan_displacement")
        return arrays

    def write(self, folder: str | Path, *, force: bool = False) -> dict[str, Path]:
        """Write ``measurement.csv``, ``forces.csv``, ``profiles.csv`` and ``results.npz``.

        ``measurement.csv`` is the noisy record in the format ``vbi identify`` reads (a
        ``time`` column and one column per sensor); ``forces.csv`` and ``profiles.csv`` hold
        the per-axle arrays of :data:`ARRAY_NAMES` as ``NAME_axle<a>`` columns; ``results.npz``
        holds :meth:`to_arrays`. Each file is written atomically; an existing one stops the
        write unless ``force``.

        Returns
        -------
        dict of str to Path
        """
        from vbi import __version__, io

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        paths = {name: folder / name for name in WRITTEN_FILES}
        io.check_new(list(paths.values()), force=force)
        arrays = self.to_arrays()
        m, scenario = self.measurement, self.crossing.scenario
        snr = (f"noise at SNR {m.snr_db:g} dB" if m.snr_db is not None
               else "no noise" if not np.any(m.noise_std)
               else "noise of std " + ", ".join(f"{v:.3g}" for v in m.noise_std) + " m/s²")
        io.write_csv(paths["measurement.csv"],
                     {"time": arrays["time"],
                      **io.sensor_columns(arrays["signals"], m.sensors)},
                     comments=[f"vbi {__version__}: simulated accelerometers [m/s²] with {snr}, "
                               "time [s]",
                               f"speed {m.speed:g} m/s; rear axle at x = "
                               f"{m.axle_positions[0, -1]:g} m at the first sample"],
                     force=force)
        io.write_csv(paths["forces.csv"],
                     {"time": arrays["time"],
                      **io.axle_columns(arrays, ("axle_positions", "true_force", "force",
                                                 "force_std"))},
                     comments=["dynamic tyre forces [N] (Eq. 3, positive in extension), time "
                               "[s], axle positions x [m]; true_* simulated, the others "
                               "identified"], force=force)
        io.write_csv(paths["profiles.csv"],
                     {"time": arrays["time"],
                      **io.axle_columns(arrays, ("axle_positions", "road_height",
                                                 "true_contact_displacement",
                                                 "contact_displacement",
                                                 "contact_displacement_std"))},
                     comments=["road height and contact displacement w_v = w_b + r (Eq. 4) "
                               "under each wheel [m], time [s], axle positions x [m]; the "
                               "identified w_v is raw unless a drift correction was asked for "
                               f"({scenario.bridge_start:g} m: bridge start)"], force=force)
        io.write_npz(paths["results.npz"], arrays, force=force)
        return paths


#: Per-vehicle arrays of a response (:class:`~vbi.response.VehicleResponse`): the measured
#: vehicle's are scored.
_VEHICLE_ARRAYS = frozenset(
    {f.name for f in dataclasses.fields(VehicleResponse)} | {"contact_displacement"})

#: Files written by :meth:`CrossingResult.write`.
WRITTEN_FILES = ("measurement.csv", "forces.csv", "profiles.csv", "results.npz")


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def _pair(name: str, value: Any) -> tuple[float, float]:
    if isinstance(value, str) or np.ndim(value) != 1 or len(value) != 2:
        raise ParameterError(f"{name} must be two road coordinates (x_a, x_b) [m], got {value!r}")
    x_a, x_b = _checks.real(f"{name}[0]", value[0]), _checks.real(f"{name}[1]", value[1])
    if not x_a < x_b:
        raise ParameterError(f"{name} must have x_a < x_b, got ({x_a}, {x_b})")
    return x_a, x_b

