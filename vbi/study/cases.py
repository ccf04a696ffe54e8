"""The cases of the studies: one :class:`vbi.Crossing` each, and what is kept of its result.

A case is a frozen dataclass of plain parameters (the cache key, :mod:`vbi.study.cache`);
:func:`compute` builds its :class:`~vbi.crossing.Crossing`, runs it and keeps its scores
(:meth:`vbi.crossing.CrossingResult.scores`) as a :class:`~vbi.study.cache.CaseResult`. The
chain itself lives only in :mod:`vbi.crossing`. Three kinds:

* :class:`CrossingCase`: the half-car (or any vehicle with tyres) over a 100 m approach and a
  bridge (paper §3.1). Scores (:class:`vbi.crossing.Scores`): force RMSE per axle (Table 4),
  the RMSE of the identified profile under each wheel on the approach (true and identified each
  referenced to their chord over that stretch: the paper's linear drift correction), and the
  IRI of the true and identified profile under each wheel on the approach (Table 5: wheel 2).
* :class:`LabCase`: a laboratory vehicle over the lab beam (paper §3.2), the record starting
  when the front axle enters the beam, identified with an unknown initial state and the
  paper's linear drift correction between bridge entry and exit. Scores: the error of the
  profile under wheel 2 on the beam (road plus beam deflection) and of its PSD.
* :class:`LambdaRulesCase`: the half-car crossing of :class:`CrossingCase`, identified by the
  smoother with the λ of each rule (L-curve, GCV, maximum marginal likelihood). Scores per rule:
  force RMSE, IRI error and the coverage of the ±2σ bands.

Every random number comes from the case's own seeds (:func:`vbi.seeds.derived_seed`
chooses them when the cases are built), so a case gives the same numbers on any executor.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from dataclasses import dataclass

import numpy as np

from vbi import _checks
from vbi.errors import ParameterError, ParameterTypeError
from vbi.identification.registry import LAM_RULES
from vbi.study.cache import CaseResult

__all__ = ["BAND_Z", "LAMBDA_RULES", "UNCERTAINTY_VARIANTS", "CrossingCase", "LabCase",
           "LambdaRulesCase", "UncertaintyCase", "compute", "compute_sharing", "crossing_of",
           "lab_profile", "profile_band_inside", "simulation_key"]

#: An output flag, not a parameter: it stays out of the cache key (:mod:`vbi.study.cache`).
_OUTPUT_FLAG = {"key": False}

#: Geometric scale of the laboratory model: the lab axle spacing over the half-car's
#: (0.4 m / 4.75 m, paper §2.2 and Table 1). Used only for the stand-in lab profile.
LAB_SCALE = 0.4 / 4.75


@dataclass(frozen=True)
class CrossingCase:
    """One simulated crossing of the paper's theoretical study (§3.1).

    Parameters
    ----------
    vehicle, bridge : str
        Shipped model names (``"halfcar"``, ``"span25"``).
    road_class : str
        ISO 8608 class of the generated profile (A–E).
    profile_seed, noise_seed : int
        Seeds of the profile realisation and of the measurement noise.
    solver : str
        Forward solver giving the "measured" accelerations (``"wilson"`` or ``"exudyn"``).
    speed : float [m/s]
    fs : float [Hz]
    snr_db : float [dB]
    approach_length : float [m]
    lam : str
        λ rule passed to :func:`vbi.identify` (``"lcurve"``, ``"gcv"``, ``"ml"``).
    tyre_factor : float
        Factor on every tyre stiffness of the vehicle *given to the identification* (1: the
        true vehicle; 0.9 / 1.1: a ±10 % model error). The simulation always uses the true one.
    keep_arrays : bool
        Also return the time series for figures (not part of the cache key).
    """

    vehicle: str = "halfcar"
    bridge: str = "span25"
    road_class: str = "A"
    profile_seed: int = 0
    noise_seed: int = 0
    solver: str = "wilson"
    speed: float = 22.0
    fs: float = 1000.0
    snr_db: float = 20.0
    approach_length: float = 100.0
    lam: str = "lcurve"
    tyre_factor: float = 1.0
    keep_arrays: bool = dataclasses.field(default=False, metadata=_OUTPUT_FLAG)


@dataclass(frozen=True)
class LabCase:
    """One simulated laboratory run (paper §2.2, §3.2).

    Parameters
    ----------
    vehicle : str
        ``"lab-v1"`` or ``"lab-v2"``.
    speed : float [m/s]
        Paper: 0.46, 0.93, 1.63.
    profile_seed, noise_seed : int
    fs : float [Hz]
        Paper: 100.
    substeps : int
        Integration steps per sample of the forward simulation.
    snr_db : float [dB]
        Noise level per channel, σ from the mean square of the whole simulated record (the
        1 m track included), as :meth:`vbi.Response.measure` does.
    approach_length : float [m]
        Track before the beam; the vehicle starts on it at rest on the road, and the record
        starts when the front axle reaches the beam.
    keep_arrays : bool
    """

    vehicle: str = "lab-v1"
    speed: float = 0.46
    profile_seed: int = 0
    noise_seed: int = 0
    fs: float = 100.0
    substeps: int = 10
    snr_db: float = 20.0
    approach_length: float = 1.0
    keep_arrays: bool = dataclasses.field(default=False, metadata=_OUTPUT_FLAG)


#: The λ rules compared by :class:`LambdaRulesCase`, in report order (L-curve first: the
#: reference the others are compared with): those of the random-walk prior of Eq. (11), whose
#: method is dynamic programming (``"road-ml"``, ``"latent-ml"``, ``"matern-ml"``, ... belong to
#: their own priors, compared in :class:`UncertaintyCase`).
LAMBDA_RULES = tuple(rule for rule, entry in LAM_RULES.items() if entry.method == "dp")


@dataclass(frozen=True)
class LambdaRulesCase:
    """One half-car crossing identified by the smoother with each λ rule of :data:`LAMBDA_RULES`.

    The scenario is that of :class:`CrossingCase` with the half-car and Wilson-θ data; the
    study builds these cases with the seeds of the Table 4 grid
    (:func:`vbi.study.grid.grid_case`), so a cell compares directly with Table 4.

    Parameters
    ----------
    bridge : str
        Shipped bridge name (``"span15"``, ``"span25"``, ``"span35"``).
    road_class : str
        ISO 8608 class of the generated profile (A–E).
    profile_seed, noise_seed : int
        Seeds of the profile realisation and of the measurement noise.
    speed : float [m/s]
    snr_db : float [dB]
    approach_length : float [m]
    """

    bridge: str = "span25"
    road_class: str = "A"
    profile_seed: int = 0
    noise_seed: int = 0
    speed: float = 22.0
    snr_db: float = 20.0
    approach_length: float = 100.0


#: The priors and λ rules compared by :class:`UncertaintyCase`: name -> (lam, method) of
#: :func:`vbi.identify` (the random-walk prior of Eq. 11 with each λ rule, and the road prior).
UNCERTAINTY_VARIANTS = {
    "lcurve": ("lcurve", "smoother"),
    "gcv": ("gcv", "smoother"),
    "ml": ("ml", "smoother"),
    "road": ("road-ml", "road"),
    "latent": ("latent-ml", "latent"),
    "matern": ("matern-ml", "matern"),
    "matern-tail": ("matern-tail-ml", "matern-tail"),
    "matern-shared": ("matern-shared-ml", "matern-shared"),
}
#: Wilson-θ steps per 1 ms sample of the uncertainty study's crossings (a 0.1 ms step). The
#: identification models the continuous vehicle, exactly discretised; at one step per sample
#: Wilson-θ's own error (period elongation near the wheel-hop modes) is part of the data and
#: moved the identified IRI by −0.10 to −0.27 % of itself (docs/uncertainty.md, session 11);
#: 10 and 40 steps give the same metrics to three digits.
UNCERTAINTY_SUBSTEPS = 10
#: Nominal probability of the force and profile bands, and of the IRI intervals.
BAND_LEVEL = 0.95
IRI_LEVEL = 0.90
#: Half-width of the nominal 95 % bands in posterior standard deviations: Φ⁻¹(0.975).
BAND_Z = 1.959963984540054


def profile_band_inside(result) -> tuple[np.ndarray, np.ndarray]:
    """For an identified run whose identification holds posterior draws of ``w_v``
    (:func:`vbi.identification.posterior.draws_of`): per sample of each wheel on the scored
    stretch (:meth:`vbi.crossing.CrossingResult.scored_range`; the wheels one after the other),
    whether the true profile lies inside the :data:`BAND_LEVEL` band of the draws, both
    referenced to the draws' chord (:func:`vbi.identification.posterior.profile_bands`), and
    the band's standard deviation [m]."""
    from vbi.identification.posterior import draws_of, profile_bands
    from vbi.profiles import remove_chord

    draws = draws_of(result.identification)
    x_a, x_b = result.scored_range()
    inside, std = [], []
    for axle in range(draws.shape[2]):
        x = result.measurement.axle_positions[:, axle]
        bands = profile_bands(x, draws[:, :, axle], x_a, x_b, level=BAND_LEVEL)
        truth = remove_chord(x, result.truth("contact_displacement")[:, axle],
                             *bands.reference)[(x >= x_a) & (x <= x_b)]
        inside.append((truth >= bands.lower) & (truth <= bands.upper))
        std.append(bands.std)
    return np.concatenate(inside), np.concatenate(std)


