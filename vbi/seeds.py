"""Random seeds derived from a case's own parameters (never from global state)."""

from __future__ import annotations

import hashlib
import json

__all__ = ["derived_seed"]


def derived_seed(*parts: object) -> int:
    """A 63-bit seed from the SHA-256 of the JSON text of ``parts``.

    The same parts give the same seed in any process, on any executor and in any order;
    different parts give independent streams for ``np.random.default_rng``.

    Parameters
    ----------
    *parts : str, int, float, bool or None
        What the stream is for (e.g. ``"noise"``) and the case parameters it depends on.
    """
    text = json.dumps(list(parts), sort_keys=True, separators=(",", ":"), allow_nan=False)
    digest = hashlib.sha256(text.encode("utf-8")).digest()
    return int.from_bytes(digest[:8], "big") >> 1
