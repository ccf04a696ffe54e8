"""Tests of the identification's threads (vbi.identification._parallel): the setting, the
ordered map, and identifications in threads equal to those in one thread, bit for bit."""

from __future__ import annotations

import importlib.util
import os
import threading
import time

import numpy as np
import pytest

import vbi
from vbi.errors import ParameterError
from vbi.identification import _parallel

needs_numba = pytest.mark.skipif(importlib.util.find_spec("numba") is None,
                                 reason="numba (the fast extra) is not installed")


@pytest.mark.parametrize("value", ["0", "-2", "two", "1.5"])
def test_a_bad_thread_count_is_refused_by_name(monkeypatch, value):
    monkeypatch.setenv("VBI_THREADS", value)
    with pytest.raises(ParameterError, match=rf"VBI_THREADS must be a positive integer.*{value!r}"):
        _parallel.threads()


def test_thread_count(monkeypatch):
    monkeypatch.setenv("VBI_THREADS", "3")
    assert _parallel.threads() == 3
    monkeypatch.delenv("VBI_THREADS")
    assert _parallel.threads() >= 1


def test_ordered_map_keeps_the_order_and_runs_in_threads(monkeypatch):
    """Pieces that end in the reverse of their order come back in their order, from threads
    other than the caller's; one thread, or ``threaded=False``, runs them in the caller's."""
    monkeypatch.setenv("VBI_THREADS", "2")
    caller = threading.get_ident()

    def piece(k):
        time.sleep(0.02 * (3 - k))
        return k, threading.get_ident()

    results = _parallel.ordered_map(piece, range(4))
    assert [k for k, _ in results] == [0, 1, 2, 3]
    assert all(ident != caller for _, ident in results)
    assert all(ident == caller
               for _, ident in _parallel.ordered_map(piece, range(3), threaded=False))
    monkeypatch.setenv("VBI_THREADS", "1")
    assert all(ident == caller for _, ident in _parallel.ordered_map(piece, range(3)))


def test_a_piece_maps_its_own_pieces_in_its_thread(monkeypatch):
    monkeypatch.setenv("VBI_THREADS", "2")

    def piece(k):
        outer = threading.get_ident()
        inner = _parallel.ordered_map(lambda _: threading.get_ident(), range(3))
        return outer, inner, len(_parallel.split(100))

    for outer, inner, n_slices in _parallel.ordered_map(piece, range(2)):
        assert inner == [outer] * 3
        assert n_slices == 1


def test_the_first_error_in_order_is_raised_after_every_piece_ended(monkeypatch):
    monkeypatch.setenv("VBI_THREADS", "2")
    ended = []

    def piece(k):
        time.sleep(0.01 * (4 - k))
        ended.append(k)
        if k in (1, 2):
            raise ValueError(f"piece {k}")
        return k

    with pytest.raises(ValueError, match="piece 1"):
        _parallel.ordered_map(piece, range(4))
    assert sorted(ended) == [0, 1, 2, 3]


@pytest.mark.parametrize(("n_items", "threads", "minimum", "lengths"), [
    (533, 2, 32, [266, 267]), (13, 2, 32, [13]), (64, 2, 32, [32, 32]), (7, 3, 1, [2, 3, 2]),
    (0, 2, 1, [0])])
def test_split_covers_the_items_in_contiguous_slices(monkeypatch, n_items, threads, minimum,
                                                     lengths):
    monkeypatch.setenv("VBI_THREADS", str(threads))
    slices = _parallel.split(n_items, minimum)
    assert [s.stop - s.start for s in slices] == lengths
    assert slices[0].start == 0 and slices[-1].stop == n_items
    assert all(a.stop == b.start for a, b in zip(slices, slices[1:], strict=False))


@needs_numba
@pytest.mark.parametrize("lam", ["matern-ml", "matern-tail-ml", "matern-shared-ml"])
def test_threads_give_the_numbers_of_one_thread(short_record, monkeypatch, lam):
    """Each piece computes what it computes alone (the pairs of the likelihood grid, the
    shared-road models and filters, its smoother's two recursions): λ, forces, force std,
    contact displacements, log-likelihood and the draws are equal bit for bit (compiled
    kernels, where the threads run)."""
    vehicle, measurement = short_record
    monkeypatch.setenv("VBI_NUMBA", "1")
    results = {}
    for count in ("1", "2"):
        monkeypatch.setenv("VBI_THREADS", count)
        results[count] = vbi.identify(measurement, vehicle, lam=lam, draws=20)
    one, two = results["1"], results["2"]
    assert two.lam == one.lam
    for name in ("forces", "force_std", "contact_displacement", "contact_displacement_std"):
        np.testing.assert_array_equal(getattr(two, name), getattr(one, name))
    assert two.info["log_likelihood"] == one.info["log_likelihood"]
    np.testing.assert_array_equal(two.info["contact_displacement_draws"],
                                  one.info["contact_displacement_draws"])


def test_identify_refuses_a_bad_thread_count_on_any_path(short_record, monkeypatch):
    """The setting is checked by :func:`vbi.identify` itself, also where the numpy path runs
    no threads."""
    vehicle, measurement = short_record
    monkeypatch.setenv("VBI_NUMBA", "0")
    monkeypatch.setenv("VBI_THREADS", "none")
    with pytest.raises(ParameterError, match="VBI_THREADS"):
        vbi.identify(measurement, vehicle, lam="gcv")


@pytest.mark.parametrize(("user", "expected"), [(None, "1"), ("3", "3")])
def test_study_workers_run_one_identification_thread(monkeypatch, user, expected):
    """Worker processes started by the study executors see ``VBI_THREADS=1`` (the workers
    fill the cores) unless the user set it; the parent's environment is restored after."""
    from vbi.study import executor

    if user is None:
        monkeypatch.delenv("VBI_THREADS", raising=False)
    else:
        monkeypatch.setenv("VBI_THREADS", user)
    with executor.one_thread_per_process():
        assert os.environ["VBI_THREADS"] == expected
    assert os.environ.get("VBI_THREADS") == user


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")
def test_a_forked_child_runs_its_own_threads(monkeypatch):
    """A child forked after the pool started (``multiprocessing``'s default start on Linux)
    maps in threads of its own; with the parent's pool it would wait forever."""
    import multiprocessing

    monkeypatch.setenv("VBI_THREADS", "2")

    def slow(k):
        time.sleep(0.05)
        return k

    # the parent's pool with both its threads started and idle (as after an identification)
    assert _parallel.ordered_map(slow, range(4)) == [0, 1, 2, 3]
    context = multiprocessing.get_context("fork")
    with context.Pool(1) as pool:
        result = pool.apply_async(_parallel.ordered_map, (abs, [-3, -4]))
        assert result.get(timeout=30) == [3, 4]