@dataclass(frozen=True)
class UncertaintyCase:
    """One half-car crossing identified with every prior and rule of :data:`UNCERTAINTY_VARIANTS`.

    The scenario of :class:`LambdaRulesCase` (half-car, Wilson-θ data); parameters likewise;
    ``variants``: the keys of :data:`UNCERTAINTY_VARIANTS` to identify with (default all);
    ``substeps``: Wilson-θ steps per output sample (default :data:`UNCERTAINTY_SUBSTEPS`, a
    0.1 ms step; the data are the samples at 1000 Hz either way).
    """

    bridge: str = "span25"
    road_class: str = "A"
    profile_seed: int = 0
    noise_seed: int = 0
    speed: float = 22.0
    snr_db: float = 20.0
    approach_length: float = 100.0
    variants: tuple[str, ...] = tuple(UNCERTAINTY_VARIANTS)
    substeps: int = UNCERTAINTY_SUBSTEPS

    def __post_init__(self) -> None:
        _checks.positive_int("substeps", self.substeps)
        unknown = set(self.variants) - set(UNCERTAINTY_VARIANTS)
        if unknown or not self.variants:
            raise ParameterError(
                f"variants must be a non-empty tuple of {', '.join(UNCERTAINTY_VARIANTS)}; "
                f"got {self.variants!r}")


