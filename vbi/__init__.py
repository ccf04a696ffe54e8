"""vbi: vehicle–bridge interaction and drive-by monitoring.

Forward simulation of a vehicle crossing a bridge over a rough road (Wilson-θ reference solver
and an Exudyn multibody solver), and identification of the dynamic axle forces and the road
profile from accelerometers on the vehicle (moving force identification by dynamic programming).

Units are SI throughout; conventions are in ``docs/architecture.md``.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

# public name -> module that defines it; imported on first use so that ``import vbi`` is cheap
_EXPORTS = {
    "Axle": "vbi.vehicle",
    "Vehicle": "vbi.vehicle",
    "Bridge": "vbi.bridge",
    "Support": "vbi.bridge",
    "Section": "vbi.bridge",
    "Damage": "vbi.bridge",
    "compute_load_effects": "vbi.load_effects",
    "LoadEffects": "vbi.load_effects",
    "Envelope": "vbi.load_effects",
    "internal_forces": "vbi.load_effects",
    "static_dofs": "vbi.load_effects",
    "Profile": "vbi.profiles",
    "iso8608_profile": "vbi.profiles",
    "moving_average": "vbi.profiles",
    "load_vehicle": "vbi.parameters",
    "load_bridge": "vbi.parameters",
    "available_vehicles": "vbi.parameters",
    "available_bridges": "vbi.parameters",
    "Scenario": "vbi.scenario",
    "Response": "vbi.response",
    "Measurement": "vbi.response",
    "simulate": "vbi.solvers",
    "SOLVERS": "vbi.solvers",
    "identify": "vbi.identification",
    "iri": "vbi.metrics",
    "iri_segments": "vbi.metrics",
    "psd": "vbi.metrics",
    "iso_class": "vbi.metrics",
    "force_rmse_percent": "vbi.metrics",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'vbi' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
