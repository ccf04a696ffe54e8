"""One crossing: a vehicle, a bridge (or none), a road profile, a speed and a sampling rate.

Timing (docs/architecture.md): at t = 0 the rear axle is at road coordinate x = 0 and every
axle is on the road; the vehicle moves at constant ``speed`` in +x; the record ends when the
rear axle has travelled ``distance`` (by default to the end of the bridge,
``approach_length + span``, or to ``approach_length`` without a bridge), plus
``free_vibration`` seconds during which the vehicle drives on along the road beyond and the
bridge vibrates freely. Samples are at ``t_k = k / fs``, ``k = 0 … n_samples − 1``; the
integration step is ``1 / (fs · substeps)``, at most 1 ms by default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vbi import _checks
from vbi.bridge import Bridge
from vbi.errors import ParameterError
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
        > 0, constant.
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
    free_vibration: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.vehicle, Vehicle):
            raise TypeError(f"vehicle must be a vbi Vehicle, got {type(self.vehicle).__name__}")
        if self.bridge is not None and not isinstance(self.bridge, Bridge):
            raise TypeError(
                f"bridge must be a vbi Bridge or None, got {type(self.bridge).__name__}"
            )
        if not isinstance(self.profile, Profile):
            raise TypeError(
                "profile must be a vbi Profile (vbi.Profile(x, z)), "
                f"got {type(self.profile).__name__}"
            )
        object.__setattr__(self, "speed", _checks.positive("speed", self.speed))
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
        travel = self.distance + self.speed * self.free_vibration
        path_end = travel + self.vehicle.axle_spacing
        if not self.profile.covers(0.0, path_end):
            raise ParameterError(
                f"profile covers [{self.profile.start:g}, {self.profile.end:g}] m but the wheels "
                f"travel over [0, {path_end:g}] m (rear axle from 0 to {travel:g} m: "
                f"distance={self.distance:g} m and free_vibration={self.free_vibration:g} s at "
                f"{self.speed:g} m/s; front axle {self.vehicle.axle_spacing:g} m ahead); supply "
                "a longer profile"
            )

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
        travel = _checks.positive("distance", travel) + _checks.positive(
            "speed", speed) * _checks.non_negative("free_vibration", free_vibration)
        length = travel + vehicle.axle_spacing + _PROFILE_MARGIN
        profile = iso8608_profile(
            road_class, length, seed=seed, spacing=profile_spacing, tyre_patch=tyre_patch
        )
        return cls(vehicle, bridge, profile, speed=speed, approach_length=approach_length, fs=fs,
                   substeps=substeps, distance=distance, sensors=sensors,
                   free_vibration=free_vibration)

    # ------------------------------------------------------------------ derived timing
    @property
    def duration(self) -> float:
        """Length of the record: the rear axle's travel over ``distance``, then the free
        vibration [s]."""
        return self.distance / self.speed + self.free_vibration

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
        return self.speed * np.asarray(time, dtype=float)[:, None] + start[None, :]