#: Sampling frequency of the λ-rule and uncertainty crossings [Hz]: the Table 4 grid's.
GRID_FS = 1000.0


def simulation_key(case: object) -> tuple | None:
    """What the forward simulation of ``case`` depends on; None if it shares it with no case.

    Cases with equal keys simulate the same crossing (vehicle, bridge, road realisation,
    speed, sampling, approach, solver and its step: the noise, the λ rule and the model given
    to the identification come after the simulation), so :func:`compute_sharing` simulates
    them once. The Table 4 grid's crossings are simulated for Table 4, the λ rules and the
    tyre-stiffness mismatch of ``vehicles``; the uncertainty study's with its own, finer step
    (:data:`UNCERTAINTY_SUBSTEPS`), once for all its cases of a crossing.
    """
    if isinstance(case, CrossingCase):
        return ("crossing", case.vehicle, case.bridge, case.road_class, case.profile_seed,
                case.solver, case.speed, case.fs, case.approach_length)
    if isinstance(case, (LambdaRulesCase, UncertaintyCase)):
        key = ("crossing", "halfcar", case.bridge, case.road_class, case.profile_seed,
               "wilson", case.speed, GRID_FS, case.approach_length)
        # the uncertainty study's own integration step: shared among its cases only
        return key + (case.substeps,) if isinstance(case, UncertaintyCase) else key
    return None


