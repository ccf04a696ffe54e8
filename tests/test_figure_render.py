"""Figures drawn on two processes (``vbi.cli.figures.render``) are the figures drawn on one.

Each check runs in a fresh interpreter: a fork is only safe from a single-threaded process, and
a pytest worker is not one (render itself refuses to fork there, see ``_single_threaded``).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="figures are drawn on two processes on Linux only")

_JOBS = """
import os, sys
from pathlib import Path
import numpy as np
from vbi.cli.figures import pyplot, render, save
plt = pyplot()
folder = Path(sys.argv[1])

def figure(k):
    def job():
        fig, ax = plt.subplots()
        x = np.linspace(0.0, 1.0, 500)
        ax.plot(x, np.sin((k + 1) * 7.0 * x), label=f"job {k}")
        ax.set_title(f"pid-independent figure {k}")
        ax.legend()
        save(plt, fig, folder / f"figure{k}.png", True)
        (folder / f"figure{k}.pid").write_text(str(os.getpid()))
    return job
"""


def _run(script: str, folder: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(script), str(folder)],
                          capture_output=True, text=True, timeout=120)


def test_two_processes_write_the_same_files_as_one(tmp_path):
    serial, parallel = tmp_path / "serial", tmp_path / "parallel"
    serial.mkdir()
    parallel.mkdir()
    for folder, flag in ((serial, "False"), (parallel, "True")):
        done = _run(_JOBS + f"render([figure(k) for k in range(5)], parallel={flag})\n"
                    "print(os.getpid())\n", folder)
        assert done.returncode == 0, done.stderr
        parent = done.stdout.split()[-1]
        pids = [(folder / f"figure{k}.pid").read_text() for k in range(5)]
        # serially every job runs here; on two processes jobs 1 and 3 run in one child
        here = [k for k in range(5) if pids[k] == parent]
        assert here == ([0, 1, 2, 3, 4] if flag == "False" else [0, 2, 4])
        assert len(set(pids)) == (1 if flag == "False" else 2)
    for k in range(5):  # Agg is deterministic: the same bytes, whichever process drew them
        assert (serial / f"figure{k}.png").read_bytes() == (parallel / f"figure{k}.png").read_bytes()


def test_a_failure_in_the_child_is_raised_in_the_parent(tmp_path):
    script = _JOBS + textwrap.dedent("""
        def broken():
            raise FileExistsError("figure1.png exists")
        try:
            render([figure(0), broken, figure(2)], parallel=True)
        except FileExistsError as error:
            print("raised:", error, os.getpid())
        """)
    done = _run(script, tmp_path)
    assert done.returncode == 0, done.stderr
    assert "raised: figure1.png exists" in done.stdout
    # the parent's own jobs still ran, and the child was waited for (no zombie left to report)
    assert (tmp_path / "figure0.png").exists() and (tmp_path / "figure2.png").exists()


def test_a_failure_in_the_parent_still_waits_for_the_child(tmp_path):
    script = _JOBS + textwrap.dedent("""
        def broken():
            raise ValueError("bad figure")
        try:
            render([broken, figure(1)], parallel=True)
        except ValueError as error:
            print("raised:", error)
        try:
            os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            print("no child left")
        """)
    done = _run(script, tmp_path)
    assert done.returncode == 0, done.stderr
    assert "raised: bad figure" in done.stdout and "no child left" in done.stdout
    assert (tmp_path / "figure1.png").exists()  # the child finished its job before the raise


def test_no_fork_from_a_multithreaded_process():
    # this pytest process runs other threads or not; a thread started here makes it so
    import threading

    from vbi.cli import figures

    stop = threading.Event()
    worker = threading.Thread(target=stop.wait)
    worker.start()
    try:
        assert not figures._single_threaded()
    finally:
        stop.set()
        worker.join()


def test_background_without_a_fork_runs_its_jobs_at_wait_or_drops_them():
    from vbi.cli.figures import Background

    ran = []
    deferred = Background([lambda: ran.append("a"), lambda: ran.append("b")], parallel=False)
    assert not deferred.forked and ran == []  # nothing runs before wait
    deferred.wait()
    assert ran == ["a", "b"]
    dropped = Background([lambda: ran.append("c")], parallel=False)
    dropped.abandon()  # a failure elsewhere: the jobs are not run
    dropped.wait()
    assert ran == ["a", "b"]


def test_background_child_runs_while_the_parent_works(tmp_path):
    # the child's figure is written while the parent is still busy (it sleeps here, as vbi run
    # identifies), and wait() reaps it
    script = _JOBS + textwrap.dedent("""
        import time
        from vbi.cli.figures import Background
        background = Background([figure(0)], parallel=True)
        deadline = time.monotonic() + 60.0
        while not (folder / "figure0.pid").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        print("written before wait:", (folder / "figure0.png").exists(), background.forked)
        background.wait()
        print("child pid differs:", (folder / "figure0.pid").read_text() != str(os.getpid()))
        """)
    done = _run(script, tmp_path)
    assert done.returncode == 0, done.stderr
    assert "written before wait: True True" in done.stdout
    assert "child pid differs: True" in done.stdout
