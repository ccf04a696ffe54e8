"""Result of :func:`vbi.identify`: forces, states and the displacement under each wheel."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vbi.errors import ParameterError, ParameterTypeError
from vbi.identification.lcurve import LCurve
from vbi.profiles import Profile


@dataclass(frozen=True)
class Identification:
    """Dynamic axle forces and road profile identified from vehicle accelerations.

    Shapes follow docs/architecture.md: time along axis 0, axles front to rear.

    Attributes
    ----------
    time : ndarray, shape (n_samples,) [s]
    axle_positions : ndarray, shape (n_samples, n_axles) [m]
        Road coordinate of each axle.
    sensors : tuple of str
        Channels used.
    fs : float [Hz]
    speed : float [m/s]
    method : str
        A method of :data:`vbi.identification.registry.METHODS`: ``"dp"`` (dynamic
        programming), ``"smoother"`` (Rauch–Tung–Striebel), or a prior's (``"road"``,
        ``"latent"``, ``"matern"``, ``"matern-tail"``, ``"matern-shared"``).
    forces : ndarray, shape (n_samples, n_axles) [N]
        Identified dynamic tyre forces, positive in extension (compare with
        ``Response.tyre_force``).
    states : ndarray, shape (n_samples, 2 n_dof)
        Identified vehicle state ``{y, ẏ}`` from static equilibrium [m, rad, m/s, rad/s]. Its
        rigid-body part is propagated from the initial state and is not drift corrected.
    contact_displacement : ndarray, shape (n_samples, n_axles) [m]
        ``w_v`` under each wheel (Eq. 3–4), drift corrected if that was asked for (compare with
        ``Response.contact_displacement``).
    lam : float [(m/s²)² / N²]
        The λ used (``B = λ I`` in Eq. 11).
    lam_rule : str
        A rule of :data:`vbi.identification.registry.LAM_RULES` (``"lcurve"``, ``"gcv"``,
        ``"ml"``, ``"road-ml"``, ``"latent-ml"``, ``"matern-ml"``, ``"matern-tail-ml"``,
        ``"matern-shared-ml"``) or ``"given"``.
    lcurve : LCurve or None
        The L-curve, when λ was chosen by it.
    scores : dict of str to ndarray
        Scores of the λ rules on their grid (``"gcv"``, ``"ml"``), possibly empty.
    force_std : ndarray, shape (n_samples, n_axles) [N] or None
        Posterior standard deviation of the forces (every method but ``"dp"``).
    contact_displacement_std : ndarray, shape (n_samples, n_axles) [m] or None
        Posterior standard deviation of ``w_v`` before drift correction: method
        ``"smoother"`` (undamped contact elements only), and the methods with posterior draws
        when draws are asked for (from the draws; damped contact elements too).
    info : dict
        Timings [s], grid size, initial state, drift correction, noise variance, ...
    """

    time: np.ndarray
    axle_positions: np.ndarray
    sensors: tuple[str, ...]
    fs: float
    speed: float
    method: str
    forces: np.ndarray
    states: np.ndarray
    contact_displacement: np.ndarray
    lam: float
    lam_rule: str
    lcurve: LCurve | None = None
    scores: dict[str, np.ndarray] = field(default_factory=dict)
    force_std: np.ndarray | None = None
    contact_displacement_std: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The identification's arrays under the names of :data:`vbi.crossing.ARRAY_NAMES`.

        ``time``, ``fs``, ``speed``, ``axle_positions``, ``sensors``, ``force``, ``states``,
        ``contact_displacement``, ``lam``; ``force_std`` and ``contact_displacement_std`` when
        the smoother gave them; ``lcurve_lam``, ``lcurve_residual_norm``,
        ``lcurve_solution_norm`` and ``lcurve_corner`` when λ came from the L-curve.
        """
        arrays = {
            "time": self.time, "fs": np.asarray(self.fs), "speed": np.asarray(self.speed),
            "axle_positions": self.axle_positions, "sensors": np.array(self.sensors),
            "force": self.forces, "states": self.states,
            "contact_displacement": self.contact_displacement, "lam": np.asarray(self.lam),
        }
        if self.force_std is not None:
            arrays["force_std"] = self.force_std
        if self.contact_displacement_std is not None:
            arrays["contact_displacement_std"] = self.contact_displacement_std
        if self.lcurve is not None:
            arrays["lcurve_lam"] = np.asarray(self.lcurve.lam)
            arrays["lcurve_residual_norm"] = np.asarray(self.lcurve.residual_norm)
            arrays["lcurve_solution_norm"] = np.asarray(self.lcurve.solution_norm)
            arrays["lcurve_corner"] = np.asarray(self.lcurve.corner)
        return arrays

    @property
    def n_axles(self) -> int:
        """Number of axles."""
        return self.forces.shape[1]

    def profile(self, axle: int) -> Profile:
        """Identified displacement under wheel ``axle`` (0 = front) against road coordinate.

        On the approach (off the bridge) this is the road profile (paper §2.4).

        Parameters
        ----------
        axle : int
            Axle index, 0 .. n_axles − 1.

        Returns
        -------
        Profile
            ``x = axle_positions[:, axle]``, ``z = contact_displacement[:, axle]``.
        """
        if isinstance(axle, bool) or not isinstance(axle, (int, np.integer)):
            raise ParameterTypeError(
                f"axle must be an integer, got {axle!r} ({type(axle).__name__})"
            )
        if not 0 <= axle < self.n_axles:
            raise ParameterError(f"axle must be in 0..{self.n_axles - 1}, got {axle}")
        return Profile(
            self.axle_positions[:, axle],
            self.contact_displacement[:, axle],
            name=f"identified, axle {axle + 1}",
        )
