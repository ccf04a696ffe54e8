"""Fixtures shared by the tests: reference objects built once per test session."""

from __future__ import annotations

import pytest

import vbi


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Start the tests marked ``long`` first (the order of the others is kept): on the two
    processes of the suite (``-n 2``), a long test collected last would run alone at the end."""
    items.sort(key=lambda item: item.get_closest_marker("long") is None)


@pytest.fixture(scope="session")
def default_result():
    """The default crossing (half-car, span25, class A, 22 m/s, 1000 Hz, SNR 20 dB, the
    default solver), run once: a :class:`vbi.CrossingResult`."""
    return vbi.Crossing.from_names().run()


@pytest.fixture(scope="session")
def short_record():
    """``(vehicle, measurement)``: the half-car on a rigid class-A road, 25 m at 22 m/s
    (1 137 samples), SNR 20 dB."""
    scenario = vbi.Scenario.from_names("halfcar", None, road_class="A", seed=3,
                                       approach_length=25.0)
    return scenario.vehicle, vbi.simulate(scenario, solver="wilson").measure(snr_db=20.0,
                                                                              seed=4)


@pytest.fixture(scope="session")
def default_crossing(default_result):
    """``(scenario, response)`` of :func:`default_result`."""
    return default_result.crossing.scenario, default_result.response


def assert_main_input_error(args: list[str], capsys, *fragments: str) -> None:
    """``vbi.cli.main(args)`` exits 2 with one line on stderr holding every fragment, no
    traceback (errors found before any work; argparse's own usage errors included)."""
    from vbi import cli

    try:
        status = cli.main(args)
    except SystemExit as exit_:
        status = exit_.code
    error = capsys.readouterr().err
    assert status == 2, error
    lines = error.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in error, error
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