#: A forward simulation shared by several cases: the response and its wall time [s].
_Shared = tuple  # (Response, float)


def compute(case: CrossingCase | LabCase | LambdaRulesCase | UncertaintyCase,
            shared: _Shared | None = None) -> CaseResult:
    """Compute one case (dispatch on its type).

    ``shared``: the (response, simulation wall time [s]) of the case's crossing, simulated
    already (:func:`compute_sharing`); default: the case simulates its crossing itself.
    """
    if isinstance(case, UncertaintyCase):
        return _uncertainty(case, shared)
    if isinstance(case, CrossingCase):
        return _crossing(case, shared)
    if isinstance(case, LabCase):
        return _lab(case)
    if isinstance(case, LambdaRulesCase):
        return _lambda_rules(case, shared)
    raise ParameterTypeError(
        f"case must be a CrossingCase, LabCase or LambdaRulesCase, got {type(case).__name__}"
    )


def compute_sharing(cases: tuple) -> list[CaseResult]:
    """The results of ``cases``, all of one :func:`simulation_key`, from one simulation.

    The numbers are those of :func:`compute` of each case alone (the same response, noise and
    identification); ``time_simulate`` is the wall time of the one simulation.
    """
    cases = tuple(cases)
    keys = {simulation_key(case) for case in cases}
    if len(keys) != 1 or None in keys:
        raise ParameterError(
            f"compute_sharing needs cases of one simulation key, got {len(keys)} key(s): "
            f"{sorted(map(str, keys))}")
    started = time.perf_counter()
    response = crossing_of(cases[0]).simulate()
    shared = (response, time.perf_counter() - started)
    return [compute(case, shared) for case in cases]


def _rmse(error: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(error))))


def _scaled_tyres(vehicle, factor: float):
    """``vehicle`` with every tyre stiffness multiplied by ``factor``."""
    if factor == 1.0:
        return vehicle
    axles = tuple(
        dataclasses.replace(axle, tyre_stiffness=factor * axle.tyre_stiffness)
        for axle in vehicle.axles
    )
    name = f"{vehicle.name} (tyre stiffness x{factor:g})"
    return dataclasses.replace(vehicle, axles=axles, name=name)


@functools.cache
def _shipped(kind: str, name: str):
    """The shipped vehicle or bridge ``name``, read once per process.

    Reading a shipped model scans every parameter file (about 25 ms of CPU), once per case
    otherwise; the models are immutable, so every case of a worker can share one.
    """
    from vbi.parameters import load_bridge, load_vehicle

    return (load_vehicle if kind == "vehicle" else load_bridge)(name)


def crossing_of(case: CrossingCase | LabCase | LambdaRulesCase):
    """The :class:`vbi.Crossing` of a case."""
    from vbi.crossing import Crossing

    if isinstance(case, CrossingCase):
        crossing = Crossing.from_names(
            _shipped("vehicle", case.vehicle), _shipped("bridge", case.bridge),
            road_class=case.road_class, seed=case.profile_seed,
            speed=case.speed, fs=case.fs, approach_length=case.approach_length,
            noise_seed=case.noise_seed, solver=case.solver, snr_db=case.snr_db,
            identification={"lam": case.lam})
        if case.tyre_factor != 1.0:
            crossing = dataclasses.replace(
                crossing, model=_scaled_tyres(crossing.scenario.vehicle, case.tyre_factor))
        return crossing
    if isinstance(case, (LambdaRulesCase, UncertaintyCase)):
        return Crossing.from_names(
            _shipped("vehicle", "halfcar"), _shipped("bridge", case.bridge),
            road_class=case.road_class, seed=case.profile_seed,
            speed=case.speed, fs=GRID_FS, approach_length=case.approach_length,
            substeps=case.substeps if isinstance(case, UncertaintyCase) else None,
            noise_seed=case.noise_seed, solver="wilson", snr_db=case.snr_db,
            identification={"lam": "lcurve", "method": "smoother"})
    if isinstance(case, LabCase):
        return _lab_crossing(case)
    raise ParameterTypeError(
        f"case must be a CrossingCase, LabCase or LambdaRulesCase, got {type(case).__name__}"
    )


