"""The identification methods and λ rules of :func:`vbi.identify`, each defined once, by name.

Like the forward solvers (:data:`vbi.solvers.SOLVERS`), every entry names its implementation as
``"module:function"``, imported only when it is used, so this module stays light enough for the
command line to read (``vbi run --help`` lists :data:`METHODS` and :data:`LAM_RULES` from here).
The dicts keep their order, the order in which reports list the rules. A user can register an
implementation of their own under a new name, following the contracts below.

Contracts (``system`` an :class:`~vbi.identification.statespace.AugmentedStateSpace`, ``data``
the record, shape (n_samples, n_sensors) [m/s²]; ``initial_state`` ``X̂_1``, shape (n_state,),
or None for unknown, and ``initial_force_known`` as for :func:`vbi.identification.dp.solve`;
``noise_variance`` σ² [(m/s²)²] when the caller knows it, else None, used by the entries that
need it and accepted by the others):

* a method ``estimate(system, data, lam, *, vehicle, initial_state, initial_force_known,
  noise_variance) -> Estimate`` solves Eq. (11) for one λ [(m/s²)² / N²];
* a λ rule ``choose(system, data, lam_grid, *, initial_state, initial_force_known,
  noise_variance) -> LamChoice`` picks λ on an increasing grid (n_lam,) [(m/s²)² / N²].
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from vbi import _checks

if TYPE_CHECKING:
    import numpy as np

    from vbi.identification.lcurve import LCurve

__all__ = [
    "LAM_RULES",
    "METHODS",
    "Entry",
    "Estimate",
    "LamChoice",
    "describe",
    "get_lam_rule",
    "get_method",
    "noise_variance_users",
]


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
    """

    target: str
    description: str
    uses_noise_variance: bool = False

    def load(self) -> Callable[..., Any]:
        """Import and return the implementation."""
        module, function = self.target.split(":")
        return getattr(importlib.import_module(module), function)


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
        The chosen λ, a point of the grid.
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
}


def get_method(name: str) -> Callable[..., Estimate]:
    """The method registered as ``name``; ``ParameterError`` listing the names otherwise."""
    return METHODS[_checks.choice("method", name, METHODS)].load()


def get_lam_rule(name: str) -> Callable[..., LamChoice]:
    """The λ rule registered as ``name``; ``ParameterError`` listing the names otherwise."""
    return LAM_RULES[_checks.choice("lam", name, LAM_RULES)].load()


def noise_variance_users() -> dict[str, tuple[str, ...]]:
    """Names of the methods (``"method"``) and λ rules (``"lam"``) that use a given σ²."""
    return {
        kind: tuple(name for name, entry in registry.items() if entry.uses_noise_variance)
        for kind, registry in (("method", METHODS), ("lam", LAM_RULES))
    }


def describe(registry: Mapping[str, Entry]) -> str:
    """``"name: description; ..."`` for help texts."""
    return "; ".join(f"{name}: {entry.description}" for name, entry in registry.items())
