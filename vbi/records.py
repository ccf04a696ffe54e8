"""Plausibility checks and repairs of measured acceleration records (logger files as they come).

A real record carries the slips a user or a logger makes: a value in the wrong unit, a single
corrupted sample, gravity left in the accelerations, a sampling rate too low for the vehicle.
Each function here either repairs the record and says what it did, or refuses it with a
:class:`~vbi.errors.ParameterError` that says what was expected. ``vbi identify`` applies them
in this order: spikes (reported; removed on request), range, gravity, sampling rate.

Shapes as in docs/architecture.md: ``signals`` is (n_samples, n_sensors) [m/s²], y up.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vbi.errors import ParameterError

__all__ = [
    "ACCELERATION_LIMIT",
    "STANDARD_GRAVITY",
    "Spike",
    "check_acceleration_range",
    "check_sampling_rate",
    "find_spikes",
    "remove_gravity",
    "remove_spikes",
]

#: Standard gravity [m/s²] (CGPM 1901).
STANDARD_GRAVITY = 9.80665
#: Largest accepted acceleration [m/s²]: ±50 g. A vehicle body on a road sees a few g at
#: most and an axle a few tens; more is a unit slip (mm/s², a count) or a logger fault.
ACCELERATION_LIMIT = 50.0 * STANDARD_GRAVITY
#: A channel "still contains gravity" when its mean lies within this fraction of ±g: a
#: vertical accelerometer at rest reads +g, and the dynamic mean of a record is near zero.
GRAVITY_TOLERANCE = 0.2
#: A sample is a spike when its departure from the mean of its neighbours exceeds this many
#: robust standard deviations of that departure over the channel (Gaussian noise exceeds 20σ
#: with probability 3e-89).
SPIKE_THRESHOLD = 20.0
#: Fewest samples per period of the vehicle's highest natural frequency.
SAMPLES_PER_PERIOD = 4.0


@dataclass(frozen=True)
class Spike:
    """A single sample far off its neighbours.

    Attributes
    ----------
    sensor : str
    index : int
        Sample index (0 = first sample).
    time : float [s]
        ``index / fs``.
    value : float [m/s²]
        The sample's value.
    size : float [-]
        Its departure from the mean of its neighbours in robust standard deviations.
    """

    sensor: str
    index: int
    time: float
    value: float
    size: float

    def __str__(self) -> str:
        return (f"{self.sensor} sample {self.index + 1} (t = {self.time:.6g} s): "
                f"{self.value:.6g} m/s², {self.size:.3g} σ off its neighbours")


def _departure(signals: np.ndarray) -> np.ndarray:
    """``x_k − (x_{k−1} + x_{k+1}) / 2`` for the inner samples, shape (n − 2, n_sensors)."""
    return signals[1:-1] - (0.5 * signals[:-2] + 0.5 * signals[2:])


def find_spikes(signals: np.ndarray, sensors: Sequence[str], fs: float,
                threshold: float = SPIKE_THRESHOLD) -> list[Spike]:
    """Samples that are more than ``threshold`` robust standard deviations off the mean of
    their two neighbours, and twice as far off as either neighbour is (a lone sample, not a
    step or a burst). The robust standard deviation is 1.4826 × the median absolute
    departure (normal consistency constant). End samples are not tested.

    Parameters
    ----------
    signals : ndarray, shape (n_samples, n_sensors) [m/s²]
    sensors : sequence of str
    fs : float [Hz]
    threshold : float

    Returns
    -------
    list of Spike
        In time order.
    """
    signals = np.asarray(signals, dtype=float)
    if signals.shape[0] < 5:
        return []
    departure = _departure(signals)
    scale = 1.4826 * np.median(np.abs(departure), axis=0)
    spikes = []
    for k, name in enumerate(sensors):
        d = np.abs(departure[:, k])
        if scale[k] == 0.0:
            continue
        size = d / scale[k]
        neighbours = np.maximum(np.r_[0.0, d[:-1]], np.r_[d[1:], 0.0])
        for i in np.flatnonzero((size > threshold) & (d > 1.5 * neighbours)):
            index = int(i) + 1
            spikes.append(Spike(name, index, index / fs, float(signals[index, k]),
                                float(size[i])))
    return sorted(spikes, key=lambda spike: (spike.index, spike.sensor))


def remove_spikes(signals: np.ndarray, sensors: Sequence[str],
                  spikes: Sequence[Spike]) -> np.ndarray:
    """A copy of ``signals`` with each spike replaced by the mean of its two neighbours
    (linear interpolation across the one sample)."""
    cleaned = np.array(signals, dtype=float)
    for spike in spikes:
        k, i = list(sensors).index(spike.sensor), spike.index
        cleaned[i, k] = 0.5 * cleaned[i - 1, k] + 0.5 * cleaned[i + 1, k]
    return cleaned


def check_acceleration_range(signals: np.ndarray, sensors: Sequence[str], fs: float,
                             spikes: Sequence[Spike] = ()) -> None:
    """Refuse accelerations beyond ±:data:`ACCELERATION_LIMIT` (±50 g).

    Raises
    ------
    ParameterError
        Naming the sensor, the sample and its time, and saying whether it is a spike that
        ``--remove-spikes`` would remove.
    """
    with np.errstate(invalid="ignore"):
        beyond = np.abs(signals) > ACCELERATION_LIMIT
    if not beyond.any():
        return
    index, channel = (int(v) for v in np.argwhere(beyond)[0])
    count = int(beyond.sum())
    lone = any(s.index == index and s.sensor == sensors[channel] for s in spikes)
    hint = (" It is a single-sample spike: --remove-spikes replaces it by the mean of its "
            "neighbours." if lone else " Are the accelerations in m/s² (not mm/s², counts or "
            "g)?")
    raise ParameterError(
        f"{sensors[channel]} sample {index + 1} (t = {index / fs:.6g} s) is "
        f"{float(signals[index, channel]):.6g} m/s², beyond ±50 g (±{ACCELERATION_LIMIT:g} "
        f"m/s²; {count} sample(s) in all): no vehicle on a road accelerates that much.{hint}"
    )


def remove_gravity(signals: np.ndarray, sensors: Sequence[str]
                   ) -> tuple[np.ndarray, dict[str, float]]:
    """Remove the mean of each channel whose mean lies within 20 % of ±g.

    vbi's accelerations are dynamic (from static equilibrium, y up); a vertical accelerometer
    at rest reads +g, so a logger file may still hold it. The channel's mean is removed rather
    than exactly g: it holds gravity and the sensor's offset together, and the mean of the
    dynamic response over a crossing is close to zero.

    Returns
    -------
    signals : ndarray, shape (n_samples, n_sensors) [m/s²]
        A copy with gravity removed.
    removed : dict of str to float [m/s²]
        The mean removed per sensor (only the channels that held gravity).
    """
    signals = np.array(signals, dtype=float)
    mean = signals.mean(axis=0)
    removed = {}
    for k, name in enumerate(sensors):
        if abs(abs(mean[k]) - STANDARD_GRAVITY) <= GRAVITY_TOLERANCE * STANDARD_GRAVITY:
            signals[:, k] -= mean[k]
            removed[name] = float(mean[k])
    return signals, removed


def check_sampling_rate(fs: float, highest_frequency: float, what: str) -> None:
    """Refuse ``fs`` [Hz] below :data:`SAMPLES_PER_PERIOD` × ``highest_frequency`` [Hz].

    ``what`` names the vehicle in the message.
    """
    needed = SAMPLES_PER_PERIOD * highest_frequency
    if fs < needed:
        raise ParameterError(
            f"sampling frequency {fs:g} Hz is below {SAMPLES_PER_PERIOD:g} × the highest "
            f"natural frequency of {what} ({highest_frequency:.3g} Hz) = {needed:.3g} Hz: the "
            "record cannot resolve the vehicle's motion; sample faster (or check --fs and the "
            "time column's unit)"
        )