def _crossing(case: CrossingCase, shared: _Shared | None = None) -> CaseResult:
    result = crossing_of(case).run(simulated=shared)
    identification = result.identification
    # Force RMSE over the whole record (Table 4); profile RMSE and IRI on the approach, chord
    # referenced (vbi.crossing: accelerations cannot observe the vehicle's rigid-body drift).
    metrics: dict[str, float] = result.scores().as_dict()
    metrics["lam"] = float(identification.lam)
    lcurve = identification.lcurve
    metrics["lcurve_fallback"] = float(lcurve is not None and lcurve.fallback is not None)
    metrics["time_simulate"] = result.times["simulate"]
    metrics["time_identify"] = result.times["identify"]
    metrics["n_samples"] = float(result.measurement.n_samples)
    arrays = result.to_arrays() if case.keep_arrays else {}
    return CaseResult(metrics=metrics, arrays=arrays)


def lab_profile(length: float, seed: int):
    """The stand-in for the paper's lab track profile (its Figure 3 is not available as data).

    An ISO 8608 class A realisation generated at full scale (0.01–10 cycle/m, 0.24 m tyre
    patch) and scaled geometrically to the model by :data:`LAB_SCALE` in both length and
    height: ``z_lab(x) = s · z(x / s)``.

    Parameters
    ----------
    length : float [m]
        Length of the lab profile, from road coordinate 0.
    seed : int

    Returns
    -------
    Profile
    """
    from vbi.profiles import Profile, iso8608_profile

    full = iso8608_profile("A", length / LAB_SCALE, seed=seed, spacing=0.02)
    return Profile(LAB_SCALE * full.x, LAB_SCALE * full.z,
                   name=f"ISO 8608 class A scaled by {LAB_SCALE:.4f}")


#: Factor by which λ is divided and multiplied to measure its effect on a lab run's profile.
LAB_LAM_FACTOR = 100.0

#: Band over which the lab PSDs are compared [cycle/m]: from the lowest line of the Welch
#: estimate (segments of a quarter of the 5.4 m beam: 4 / 5.4 ≈ 0.74 cycle/m) to 10 cycle/m,
#: the highest the paper's Figures 13 and 15 discuss.
LAB_PSD_BAND = (0.7, 10.0)


def _lab_crossing(case: LabCase):
    """The lab run as a crossing: the record starts at the beam entry, the identification
    starts from an unknown state and corrects the drift between beam entry and exit."""
    import vbi
    from vbi.crossing import Crossing

    vehicle = _shipped("vehicle", case.vehicle)
    bridge = _shipped("bridge", "lab-beam")
    # Two samples past the rear axle's bridge exit, so that the exit is inside the record.
    distance = case.approach_length + bridge.span + 2.0 * case.speed / case.fs
    profile = lab_profile(distance + vehicle.axle_spacing + 0.05, case.profile_seed)
    scenario = vbi.Scenario(vehicle, bridge, profile, speed=case.speed,
                            approach_length=case.approach_length, fs=case.fs,
                            substeps=case.substeps, distance=distance)
    entry, exit_ = scenario.bridge_start, scenario.bridge_start + bridge.span
    return Crossing(
        scenario, solver="wilson", snr_db=case.snr_db, noise_seed=case.noise_seed,
        # the record starts when the front axle reaches the beam (the paper's strain sensors)
        record_start=entry, scored_range=(entry, exit_),
        identification={"lam": "lcurve", "initial_state": "unknown",
                        "drift_correction": (entry, exit_)})


