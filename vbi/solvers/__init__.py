"""Forward solvers behind one interface, chosen by name or given as a callable.

The solver contract: a callable ``solve(scenario, **options) -> Response`` that simulates the
crossing described by a :class:`~vbi.scenario.Scenario` and returns a
:class:`~vbi.response.Response` on the scenario's output grid (``scenario.time``), with every
field as documented there (the shipped solvers build it with
:func:`vbi.coupling.build_response`); it raises ``TypeError`` for an unknown option and
:class:`~vbi.errors.SolverError` when the integration fails. The shipped solvers are registered
in :data:`SOLVERS` as ``"module:function"`` and imported only when asked for, so a solver whose
engine is missing (Exudyn) does not stop the others from working; a user's own solver is passed
to :func:`simulate` as the callable itself, as ``scipy.integrate.solve_ivp`` takes an
``OdeSolver`` class.

:data:`DEFAULT_SOLVER` is the one default of the whole package (``vbi.simulate``,
:class:`vbi.Crossing`, ``vbi run`` and every study that does not name a solver).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from vbi import _checks
from vbi.errors import ParameterTypeError, SolverError
from vbi.response import Response
from vbi.scenario import Scenario

#: Registered solvers: name -> "module:function".
SOLVERS: dict[str, str] = {
    "wilson": "vbi.solvers.wilson:simulate_wilson",
    "exudyn": "vbi.solvers.exudyn_solver:simulate_exudyn",
}

#: The forward solver used wherever none is named: the Wilson-θ reference of the paper
#: (§2.1.3), pure numpy; ``"exudyn"`` is its independent check.
DEFAULT_SOLVER = "wilson"

#: A forward solver: ``solve(scenario, **options) -> Response`` (module docstring).
Solver = Callable[..., Response]


def get_solver(solver: str | Solver) -> Solver:
    """The solver registered as ``solver``, or ``solver`` itself if it is a callable."""
    if callable(solver):
        return solver
    if not isinstance(solver, str):
        raise ParameterTypeError(
            f"solver must be one of {', '.join(map(repr, SOLVERS))} or a callable "
            f"solve(scenario, **options) -> Response, got {type(solver).__name__}"
        )
    _checks.choice("solver", solver, SOLVERS)
    module, function = SOLVERS[solver].split(":")
    return getattr(importlib.import_module(module), function)


def solver_name(solver: str | Solver) -> str:
    """A name for ``solver``: the registry name, or the callable's qualified name."""
    if isinstance(solver, str):
        return solver
    return getattr(solver, "__qualname__", None) or type(solver).__name__


def simulate(scenario: Scenario, solver: str | Solver = DEFAULT_SOLVER,
             **options: Any) -> Response:
    """Simulate one crossing.

    Parameters
    ----------
    scenario : Scenario
    solver : {"wilson", "exudyn"} or callable
        ``"wilson"`` (default, :data:`DEFAULT_SOLVER`): the reference Wilson-θ solver of the
        coupled FE system (paper §2.1.3); ``"exudyn"``: the Exudyn multibody model with
        implicit user-defined contact loads; or a callable with the solver contract of this
        module's docstring.
    **options
        Solver options (see each solver); unknown ones raise ``TypeError``.

    Returns
    -------
    Response

    Raises
    ------
    SolverError
        If a user's solver returns something other than a :class:`Response` on the
        scenario's output grid.
    """
    if not isinstance(scenario, Scenario):
        raise ParameterTypeError(
            f"scenario must be a vbi.Scenario, got {type(scenario).__name__}")
    response = get_solver(solver)(scenario, **options)
    if not isinstance(response, Response):
        raise SolverError(
            f"solver {solver_name(solver)!r} returned {type(response).__name__}, not a "
            "vbi Response (see the solver contract in vbi.solvers)"
        )
    if response.time.shape != (scenario.n_samples,):
        raise SolverError(
            f"solver {solver_name(solver)!r} returned {response.time.shape} times; the "
            f"scenario's output grid has {scenario.n_samples} samples"
        )
    return response
