"""One crossing: a vehicle, a bridge (or none), a road profile, a speed and a sampling rate.

Timing (docs/architecture.md): at t = 0 the rear axle is at road coordinate x = 0 and every
axle is on the road; the vehicle moves in +x at ``speed``, constant unless an ``acceleration``
or a ``speed_profile`` is given (:mod:`vbi.motion`); the record ends when the
rear axle has travelled ``distance`` (by default to the end of the bridge,
``approach_length + span``, or to ``approach_length`` without a bridge), plus
``free_vibration`` seconds during which the vehicle drives on along the road beyond and the
bridge vibrates freely. Samples are at ``t_k = k / fs``, ``k = 0 … n_samples − 1``; the
integration step is ``1 / (fs · substeps)``, at most 1 ms by default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vbi import _checks
from vbi.bridge import Bridge
from vbi.errors import ParameterError, ParameterTypeError
from vbi.motion import SpeedProfile
from vbi.profiles import Profile, iso8608_profile
from vbi.vehicle import Vehicle

#: Margin [m] of generated profiles beyond the front axle's last position.
_PROFILE_MARGIN = 1.0
#: Largest integration step of the default ``substeps`` [s].
MAX_STEP = 1e-3


def default_substeps(fs: float) -> int:
    """Fewest integration steps per sample that keep the step ``1 / (fs · n)`` <= 1 ms."""
    fs = _checks.positive("fs", fs)
    return max(1, math.ceil(1.0 / (fs * MAX_STEP) * (1.0 - 1e-12)))



@dataclass(frozen=True)
class Scenario:
    """A vehicle crossing a bridge over a rough road at constant speed.

    Parameters
    ----------
    vehicle : Vehicle
    bridge : Bridge or None
        ``None`` for a rigid road only.
    profile : Profile
        Road heights [m] against road coordinate [m]; must cover every wheel's path,
        ``[0, distance + vehicle.axle_spacing]``. Used as given (no tyre-patch smoothing is
        applied here: see :func:`vbi.profiles.moving_average`).
    speed : float [m/s]
        > 0: the speed at t = 0 (constant unless ``acceleration`` or ``speed_profile``).
    approach_length : float [m]
        Road before the bridge, >= 0 (paper: 100 m).
    fs : float [Hz]
        Sampling frequency of the outputs (paper: 1000 Hz).
    substeps : int, optional
        Integration steps per sample (>= 1). Default: the smallest number that keeps the
        integration step at or below :data:`MAX_STEP` (1 ms): 1 at the paper's 1000 Hz, 10 at
        the laboratory's 100 Hz (a 10 ms step made Exudyn and Wilson-θ differ by 15 % of the
        peak on a lab crossing; 0.14 % at 1 ms).
    distance : float [m], optional
        Travel of the rear axle; default ``approach_length + span`` (or ``approach_length``
        without a bridge, which must then be > 0).
    sensors : tuple of str, optional
        Accelerometers to simulate (``"body1"``, ``"axle2"``, ...); default one body
        accelerometer above each axle (paper Eq. 5).
    acceleration : float [m/s²]
        Constant acceleration from ``speed`` (negative: braking); 0 keeps the speed constant.
    speed_profile : sequence of (travel [m], speed [m/s]), optional
        Piecewise uniformly accelerated motion through these points of the rear axle's travel
        (the first at travel 0 with speed ``speed``), constant speed after the last; excludes
        ``acceleration``. A braking load transfer acts through the vehicle's centre-of-gravity
        heights (:meth:`vbi.vehicle.Vehicle.longitudinal_inertia_load`).
    free_vibration : float [s]
        Time the record goes on after the rear axle has travelled ``distance`` (>= 0; the
        vehicle keeps going on the road, so the profile must cover that travel too).
    """

    vehicle: Vehicle
    bridge: Bridge | None
    profile: Profile
    speed: float = 22.0
    approach_length: float = 100.0
    fs: float = 1000.0
    substeps: int | None = None
    distance: float | None = None
    sensors: tuple[str, ...] | None = None
    acceleration: float = 0.0
    speed_profile: tuple[tuple[float, float], ...] | None = None
    #: The speed law built from speed, acceleration and speed_profile (derived, not a field
    #: a caller sets).
    _speed_law: SpeedProfile | None = field(default=None, init=False, repr=False, compare=False)
    free_vibration: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.vehicle, Vehicle):
            raise ParameterTypeError(
                f"vehicle must be a vbi Vehicle, got {type(self.vehicle).__name__}"
            )
        if self.bridge is not None and not isinstance(self.bridge, Bridge):
            raise ParameterTypeError(
                f"bridge must be a vbi Bridge or None, got {type(self.bridge).__name__}"
            )
        if not isinstance(self.profile, Profile):
            raise ParameterTypeError(
                "profile must be a vbi Profile (vbi.Profile(x, z)), "
                f"got {type(self.profile).__name__}"
            )
        object.__setattr__(self, "speed", _checks.positive("speed", self.speed))
        object.__setattr__(self, "acceleration", _checks.real("acceleration", self.acceleration))
        object.__setattr__(self, "_speed_law", self._build_motion())
        object.__setattr__(
            self, "approach_length", _checks.non_negative("approach_length", self.approach_length)
        )
        object.__setattr__(self, "fs", _checks.positive("fs", self.fs))
        substeps = default_substeps(self.fs) if self.substeps is None else self.substeps
        object.__setattr__(self, "substeps", _checks.positive_int("substeps", substeps))
        if self.distance is None:
            default = self.approach_length + (self.bridge.span if self.bridge else 0.0)
            if default <= 0.0:
                raise ParameterError(
                    "distance must be given when there is no bridge and approach_length is 0"
                )
            object.__setattr__(self, "distance", default)
        else:
            object.__setattr__(self, "distance", _checks.positive("distance", self.distance))
        self.motion.time_at(self.distance)  # raises if braking stops the vehicle before the end
        sensors = self.vehicle.check_sensors(
            self.vehicle.default_sensors if self.sensors is None else self.sensors
        )
        object.__setattr__(self, "sensors", sensors)
        object.__setattr__(
            self, "free_vibration", _checks.non_negative("free_vibration", self.free_vibration)
        )
        if self.n_samples < 4:
            raise ParameterError(
                f"the crossing gives only {self.n_samples} samples (distance={self.distance} m, "
                f"speed={self.speed} m/s, fs={self.fs} Hz); at least 4 are needed"
            )
        travel = float(self.motion.position(self.duration))
        path_end = travel + self.vehicle.axle_spacing
        if not self.profile.covers(0.0, path_end):
            raise ParameterError(
                f"profile covers [{self.profile.start:g}, {self.profile.end:g}] m but the wheels "
                f"travel over [0, {path_end:g}] m (rear axle from 0 to {travel:g} m: "
                f"distance={self.distance:g} m, then free_vibration={self.free_vibration:g} s; "
                f"front axle {self.vehicle.axle_spacing:g} m ahead); supply "
                "a longer profile"
            )

    def _build_motion(self) -> SpeedProfile:
        if self.speed_profile is None:
            return SpeedProfile((0.0,), (self.speed,), self.acceleration)
        if self.acceleration != 0.0:
            raise ParameterError(
                f"acceleration={self.acceleration!r} conflicts with speed_profile (which sets the "
                "accelerations between its points); give one of them")
        try:
            travel, speeds = zip(*self.speed_profile, strict=True)
        except (TypeError, ValueError) as exc:
            raise ParameterError(
                f"speed_profile must be a sequence of (travel [m], speed [m/s]) pairs, got "
                f"{self.speed_profile!r}") from exc
        if speeds[0] != self.speed:
            raise ParameterError(
                f"speed={self.speed!r} m/s conflicts with speed_profile's first speed "
                f"{speeds[0]!r} m/s at travel 0; make them equal")
        object.__setattr__(self, "speed_profile", tuple(zip(travel, speeds, strict=True)))
        return SpeedProfile(travel, speeds)

    @property
    def motion(self) -> SpeedProfile:
        """Travel, speed and acceleration of the vehicle against time (:mod:`vbi.motion`)."""
        return self._speed_law

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_names(
        cls,
        vehicle: str | Path | Vehicle = "halfcar",
        bridge: str | Path | Bridge | None = "span25",
        *,
        road_class: str = "A",
        seed: int | None = 0,
        speed: float = 22.0,
        approach_length: float = 100.0,
        fs: float = 1000.0,
        substeps: int | None = None,
        distance: float | None = None,
        sensors: tuple[str, ...] | None = None,
        tyre_patch: float | None = 0.24,
        profile_spacing: float = 0.01,
        acceleration: float = 0.0,
        speed_profile: tuple[tuple[float, float], ...] | None = None,
        free_vibration: float = 0.0,
    ) -> Scenario:
        """Build a scenario from shipped names (or files) and a generated ISO 8608 profile.

        The profile is an ISO 8608 class ``road_class`` realisation (``seed``) long enough for
        every wheel, smoothed by the ``tyre_patch`` moving average [m] (paper: 0.24 m; ``None``
        switches it off).
        """
        from vbi.parameters import load_bridge, load_vehicle

        vehicle = vehicle if isinstance(vehicle, Vehicle) else load_vehicle(vehicle)
        if bridge is not None and not isinstance(bridge, Bridge):
            bridge = load_bridge(bridge)
        travel = distance
        if travel is None:
            travel = approach_length + (bridge.span if bridge is not None else 0.0)
        travel = _checks.positive("distance", travel)
        free_vibration = _checks.non_negative("free_vibration", free_vibration)
        if free_vibration > 0.0:  # the road the vehicle drives on during the free vibration
            law = (SpeedProfile((0.0,), (speed,), acceleration) if speed_profile is None
                   else SpeedProfile(*zip(*speed_profile, strict=True)))
            travel = float(law.position(law.time_at(travel) + free_vibration))
        length = travel + vehicle.axle_spacing + _PROFILE_MARGIN
        profile = iso8608_profile(
            road_class, length, seed=seed, spacing=profile_spacing, tyre_patch=tyre_patch
        )
        return cls(vehicle, bridge, profile, speed=speed, approach_length=approach_length, fs=fs,
                   substeps=substeps, distance=distance, sensors=sensors,
                   acceleration=acceleration, speed_profile=speed_profile,
                   free_vibration=free_vibration)

    # ------------------------------------------------------------------ derived timing
    @property
    def duration(self) -> float:
        """Length of the record: the rear axle's travel over ``distance``, then the free
        vibration [s]."""
        return self.motion.time_at(self.distance) + self.free_vibration

    @property
    def n_samples(self) -> int:
        """Number of output samples, ``t_k = k / fs <= duration``."""
        return int(np.floor(self.duration * self.fs + 1e-9)) + 1

    @property
    def time(self) -> np.ndarray:
        """Output times, shape (n_samples,) [s]."""
        return np.arange(self.n_samples) / self.fs

    @property
    def step(self) -> float:
        """Integration step [s]."""
        return 1.0 / (self.fs * self.substeps)

    @property
    def bridge_start(self) -> float:
        """Road coordinate of the bridge's left support [m]."""
        return self.approach_length

    def axle_positions(self, time: np.ndarray) -> np.ndarray:
        """Road coordinate of each axle at ``time``, shape (n_times, n_axles) [m]."""
        offsets = self.vehicle.axle_offsets
        start = offsets - offsets[-1]  # rear axle at x = 0 at t = 0
        return self.motion.position(np.asarray(time, dtype=float))[:, None] + start[None, :]

    def speeds(self, time: np.ndarray) -> np.ndarray:
        """Vehicle speed at ``time``, shape (n_times,) [m/s]."""
        return self.motion.speed(np.asarray(time, dtype=float))

    def accelerations(self, time: np.ndarray) -> np.ndarray:
        """Vehicle acceleration at ``time``, shape (n_times,) [m/s²]."""
        return self.motion.acceleration(np.asarray(time, dtype=float))
