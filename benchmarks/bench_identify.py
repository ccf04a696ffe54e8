"""Wall time of one full identification (DP-MFI with the L-curve) of the default crossing.

Default scenario (issue 4): half-car, span25, ISO class A, 100 m approach, 22 m/s, 1000 Hz
(about 5 700 samples), Wilson-θ data with SNR 20 dB. One identification = the DP solution for
every λ of the default grid (41 values, batched), the L-curve corner, the final solution at the
chosen λ and the profile. The paper took 30 s in MATLAB; the target is <= 0.3 s.

It also prints the flop limit of the L-curve grid (issue 18, target 2): the arithmetic the
DP of Eq. (11) cannot avoid (:func:`dp_flops`), divided by the rate this machine reaches, in
this run, on a matrix product of the same small size in one thread's worth of work, and the
ratio of the measured CPU time of the grid to that limit (target <= 3); beside it the same
arithmetic at one core's rate on a large matrix product (:func:`peak_rate`), a bound no small
product reaches (the compiled kernels beat numpy's batched small product, so the first limit
is not a bound for them); and the CPU time of
the GCV and maximum-likelihood grids (the smoother's filter, and for GCV its smoother pass with
the exact tr H) over the same grid, as multiples of the DP grid's (target <= 2 for GCV), GCV with
and without its bands, and the default identification (the Matérn-3/2 prior with its force
bands; issue 16: <= 0.3 s).

Every figure is printed for both paths side by side: numpy (``VBI_NUMBA=0``) and, when numba
is installed, the compiled kernels (``VBI_NUMBA=1``; the first identifications of the process
include numba's import and loading its cache, or compiling on an empty cache).

    python benchmarks/bench_identify.py [--repeats N] [--n-lam N]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import platform
import time

import numpy as np

import vbi
from vbi.identification import _kernels, dp, lam_rules
from vbi.identification.orchestrator import default_lam_grid
from vbi.identification.statespace import observable_split, vehicle_state_space


def dp_flops(n_samples: int, n_z: int, n_sensors: int, n_forces: int, n_lam: int,
             riccati_steps: int) -> float:
    """Floating-point operations of the DP solution for a grid of λ (one multiply-add = 2).

    Per λ and time-varying Riccati step (``_gains``): ``R T`` and ``Tᵀ (RT − R P K)`` are two
    n_z³ products, plus ``K = H⁻¹ Pᵀ R T`` and ``R P K`` (n_f n_z² each): 4 n_z³ + 4 n_f n_z².
    Per λ and sample: the backward sweep ``(T − P K)ᵀ s`` and the forward sweep
    ``(T − P K) z`` (2 n_z² each), ``k = H⁻¹ Pᵀ s`` (2 n_f²), the residual ``d − Q z``
    (2 n_s n_z) and the two norms (2 n_s + 2 n_f).
    """
    riccati = (4 * n_z**3 + 4 * n_forces * n_z**2) * riccati_steps
    per_sample = 4 * n_z**2 + 2 * n_forces**2 + 2 * n_sensors * n_z + 2 * (n_sensors + n_forces)
    return float(n_lam) * (riccati + per_sample * n_samples)


def machine_rate(n_z: int, repeats: int = 5) -> float:
    """Floating-point operations per CPU second of a batched (n_z x n_z) matrix product of
    the DP's size, in this process (the rate the sweeps could reach if they were such
    products)."""
    rng = np.random.default_rng(0)
    a = rng.normal(size=(4096, n_z, n_z))
    b = rng.normal(size=(n_z, n_z))
    best = np.inf
    for _ in range(repeats):
        start = time.process_time()
        for _ in range(5):
            a @ b
        best = min(best, (time.process_time() - start) / 5)
    return 2.0 * a.shape[0] * n_z**3 / best


def peak_rate(size: int = 512, repeats: int = 5) -> float:
    """Floating-point operations per CPU second of a large (size x size) matrix product (BLAS
    dgemm): what a core reaches on the best-vectorised arithmetic there is, an upper bound of
    any small-matrix rate. Per CPU second, so it is one core's rate whatever the BLAS threads.
    """
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(size, size)), rng.normal(size=(size, size))
    best = np.inf
    for _ in range(repeats):
        start = time.process_time()
        a @ b
        best = min(best, time.process_time() - start)
    return 2.0 * size**3 / best


def _path_figures(path: str, measurement, scenario, grid, system, repeats: int) -> dict:
    """CPU and wall times of one path ("numpy" or "compiled"), set through ``VBI_NUMBA``."""
    os.environ[_kernels.ENVIRONMENT_VARIABLE] = "1" if path == "compiled" else "0"
    vehicle = scenario.vehicle
    start, start_cpu = time.perf_counter(), time.process_time()
    vbi.identify(measurement, vehicle, lam="lcurve", lam_grid=grid)  # first call: numba's
    vbi.identify(measurement, vehicle, lam="gcv", method="smoother", lam_grid=grid)  # import,
    vbi.identify(measurement, vehicle, lam_grid=grid)  # numba's cache load
    first = (time.perf_counter() - start, time.process_time() - start_cpu)
    figures: dict = {"first": first}
    for label, options in (("lcurve", {"lam": "lcurve"}), ("gcv", {"lam": "gcv"}),
                           ("bands", {"lam": "gcv", "method": "smoother"}), ("default", {})):
        wall, cpu = [], []
        for _ in range(repeats):
            start, start_cpu = time.perf_counter(), time.process_time()
            ident = vbi.identify(measurement, vehicle, lam_grid=grid, **options)
            wall.append(time.perf_counter() - start)
            cpu.append(time.process_time() - start_cpu)
        figures[label] = (min(wall), min(cpu), ident)
    options = {"initial_state": np.zeros(system.n_state), "initial_force_known": True}
    runs = {
        "DP": lambda: dp.solve(system, measurement.signals, grid, keep_states=False),
        "GCV": lambda: lam_rules.gcv(system, measurement.signals, grid, **options),
        "ML": lambda: lam_rules.log_marginal_likelihood(system, measurement.signals, grid,
                                                        **options),
    }
    for name, run in runs.items():
        run()  # warm-up
        times = []
        for _ in range(repeats):
            start = time.process_time()
            run()
            times.append(time.process_time() - start)
        figures[name] = min(times)
    return figures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7, help="timed repeats (best is shown)")
    parser.add_argument("--n-lam", type=int, default=None,
                        help="grid size (default: the default grid of identify, 41)")
    args = parser.parse_args(argv)
    load_before = os.getloadavg()[0]
    scenario = vbi.Scenario.from_names("halfcar", "span25", road_class="A", seed=0)
    response = vbi.simulate(scenario, solver="wilson")
    measurement = response.measure(snr_db=20.0, seed=1)
    grid = default_lam_grid(scenario.vehicle)
    if args.n_lam is not None:
        grid = np.geomspace(grid[0], grid[-1], args.n_lam)
    system = vehicle_state_space(scenario.vehicle, measurement.sensors, measurement.fs)
    paths = ["numpy"] + (["compiled"] if importlib.util.find_spec("numba") else [])
    figures = {path: _path_figures(path, measurement, scenario, grid, system, args.repeats)
               for path in paths}
    os.environ[_kernels.ENVIRONMENT_VARIABLE] = "0"
    solution = dp.solve(system, measurement.signals, grid, keep_states=False)
    split = observable_split(system)
    n_z = split.transition.shape[0]
    tail = measurement.n_samples - 1 - solution.steady_steps  # time-varying Riccati steps
    flops = dp_flops(measurement.n_samples, n_z, len(measurement.sensors), system.n_forces,
                     grid.size, tail)
    rate = machine_rate(n_z)
    limit = flops / rate
    peak = peak_rate()
    ident = figures["numpy"]["lcurve"][2]
    rmse = vbi.force_rmse_percent(ident.forces, response.tyre_force)
    print(f"machine: {platform.processor() or platform.machine()}, numpy {np.__version__}, "
          f"{os.cpu_count()} cores; best of {args.repeats}")
    print(f"default crossing: {measurement.n_samples} samples, {grid.size} λ "
          f"[{grid[0]:.3g}, {grid[-1]:.3g}]; L-curve λ {ident.lam:.3g}, force RMSE "
          f"{rmse[0]:.2f} / {rmse[1]:.2f} %")
    print(f"flop limit of the {grid.size}-λ DP grid: {flops:.3g} flops (n_z = {n_z}, "
          f"{tail} time-varying Riccati steps at most) at {rate / 1e9:.2f} GFLOP/s (batched "
          f"{n_z}x{n_z} products, measured now) = {1e3 * limit:.1f} ms; at one core's "
          f"dgemm rate, {peak / 1e9:.1f} GFLOP/s (512x512 product, measured now), "
          f"{1e3 * flops / peak:.1f} ms")
    header = "".join(f"{path:>22s}" for path in paths)
    print(f"{'':52s}{header}")

    def row(label: str, values: list[str]) -> None:
        print(f"{label:52s}" + "".join(f"{value:>22s}" for value in values))

    row("first identifications of the process [s wall/CPU]",
        [f"{f['first'][0]:.3f} / {f['first'][1]:.3f}" for f in figures.values()])
    row("DP grid CPU [s] (x flop limit, target <= 3)",
        [f"{f['DP']:.4f} ({f['DP'] / limit:.1f} x)" for f in figures.values()])
    row("DP grid CPU (x flops at the dgemm rate)",
        [f"{f['DP'] * peak / flops:.1f} x" for f in figures.values()])
    for name in ("GCV", "ML"):
        row(f"{name} grid CPU [s] (x DP grid, target <= 2)",
            [f"{f[name]:.4f} ({f[name] / f['DP']:.2f} x)" for f in figures.values()])
    for key, label in (("lcurve", "identify, L-curve (paper) [s wall/CPU]"),
                       ("gcv", "identify, GCV (dp) [s wall/CPU]"),
                       ("bands", "identify, GCV with bands (smoother) [s wall/CPU]"),
                       ("default", "identify, default (Matérn, force bands) [s wall/CPU]")):
        row(label, [f"{f[key][0]:.3f} / {f[key][1]:.3f}" for f in figures.values()])
    if "compiled" in figures:
        numpy_, compiled = figures["numpy"], figures["compiled"]
        row("speed-up of the compiled path (CPU)", [""] + [
            f"DP {numpy_['DP'] / compiled['DP']:.1f}x, GCV {numpy_['GCV'] / compiled['GCV']:.1f}x"])
    print(f"load average {load_before:.1f} before, {os.getloadavg()[0]:.1f} after, on "
          f"{os.cpu_count()} cores (wall times grow when other processes share them)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
