"""Domain errors of vbi.

Each subclasses the built-in exception a caller would catch anyway, so ``except ValueError``
keeps working, while ``except vbi.errors.VbiError`` catches everything vbi raises on purpose.
"""

from __future__ import annotations


class VbiError(Exception):
    """Base class of every error that vbi raises deliberately."""


class ParameterError(VbiError, ValueError):
    """An argument or a parameter-file value is missing, malformed or non-physical."""


class ParameterTypeError(VbiError, TypeError):
    """An argument has the wrong type (a string where a number is expected, ...).

    A ``TypeError`` for callers, and a :class:`VbiError` so that the command line can tell a
    deliberate refusal of bad input from a bug (a ``TypeError`` raised inside a library).
    """


class ModelNotFoundError(VbiError, ValueError):
    """A parameter set was asked for by a name that vbi does not ship."""


class SolverError(VbiError, RuntimeError):
    """A forward or inverse solver failed (no convergence, non-finite state)."""


class MissingDependencyError(VbiError, ImportError):
    """An optional dependency (Exudyn, dask, ...) is needed but not installed."""
