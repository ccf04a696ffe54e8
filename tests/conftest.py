"""Fixtures shared by the tests: reference objects built once per test session."""

from __future__ import annotations

import pytest

import vbi


@pytest.fixture(scope="session")
def default_result():
    """The default crossing (half-car, span25, class A, 22 m/s, 1000 Hz, SNR 20 dB, the
    default solver), run once: a :class:`vbi.CrossingResult`."""
    return vbi.Crossing.from_names().run()


@pytest.fixture(scope="session")
def default_crossing(default_result):
    """``(scenario, response)`` of :func:`default_result`."""
    return default_result.crossing.scenario, default_result.response
