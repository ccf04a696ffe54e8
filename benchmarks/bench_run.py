"""``vbi run`` end to end against its floor, with and without figures (issue 18, target 1).

The floor of ``vbi run`` is its own computation (the ``simulate`` and ``identify`` stages,
timed inside the same run and read from its ``summary.json``) plus the imports it cannot avoid:
the wall time of ``python -c "import numpy, scipy.linalg, matplotlib.pyplot"`` with the Agg
backend, timed here in the same benchmark. ``vbi run --no-plots`` is set against its
computation plus ``python -c "import numpy, scipy.linalg"``. Targets: ratio <= 1.5 with
figures, <= 1.3 without. The import probes and the CPU floor run with the BLAS threads that
``vbi run`` gives itself (:func:`vbi.cli.one_blas_thread`: one, unless the environment sets
them), so that the floor is not slowed by threads the command does not use.

Each command runs ``--repeats`` times in a fresh process, alternating with the import probes;
the medians are printed, wall and CPU time (user + system of the child process, from
``resource.getrusage``) side by side, with the load average before and after: on a shared,
loaded machine the wall times grow with the load and the CPU times much less. The stage times
in ``summary.json`` are wall times, so the CPU floor takes the CPU time
(``time.process_time``) of the same simulate + identify run in a child process instead.

The children run without ``PYTHONDONTWRITEBYTECODE`` (this benchmark removes it from their
environment and says so): with it set, every module of an editable install is compiled from
source in every run (about 0.25 s for vbi's modules here), while the floor's numpy, SciPy and
matplotlib load the byte code their installation wrote; an installed vbi has its byte code
too. The warm-up run writes it.

    python benchmarks/bench_run.py [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

FLOOR_IMPORTS = {
    "figures": "import numpy, scipy.linalg, matplotlib.pyplot",
    "no-plots": "import numpy, scipy.linalg",
}


def _timed(command: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall and CPU time [s] of one child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(command, check=True, env=env, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


#: Median CPU time [s] of simulate + measure + identify of ``vbi run``'s crossing, printed by a
#: child process that sets its BLAS threads as ``vbi run`` does (before numpy is loaded) and
#: takes the identification path it takes
#: (:func:`vbi.identification._kernels.numpy_unless_it_pays`).
_COMPUTE = """
import sys, time
from vbi.cli import one_blas_thread
one_blas_thread()
import numpy as np
from vbi.cli.common import identification_work
from vbi.cli.run import RUN_DEFAULTS, RunSettings, crossing
from vbi.identification._kernels import numpy_unless_it_pays
settings = RunSettings(**RUN_DEFAULTS)
chain = crossing(settings)
work = identification_work(chain.scenario.n_samples, settings.lam, settings.method)
with numpy_unless_it_pays(work):  # the path vbi run takes (numpy below the break-even)
    chain.identify(chain.measure(chain.simulate()))  # warm-up: lazy imports
    times = []
    for _ in range(int(sys.argv[1])):
        start = time.process_time()
        chain.identify(chain.measure(chain.simulate()))
        times.append(time.process_time() - start)
print(float(np.median(times)))
"""


def _compute_cpu(repeats: int, env: dict[str, str]) -> float:
    """Median CPU time [s] of simulate + measure + identify of ``vbi run``'s crossing."""
    result = subprocess.run([sys.executable, "-c", _COMPUTE, str(repeats)], check=True, env=env,
                            capture_output=True, text=True)
    return float(result.stdout)


def _byte_code_environment() -> dict[str, str]:
    """The environment with the Agg backend and without ``PYTHONDONTWRITEBYTECODE``."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def _cli_environment() -> dict[str, str]:
    """The environment with the BLAS thread variables ``vbi run`` sets for itself."""
    from vbi.cli import BLAS_THREAD_VARIABLES

    env = _byte_code_environment()
    if not any(name in env for name in BLAS_THREAD_VARIABLES):
        env.update(dict.fromkeys(BLAS_THREAD_VARIABLES, "1"))
    return env


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs of each command")
    args = parser.parse_args(argv)
    env = _byte_code_environment()
    probe_env = _cli_environment()
    load_before = os.getloadavg()
    rows = {}
    with tempfile.TemporaryDirectory() as folder:
        for case, imports in FLOOR_IMPORTS.items():
            out = Path(folder) / case
            command = [sys.executable, "-m", "vbi.cli", "run", "--out", str(out), "--force",
                       "-q"] + (["--no-plots"] if case == "no-plots" else [])
            runs, probes, compute = [], [], []
            _timed(command, env)  # warm-up: byte code and font caches, file system
            for _ in range(args.repeats):
                runs.append(_timed(command, env))
                times = json.loads((out / "summary.json").read_text())["times"]
                compute.append(times["simulate"] + times["identify"])
                probes.append(_timed([sys.executable, "-c", imports], probe_env))
            rows[case] = (np.median(runs, axis=0), np.median(probes, axis=0),
                          float(np.median(compute)), imports)
    compute_cpu = _compute_cpu(args.repeats, probe_env)
    load_after = os.getloadavg()
    print(f"load average (1, 5, 15 min): before {load_before[0]:.2f} {load_before[1]:.2f} "
          f"{load_before[2]:.2f}, after {load_after[0]:.2f} {load_after[1]:.2f} "
          f"{load_after[2]:.2f}; {os.cpu_count()} cores; medians of {args.repeats} runs; "
          f"floor with OPENBLAS_NUM_THREADS={probe_env.get('OPENBLAS_NUM_THREADS', 'unset')}"
          + ("; PYTHONDONTWRITEBYTECODE removed from the children's environment"
             if "PYTHONDONTWRITEBYTECODE" in os.environ else ""))
    for case, ((wall, cpu), (probe_wall, probe_cpu), compute, imports) in rows.items():
        label = "vbi run" if case == "figures" else "vbi run --no-plots"
        target = 1.5 if case == "figures" else 1.3
        floor_wall = compute + probe_wall
        floor_cpu = compute_cpu + probe_cpu
        print(f"{label}: wall {wall:.2f} s, CPU {cpu:.2f} s")
        print(f"  floor: simulate + identify {compute:.2f} s wall (inside the run) / "
              f"{compute_cpu:.2f} s CPU (in this process) + '{imports}' {probe_wall:.2f} s "
              f"wall / {probe_cpu:.2f} s CPU")
        print(f"  ratio to floor: wall {wall / floor_wall:.2f}, CPU {cpu / floor_cpu:.2f} "
              f"(target <= {target})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