def _lab(case: LabCase) -> CaseResult:
    import vbi

    result = crossing_of(case).run()
    rear = result.measurement.axle_positions.shape[1] - 1
    scores = result.scores()
    truth, found = result.scored_profiles(rear)
    metrics: dict[str, float] = {
        name: value for name, value in scores.as_dict().items()
        if name.startswith(("force_rmse", "profile_rmse"))}  # the beam is too short for IRI
    metrics["profile_correlation"] = float(np.corrcoef(found.z, truth.z)[0, 1])
    metrics["spatial_step"] = case.speed / case.fs
    # How much λ matters: the largest change of the profile RMSE [% of itself] when λ is
    # divided or multiplied by LAB_LAM_FACTOR.
    error = scores.profile_rmse[rear]
    lam = result.identification.lam
    metrics["lam_sensitivity_percent"] = max(
        100.0 * abs(result.with_identification(lam=lam * f).scores().profile_rmse[rear] - error)
        / error
        for f in (1.0 / LAB_LAM_FACTOR, LAB_LAM_FACTOR)
    )
    true_psd, identified_psd = vbi.psd(truth), vbi.psd(found)
    band = (true_psd.n >= LAB_PSD_BAND[0]) & (true_psd.n <= LAB_PSD_BAND[1])
    # Mean absolute log10 ratio of the PSDs over the band (0: identical spectra).
    metrics["psd_log_error"] = float(
        np.mean(np.abs(np.log10(identified_psd.G_d[band] / true_psd.G_d[band])))
    )
    metrics["psd_resolution"] = float(true_psd.n[0])
    metrics["lam"] = float(lam)
    lcurve = result.identification.lcurve
    metrics["lcurve_fallback"] = float(lcurve is not None and lcurve.fallback is not None)

    arrays: dict[str, np.ndarray] = {}
    if case.keep_arrays:
        arrays = result.to_arrays()
        arrays |= {"psd_n": true_psd.n, "psd_true": true_psd.G_d,
                   "psd_identified": identified_psd.G_d}
    return CaseResult(metrics=metrics, arrays=arrays)


def _lambda_rules(case: LambdaRulesCase, shared: _Shared | None = None) -> CaseResult:
    """Metrics of every λ rule for one crossing.

    Metrics (``<rule>`` one of :data:`LAMBDA_RULES`): ``iri_true`` [m/km] of the approach
    profile under wheel 2 (:meth:`vbi.crossing.CrossingResult.scores`);
    ``noise_variance_true`` [(m/s²)²], the mean over channels of the noise variance added;
    per rule ``<rule>_lam`` [(m/s²)² / N²], ``<rule>_lam_index`` (nearest value of the default
    grid),
    ``<rule>_at_grid_edge`` (1: the first or last grid value), ``<rule>_force_rmse_1``,
    ``_2`` and their mean ``<rule>_force_rmse`` [%] (the paper's Table 4 measure),
    ``<rule>_iri`` [m/km],
    ``<rule>_iri_error`` [%] ``= 100 |IRI(identified) − IRI(true)| / IRI(true)``, the fraction
    of samples inside ±2σ ``<rule>_coverage_force``, ``<rule>_coverage_contact`` (as
    :func:`vbi.identify` returns them, start ``"rest"``) and ``<rule>_coverage_contact_true_start``
    (smoother given the true ``X̂_1``; the force coverage does not depend on the start, and
    the smoother's step-held forces would add a half-step lag against the true force at the
    sample times), ``<rule>_noise_variance`` [(m/s²)²] estimated by the smoother,
    ``<rule>_time`` [s] of the identification.
    """
    from vbi.identification import default_lam_grid, smoother
    from vbi.identification.statespace import vehicle_state_space

    # the L-curve (LAMBDA_RULES[0]) with the smoother
    first = crossing_of(case).run(simulated=shared)
    response, measurement = first.response, first.measurement
    vehicle = first.crossing.scenario.vehicle
    grid = default_lam_grid(vehicle)
    system = vehicle_state_space(vehicle, measurement.sensors, measurement.fs)
    rows, _ = smoother.output_rows(system, vehicle)  # F then w_v (undamped tyres)
    true_start = np.concatenate([response.vehicle_displacement[0], response.vehicle_velocity[0],
                                 -response.tyre_force[0]])  # X̂_1 = {y, ẏ, g = −F}
    true_force = response.tyre_force
    true_contact = response.contact_displacement
    rear = vehicle.n_axles - 1
    metrics: dict[str, float] = {
        "noise_variance_true": float(np.mean(measurement.noise_std**2)),
    }
    for rule in LAMBDA_RULES:
        result = first if rule == first.crossing.identification["lam"] else (
            first.with_identification(lam=rule))
        identified, elapsed = result.identification, result.times["identify"]
        scores = result.scores()
        rmse = scores.force_rmse_percent
        iri_true, iri_identified = scores.iri_true[rear], scores.iri_identified[rear]
        metrics["iri_true"] = float(iri_true)
        force_inside = np.abs(identified.forces - true_force) <= 2.0 * identified.force_std
        contact_inside = (np.abs(identified.contact_displacement - true_contact)
                          <= 2.0 * identified.contact_displacement_std)
        # The bands' own calibration: the smoother at the same λ, started from the true X̂_1.
        known = smoother.smooth(system, measurement.signals, identified.lam,
                                initial_state=true_start, initial_force_known=True,
                                outputs=rows)
        mapped = known.states @ rows.T
        known_inside = np.abs(mapped - np.hstack([true_force, true_contact])) <= 2.0 * (
            known.output_std
        )
        index = int(np.argmin(np.abs(np.log(grid / identified.lam))))
        metrics |= {
            f"{rule}_lam": identified.lam,
            f"{rule}_lam_index": index,
            f"{rule}_at_grid_edge": float(index in (0, grid.size - 1)),
            f"{rule}_force_rmse_1": float(rmse[0]),
            f"{rule}_force_rmse_2": float(rmse[1]),
            f"{rule}_force_rmse": float(np.mean(rmse)),
            f"{rule}_iri": float(iri_identified),
            f"{rule}_iri_error": float(abs(scores.iri_error_percent[rear])),
            f"{rule}_coverage_force": float(force_inside.mean()),
            f"{rule}_coverage_contact": float(contact_inside.mean()),
            f"{rule}_coverage_contact_true_start": float(
                known_inside[:, vehicle.n_axles :].mean()
            ),
            f"{rule}_noise_variance": float(identified.info["noise_variance"]),
            f"{rule}_time": elapsed,
        }
    return CaseResult(metrics=metrics)


