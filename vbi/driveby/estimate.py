"""The result type every drive-by estimator returns: frequencies with an uncertainty."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["FrequencyEstimate"]


@dataclass(frozen=True)
class FrequencyEstimate:
    """Bridge frequencies estimated by one method from one crossing.

    Attributes
    ----------
    method : str
        Estimator name (:data:`vbi.driveby.ESTIMATORS`).
    frequencies : ndarray, shape (n_modes,) [Hz]
        Estimates, ascending.
    std : ndarray, shape (n_modes,) [Hz]
        Standard uncertainty of each estimate (how it is obtained: :attr:`notes`).
    interval : ndarray, shape (n_modes, 2) [Hz]
        A 90 % interval per estimate: credible (joint) or the resolution cell widened by the
        driving-frequency shift (spectral, see :mod:`vbi.driveby.spectral`).
    resolution : float [Hz]
        What the data can resolve: ``1 / T`` for a spectrum of ``T`` seconds; the posterior
        standard deviation for the joint identification.
    marks : dict of str to ndarray [Hz]
        Frequencies marked and not taken for the bridge: ``"driving"`` (v/(2L)),
        ``"shifted"`` (f ± v/(2L)), ``"vehicle"`` (the vehicle's own frequencies).
    spectrum : tuple (frequency [Hz], power [signal unit² / Hz]) or None
        The spectrum the peaks were picked in (spectral estimators).
    notes : tuple of str
    details : dict
        Estimator-specific outputs (joint: the likelihood grid, damping, smoothed road).
    """

    method: str
    frequencies: np.ndarray
    std: np.ndarray
    interval: np.ndarray
    resolution: float
    marks: dict[str, np.ndarray] = field(default_factory=dict)
    spectrum: tuple[np.ndarray, np.ndarray] | None = None
    notes: tuple[str, ...] = ()
    details: dict = field(default_factory=dict)

    @property
    def f1(self) -> float:
        """First estimated frequency [Hz]."""
        return float(self.frequencies[0])

    def covers(self, frequency: float, mode: int = 0) -> bool:
        """Whether the 90 % interval of ``mode`` holds ``frequency`` [Hz]."""
        low, high = self.interval[mode]
        return bool(low <= frequency <= high)

    def error_percent(self, true_frequencies: np.ndarray) -> np.ndarray:
        """``100 (f̂ − f) / f`` per mode [%] against the true frequencies [Hz]."""
        true = np.asarray(true_frequencies, dtype=float)[: self.frequencies.size]
        return 100.0 * (self.frequencies - true) / true
