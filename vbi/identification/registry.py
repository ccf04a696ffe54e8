"""The identification methods and λ rules of :func:`vbi.identify`, each defined once, by name.

Like the forward solvers (:data:`vbi.solvers.SOLVERS`), every entry names its implementation as
``"module:function"``, imported only when it is used, so this module stays light enough for the
command line to read (``vbi run --help`` lists :data:`METHODS` and :data:`LAM_RULES` from here).
The dicts keep their order, the order in which reports list the rules: ``tuple(LAM_RULES)`` is
``("lcurve", "gcv", "ml")``. A user can register an implementation of their own under a new
name (an :class:`Entry`), following the contracts below.

Contracts. Every entry is given the :class:`Problem` (the record, the model, what is known of
the start):

* a method ``estimate(problem, lam) -> Estimate`` solves Eq. (11) for one λ
  [(m/s²)² / N²];
* a λ rule ``choose(problem, lam_grid) -> LamChoice`` picks λ on an increasing grid, shape
  (n_lam,) [(m/s²)² / N²] (at least :data:`vbi.identification.lcurve.MIN_GRID` values).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from vbi import _checks
from vbi.errors import ParameterError

if TYPE_CHECKING:
    import numpy as np

    from vbi.identification.lcurve import LCurve
    from vbi.identification.statespace import AugmentedStateSpace
    from vbi.vehicle import Vehicle

__all__ = [
    "LAM_RULES",
    "METHODS",
    "DEFAULT_DRAWS",
    "Entry",
    "Estimate",
    "LamChoice",
    "Problem",
    "describe",
    "draw_users",
    "get_lam_rule",
    "get_method",
    "method_of",
    "noise_variance_users",
]

#: Posterior draws of the contact displacement to ask for (:attr:`Problem.draws`,
#: ``vbi.identify(..., draws=...)``): enough for a 90 % interval of the IRI and a 95 %
#: profile band from their quantiles.
DEFAULT_DRAWS = 200


@dataclass(frozen=True)
class Entry:
    """One registered implementation.

    Attributes
    ----------
    target : str
        ``"module:function"``.
    description : str
        One line, shown in error messages and ``--help``.
    uses_noise_variance : bool
        Whether the implementation uses a given noise variance σ² (so that
        :func:`vbi.identify` accepts ``noise_std`` with it).
    draws : bool
        Whether the method draws from the posterior (:attr:`Problem.draws`, so that
        :func:`vbi.identify` accepts ``draws`` with it).
    method : str
        For a λ rule: the method :func:`vbi.identify` uses with it when none is named (the
        prior whose hyperparameters the rule chooses; ``"dp"`` for the random walk of
        Eq. 11).
    """

    target: str
    description: str
    uses_noise_variance: bool = False
    draws: bool = False
    method: str = "dp"

    def __post_init__(self) -> None:
        module, _, function = str(self.target).partition(":")
        if not (isinstance(self.target, str) and module and function):
            raise ParameterError(
                f"target must be 'module:function' (e.g. 'vbi.identification.dp:estimate'), "
                f"got {self.target!r}"
            )

    def load(self) -> Callable[..., Any]:
        """Import and return the implementation."""
        module, function = self.target.split(":")
        return getattr(importlib.import_module(module), function)


@dataclass(frozen=True)
class Problem:
    """What every method and λ rule is given: Eq. (11) for one record.

    Attributes
    ----------
    system : AugmentedStateSpace
        ``T, P, Q`` of Eq. (9) for the vehicle and its sensors.
    data : ndarray, shape (n_samples, n_sensors) [m/s²]
        The measured accelerations ``d_j``.
    vehicle : Vehicle
        The identified vehicle.
    initial_state : ndarray, shape (n_state,) or None
        ``X̂_1`` as for :func:`vbi.identification.dp.solve` (None: unknown).
    initial_force_known : bool
        ``g_1`` is known (taken from ``initial_state``).
    noise_variance : float or None [(m/s²)²]
        Measurement noise variance σ² when the caller knows it, for the entries that use it
        (``uses_noise_variance``); None: they estimate it.
    speed : float or None [m/s]
        Vehicle speed (at the first sample), for the priors that map the road from space to
        time (``"road"``).
    draws : int
        Posterior draws of the contact displacement that a method with draws (``draws``
        of its :class:`Entry`) keeps; 0 (default): none, and no profile std.
    axle_positions : ndarray, shape (n_samples, n_axles) [m], or None
        Road coordinate of each axle at each sample (:attr:`vbi.Measurement.axle_positions`),
        for the priors that tie the wheels to one road at a speed that varies
        (``"matern-shared"``: its delays follow them).
    """

    system: AugmentedStateSpace
    data: np.ndarray
    vehicle: Vehicle
    initial_state: np.ndarray | None
    initial_force_known: bool
    noise_variance: float | None = None
    speed: float | None = None
    draws: int = 0
    axle_positions: np.ndarray | None = None


@dataclass(frozen=True)
class Estimate:
    """What a method returns: the solution of Eq. (11) for one λ.

    Attributes
    ----------
    states : ndarray, shape (n_samples, n_state)
        ``X̂_j = {y, ẏ, g}``, with ``g`` the step values of Eq. (9).
    force_std : ndarray, shape (n_samples, n_axles) [N] or None
        Posterior standard deviation of the step forces (None: not available).
    contact_displacement_std : ndarray, shape (n_samples, n_axles) [m] or None
        Posterior standard deviation of the displacement under each wheel.
    info : dict
        Diagnostics for :attr:`Identification.info`.
    """

    states: np.ndarray
    force_std: np.ndarray | None = None
    contact_displacement_std: np.ndarray | None = None
    info: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class LamChoice:
    """What a λ rule returns.

    Attributes
    ----------
    lam : float [(m/s²)² / N²]
        The chosen λ: a point of the grid, or for the latent-force rules ``"latent-ml"`` and
        ``"matern-ml"`` possibly one between its points (their refinement).
    scores : ndarray, shape (n_lam,) or None
        The rule's score at each λ of the grid, if it has one.
    lcurve : LCurve or None
        The L-curve, for the rule that uses it.
    """

    lam: float
    scores: np.ndarray | None = None
    lcurve: LCurve | None = None


#: Identification methods: name -> implementation of the method contract.
METHODS: dict[str, Entry] = {
    "dp": Entry("vbi.identification.dp:estimate",
                "dynamic programming (paper §2.3)"),
    "smoother": Entry("vbi.identification.smoother:estimate",
                      "the equivalent Kalman/RTS smoother, which also gives ±2σ bands",
                      uses_noise_variance=True),
    "road": Entry("vbi.identification.road:estimate",
                  "smoother under the road-driven prior (ISO 8608 road under each wheel as a "
                  "state), with bands and the roughness G_d(n0)",
                  uses_noise_variance=True, draws=True),
    "latent": Entry("vbi.identification.latent:estimate",
                    "smoother under the latent-force prior (force rate an Ornstein-Uhlenbeck "
                    "process: a random walk rolled off above a corner frequency), with bands",
                    uses_noise_variance=True, draws=True),
    "matern": Entry("vbi.identification.latent:estimate_matern",
                    "smoother under the Matern-3/2 force prior (a stationary force, flat below "
                    "a corner frequency, f^-4 above), with bands",
                    uses_noise_variance=True, draws=True),
    "matern-tail": Entry("vbi.identification.latent:estimate_matern_tail",
                         "smoother under the Matern-3/2 force prior with a zero in its "
                         "shaping filter (flat, f^-4 above a corner, f^-2 above the zero), "
                         "with bands",
                         uses_noise_variance=True, draws=True),
    "matern-shared": Entry("vbi.identification.shared_road:estimate",
                           "smoother under the Matern-3/2 force prior with the wheels on one "
                           "road (each following wheel meets the leading wheel's road one "
                           "spacing later), with bands",
                           uses_noise_variance=True, draws=True),
}

#: λ rules, in report order: name -> implementation of the λ-rule contract.
LAM_RULES: dict[str, Entry] = {
    "lcurve": Entry("vbi.identification.lcurve:choose",
                    "the L-curve's corner (paper Eq. 12-13)"),
    "gcv": Entry("vbi.identification.lam_rules:choose_gcv",
                 "generalised cross-validation"),
    "ml": Entry("vbi.identification.lam_rules:choose_ml",
                "maximum marginal likelihood",
                uses_noise_variance=True),
    "road-ml": Entry("vbi.identification.road:choose",
                     "maximum marginal likelihood of the road roughness G_d(n0) (road prior)",
                     uses_noise_variance=True, method="road"),
    "latent-ml": Entry("vbi.identification.latent:choose",
                       "maximum marginal likelihood of λ and the corner frequency "
                       "(latent-force prior)",
                       uses_noise_variance=True, method="latent"),
    "matern-ml": Entry("vbi.identification.latent:choose_matern",
                       "maximum marginal likelihood of λ and the corner frequency "
                       "(Matern-3/2 force prior)",
                       uses_noise_variance=True, method="matern"),
    "matern-tail-ml": Entry("vbi.identification.latent:choose_matern_tail",
                            "maximum marginal likelihood of λ, the corner and the zero "
                            "frequency (Matern-3/2 force prior with an f^-2 tail)",
                            uses_noise_variance=True, method="matern-tail"),
    "matern-shared-ml": Entry("vbi.identification.shared_road:choose",
                              "maximum marginal likelihood of λ under the Matern-3/2 force "
                              "prior with the wheels on one road",
                              uses_noise_variance=True, method="matern-shared"),
}


def get_method(name: str) -> Callable[..., Estimate]:
    """The method registered as ``name``; ``ParameterError`` listing the names otherwise."""
    return METHODS[_checks.choice("method", name, METHODS)].load()


def get_lam_rule(name: str) -> Callable[..., LamChoice]:
    """The λ rule registered as ``name``; ``ParameterError`` listing the names otherwise."""
    return LAM_RULES[_checks.choice("lam", name, LAM_RULES)].load()


def method_of(rule: str) -> str:
    """The method that goes with λ rule ``rule`` when none is named (``method`` of its entry;
    ``"dp"`` for a given λ, ``rule = "given"``, and for a name that is not a rule, which the
    caller refuses)."""
    entry = LAM_RULES.get(rule)
    return "dp" if entry is None else entry.method


def noise_variance_users() -> dict[str, tuple[str, ...]]:
    """Names of the methods (``"method"``) and λ rules (``"lam"``) that use a given σ²."""
    return {
        kind: tuple(name for name, entry in registry.items() if entry.uses_noise_variance)
        for kind, registry in (("method", METHODS), ("lam", LAM_RULES))
    }


def draw_users() -> tuple[str, ...]:
    """Names of the methods that draw from the posterior (``draws`` of their entry)."""
    return tuple(name for name, entry in METHODS.items() if entry.draws)


def describe(registry: Mapping[str, Entry]) -> str:
    """``"name: description; ..."`` for help texts."""
    return "; ".join(f"{name}: {entry.description}" for name, entry in registry.items())
