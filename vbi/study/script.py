"""Command line of the scripts in ``studies/``: ``vbi study NAME`` with the script's arguments.

Each ``studies/NAME.py`` calls :func:`study_main`, so the scripts and ``vbi study`` share one
argument parser (:mod:`vbi.cli.study`): the same options, defaults and exit statuses.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

__all__ = ["study_main"]


def study_main(name: str, argv: Sequence[str] | None = None) -> int:
    """Run ``vbi study NAME [argv...]`` (default ``sys.argv[1:]``); return the exit status."""
    from vbi.cli import main

    return main(["study", name, *(sys.argv[1:] if argv is None else argv)])
