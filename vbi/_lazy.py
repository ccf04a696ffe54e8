"""Names of a package imported on first use (PEP 562), so that importing the package is cheap."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_exports(
    package: str, exports: Mapping[str, str], namespace: dict[str, Any], eager: list[str]
) -> tuple[list[str], Callable[[str], Any], Callable[[], list[str]]]:
    """``__all__``, ``__getattr__`` and ``__dir__`` for a package with lazily imported names.

    Parameters
    ----------
    package : str
        The package's name, for the ``AttributeError`` message.
    exports : mapping of str to str
        Public name -> module that defines it, imported when the name is first used.
    namespace : dict
        The package's ``globals()``: a name once imported is stored there.
    eager : list of str
        Public names defined in the package itself.

    Returns
    -------
    __all__, __getattr__, __dir__
    """
    names = sorted([*exports, *eager])

    def getattr_(name: str) -> Any:
        if name in exports:
            value = getattr(importlib.import_module(exports[name]), name)
            namespace[name] = value
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def dir_() -> list[str]:
        return names

    return names, getattr_, dir_
