"""On-disk cache of per-case study results.

A case is a frozen dataclass of plain parameters (str, int, float, bool, None, tuples of these);
its *key* is the SHA-256 of a canonical JSON text of its class name, its fields and a *version*
text. The study runner's version text is the vbi version plus :func:`source_fingerprint` of the
code and model files the cases run (the one way the cache is versioned), so any parameter
change gives a new key, and so does any change of the code that computes the numbers: a cached
result is never stale.

Output flags are not parameters: a field declared with ``metadata={"key": False}`` (e.g.
``keep_arrays``, which asks for the time series as well) stays out of the key. A case that asks
for arrays is served from an entry that has them; an entry without them is recomputed with the
arrays and replaces the one stored (so a study that needs the series, like the figures, and one
that needs only the numbers, like Table 4, share their crossings).

Layout under the cache folder: ``<key[:2]>/<key>.json`` holds the case, its numbers and the
names of its arrays; ``<key[:2]>/<key>.npz`` holds the arrays, if any. Both are written
atomically (:func:`vbi.io.atomic_output`: a temporary file, then os.replace), the arrays first,
so a ``.json`` file exists only for a complete entry: an interrupted study leaves either a
whole entry or none, and resumes from the cases it had finished.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vbi.errors import ParameterError, ParameterTypeError
from vbi.io import atomic_output

__all__ = ["CaseResult", "ResultCache", "case_key", "case_parameters", "source_fingerprint",
           "wants_arrays"]

logger = logging.getLogger(__name__)

#: Version of the on-disk entry format.
_FORMAT = 2


@dataclass(frozen=True)
class CaseResult:
    """What one case computed.

    Attributes
    ----------
    metrics : dict of str to float
        Scalar results (units in the names' documentation of each case function).
    arrays : dict of str to ndarray
        Optional time or distance series for figures (empty for most cases).
    """

    metrics: dict[str, float]
    arrays: dict[str, np.ndarray] = field(default_factory=dict)


def _plain(name: str, value: Any) -> Any:
    """``value`` as a JSON-stable plain value; tuples become lists."""
    if value is None or isinstance(value, (bool, str, int)):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ParameterError(f"case parameter {name} must be finite, got {value!r}")
        return value
    if isinstance(value, tuple):
        return [_plain(name, item) for item in value]
    raise ParameterTypeError(
        f"case parameter {name} must be None, bool, str, int, float or a tuple of these "
        f"(a stable cache key needs plain values), got {type(value).__name__}"
    )


def case_parameters(case: Any, *, keys_only: bool = False) -> dict[str, Any]:
    """The fields of a case dataclass as plain JSON values, by name.

    ``keys_only`` leaves out the output flags (fields with ``metadata={"key": False}``).
    """
    if not dataclasses.is_dataclass(case) or isinstance(case, type):
        raise ParameterTypeError(f"case must be a dataclass instance, got {type(case).__name__}")
    return {f.name: _plain(f.name, getattr(case, f.name)) for f in dataclasses.fields(case)
            if not (keys_only and f.metadata.get("key", True) is False)}


def wants_arrays(case: Any) -> bool:
    """True if ``case`` asks for its time series (a true ``keep_arrays`` field)."""
    return bool(getattr(case, "keep_arrays", False))


def case_key(case: Any, *, version: str) -> str:
    """SHA-256 hex key of a case's class, its key parameters and the ``version`` text."""
    text = json.dumps(
        {
            "case": type(case).__name__,
            "parameters": case_parameters(case, keys_only=True),
            "vbi": version,
            "format": _FORMAT,
        },
        sort_keys=True,
        separators=(",", ":"),
        allow_nan=False,
    )
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def source_fingerprint(root: str | os.PathLike, *, exclude: tuple[str, ...] = ()) -> str:
    """SHA-256 (first 16 hex digits) of every ``*.py`` and ``*.toml`` file under ``root``.

    Paths relative to ``root`` and contents both enter, in sorted order; files whose relative
    POSIX path starts with one of ``exclude`` are left out.
    """
    root = Path(root)
    digest = hashlib.sha256()
    files = sorted(p for pattern in ("*.py", "*.toml") for p in root.rglob(pattern))
    for path in files:
        relative = path.relative_to(root).as_posix()
        if relative.startswith(exclude) or "__pycache__" in relative:
            continue
        digest.update(relative.encode("utf-8") + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


class ResultCache:
    """Per-case results on disk, keyed by :func:`case_key`.

    Parameters
    ----------
    folder : path
        Cache folder (created on the first write).
    version : str
        Version text that enters every key (vbi's version and the source fingerprint).
    """

    def __init__(self, folder: str | os.PathLike, *, version: str) -> None:
        self.folder = Path(folder)
        self.version = str(version)

    def key(self, case: Any) -> str:
        """Key of ``case`` in this cache."""
        return case_key(case, version=self.version)

    def _paths(self, key: str) -> tuple[Path, Path]:
        sub = self.folder / key[:2]
        return sub / f"{key}.json", sub / f"{key}.npz"

    def __contains__(self, case: Any) -> bool:
        return self.get(case) is not None

    def get(self, case: Any) -> CaseResult | None:
        """The stored result of ``case``, or None if there is none, it is unreadable, or the
        case asks for arrays that the entry does not have."""
        meta_path, array_path = self._paths(self.key(case))
        try:
            meta = json.loads(meta_path.read_text(encoding="utf-8"))
            if wants_arrays(case) and not meta["arrays"]:
                return None
            arrays: dict[str, np.ndarray] = {}
            if meta["arrays"]:
                with np.load(array_path, allow_pickle=False) as stored:
                    arrays = {name: stored[name] for name in meta["arrays"]}
        except FileNotFoundError:
            return None
        except (OSError, ValueError, KeyError) as exc:
            logger.warning("cache entry %s unreadable (%s); recomputing", meta_path, exc)
            return None
        return CaseResult(metrics=dict(meta["metrics"]), arrays=arrays)

    def put(self, case: Any, result: CaseResult) -> None:
        """Store ``result`` for ``case`` (arrays first, then the JSON entry, each atomically)."""
        if not isinstance(result, CaseResult):
            raise ParameterTypeError(f"result must be a CaseResult, got {type(result).__name__}")
        key = self.key(case)
        meta_path, array_path = self._paths(key)
        metrics = {name: _metric(name, value) for name, value in result.metrics.items()}
        if result.arrays:
            arrays = {name: np.asarray(value) for name, value in result.arrays.items()}
            with atomic_output(array_path, force=True) as stream:
                np.savez_compressed(stream, **arrays)
        meta = {
            "case": type(case).__name__,
            "parameters": case_parameters(case),
            "vbi": self.version,
            "metrics": metrics,
            "arrays": sorted(result.arrays),
        }
        text = json.dumps(meta, sort_keys=True, indent=1, allow_nan=True)
        with atomic_output(meta_path, force=True) as stream:
            stream.write(text.encode("utf-8"))

    def __len__(self) -> int:
        return sum(1 for _ in self.folder.glob("*/*.json")) if self.folder.is_dir() else 0


def _metric(name: str, value: Any) -> float | str | None:
    """A metric as a JSON value: numbers as float (NaN allowed), strings kept."""
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, Mapping):
        raise ParameterTypeError(f"metric {name} must be a scalar, got a mapping")
    return float(value)