def _uncertainty(case: UncertaintyCase, shared: _Shared | None = None) -> CaseResult:
    """Metrics of each prior/rule of ``case.variants`` for one crossing (``<v>`` its key).

    ``iri_true`` [m/km] (wheel 2, approach), ``gd_true`` [m³] (the class's G_d(n0) the road
    was generated with); per variant ``<v>_force_rmse`` [%] (mean of the axles, Table 4
    measure), ``<v>_iri_error`` [%] (signed, wheel 2), ``<v>_coverage_force`` (share of
    samples whose true force is inside the nominal 95 % band, ±1.96 σ), ``<v>_coverage_profile``
    (share of the approach samples of both wheels inside the 95 % profile band: for the priors
    with posterior draws (road, latent, matern) the band of the chord-referenced draws against the
    chord-referenced truth; for the random-walk prior, which has no draws, ±1.96 σ of the raw
    ``w_v`` against the raw truth), ``<v>_profile_rmse`` [m] (chord-referenced, mean of the
    wheels), ``<v>_time`` [s]. Priors with draws: ``<v>_profile_std`` [m] (rms posterior std
    of the chord-referenced profile), ``<v>_iri_covered`` (1 if the 90 % IRI interval holds
    the true IRI), ``<v>_iri_lower``, ``<v>_iri_upper``. Latent and Matérn priors:
    ``<v>_corner_frequency`` [Hz], ``<v>_corner_over_zero`` (``f_c / f_z``, 0 without a
    zero). Road prior: ``road_gd`` [m³] and its 95 % interval
    ``road_gd_low``, ``road_gd_high``, ``road_gd_covered``,
    ``road_class_correct``, ``road_class_probability`` (of the true class).
    """
    from vbi.identification.posterior import draws_of
    from vbi.identification.registry import DEFAULT_DRAWS, draw_users
    from vbi.metrics import iri
    from vbi.profiles import ISO8608_CLASSES, Profile

    def options(name: str) -> dict[str, str | int]:
        lam, method = UNCERTAINTY_VARIANTS[name]
        if method in draw_users():  # profile bands and IRI intervals from the draws
            return {"lam": lam, "method": method, "draws": DEFAULT_DRAWS}
        return {"lam": lam, "method": method}

    crossing = crossing_of(case)
    first = dataclasses.replace(
        crossing, identification={**crossing.identification, **options(case.variants[0])}
    ).run(simulated=shared)
    measurement = first.measurement
    n_axles = measurement.axle_positions.shape[1]
    rear = n_axles - 1
    metrics: dict[str, float] = {"gd_true": ISO8608_CLASSES[case.road_class][1]}
    for name in case.variants:
        # every variant identifies the same record (one simulation, one measurement)
        result = first if name == case.variants[0] else first.with_identification(**options(name))
        identified, elapsed = result.identification, result.times["identify"]
        method = options(name)["method"]
        scores = result.scores()
        metrics["iri_true"] = float(scores.iri_true[rear])
        true_force = result.truth("tyre_force")
        force_inside = np.abs(identified.forces - true_force) <= BAND_Z * identified.force_std
        x_a, x_b = result.scored_range()
        inside_profile = []
        if "contact_displacement_draws" in identified.info:  # road and latent priors
            draws = draws_of(identified)
            inside, band_std = profile_band_inside(result)
            inside_profile.append(inside)
            metrics[f"{name}_profile_std"] = float(np.sqrt(np.mean(band_std**2)))
            x = measurement.axle_positions[:, rear]
            on = (x >= x_a) & (x <= x_b)
            values = np.array([iri(Profile(x[on], draw[on])) for draw in draws[:, :, rear]])
            tail = 0.5 * (1.0 - IRI_LEVEL)
            low, high = np.quantile(values, [tail, 1.0 - tail])
            metrics |= {
                f"{name}_iri_covered": float(low <= metrics["iri_true"] <= high),
                f"{name}_iri_lower": float(low), f"{name}_iri_upper": float(high),
            }
        if "corner_frequency" in identified.info:  # latent prior
            metrics[f"{name}_corner_frequency"] = float(identified.info["corner_frequency"])
        if "zero_frequency" in identified.info:  # f_c / f_z of the force prior (0: no zero)
            metrics[f"{name}_corner_over_zero"] = float(
                identified.info["corner_frequency"] / identified.info["zero_frequency"])
        if method == "road":
            g_low, g_high = identified.info["roughness_interval"]
            probability = identified.info["roughness_class_probability"]
            metrics |= {
                "road_gd": float(identified.info["roughness"]),
                "road_gd_low": float(g_low), "road_gd_high": float(g_high),
                "road_gd_covered": float(g_low <= metrics["gd_true"] <= g_high),
                "road_class_correct": float(identified.info["roughness_class"]
                                            == case.road_class),
                "road_class_probability": float(probability[case.road_class]),
            }
        if "contact_displacement_draws" not in identified.info:
            for axle in range(n_axles):
                x = measurement.axle_positions[:, axle]
                on = (x >= x_a) & (x <= x_b)
                error = (identified.contact_displacement[on, axle]
                         - result.truth("contact_displacement")[on, axle])
                inside_profile.append(np.abs(error)
                                      <= BAND_Z * identified.contact_displacement_std[on, axle])
        metrics |= {
            f"{name}_force_rmse": float(np.mean(scores.force_rmse_percent)),
            f"{name}_iri_error": float(scores.iri_error_percent[rear]),
            f"{name}_coverage_force": float(force_inside[1:].mean()),  # sample 1 is known
            f"{name}_coverage_profile": float(np.concatenate(inside_profile).mean()),
            f"{name}_profile_rmse": float(np.nanmean(scores.profile_rmse)),
            f"{name}_time": elapsed,
        }
    return CaseResult(metrics=metrics)
