"""The compiled identification kernels (``vbi/identification/_kernels.py``) against the numpy path.

The reference is the numpy formulation of the same recursions (``VBI_NUMBA=0``), itself checked
against dense solves in test_dp.py and test_smoother.py. Both paths compute the same quantities
by the same equations; they differ by rounding only: the numpy path runs its small products in
BLAS and its stationary recursions mode by mode (``vbi._lti.stationary_recursion``), the
compiled one in loops stepping the recursion directly. Tolerance 1e-10 relative to the largest
entry of each quantity: rounding of about 1e-16 per operation, amplified by at most ~1e6 by the
initial-state solve and the cancellations in ``tr H`` (measured on these cases: 2e-13 to 8e-11).

Cases: the default half-car record (span25, class A, 22 m/s, SNR 20 dB, 5 682 samples; start at
rest, as ``vbi.identify`` reads it) and truck3 with body and axle sensors and an unknown start
(20 m approach, 2 046 samples; the smoother's case of truck3 in :func:`_smoother_case`).
For truck3 with an unknown start, the states themselves are not determined by the data: one
combination of the three axle forces and the body's displacements (the indeterminate load
sharing) is constant in time, so accelerations do not see it and nothing penalises it; the numpy
path itself moves it by up to 15 % of the states when the data change by 1e-15 relative. The
comparison there is of what the data determine: the residual norm (Eq. 12), the fitted signal
``Q X̂``, and the determinate part of the forces and of their increments
(``identifiability.determinate_part``).
"""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

import vbi
from vbi import _lti
from vbi.errors import MissingDependencyError, ParameterError, SolverError
from vbi.identification import _kernels, dp, lam_rules, smoother
from vbi.identification.identifiability import determinate_part, indeterminate_forces
from vbi.identification.orchestrator import default_lam_grid
from vbi.identification.statespace import observable_split, vehicle_state_space

#: Agreement of the two paths, relative to the largest entry (module docstring).
RTOL = 1e-10

needs_numba = pytest.mark.skipif(importlib.util.find_spec("numba") is None,
                                 reason="numba is not installed (the 'fast' extra)")


def _case(name: str):
    """(vehicle, system, data, grid, initial_state) of the two reference cases."""
    if name == "halfcar":
        scenario = vbi.Scenario.from_names("halfcar", "span25", road_class="A", seed=0)
        start = np.zeros  # at rest, as vbi.identify reads the default record
    else:
        scenario = vbi.Scenario.from_names(
            "truck3", "span25", road_class="A", seed=1, approach_length=20.0,
            sensors=("body1", "body2", "body3", "axle1", "axle2", "axle3"))
        start = None  # unknown
    measurement = vbi.simulate(scenario, solver="wilson").measure(snr_db=20.0, seed=1)
    system = vehicle_state_space(scenario.vehicle, measurement.sensors, measurement.fs)
    initial = None if start is None else start(system.n_state)
    # every other λ of the default grid: its whole range (the λ leave the recursions at very
    # different steps), half the cost
    grid = default_lam_grid(scenario.vehicle)[::2]
    return scenario.vehicle, system, measurement.signals, grid, initial


@pytest.fixture(scope="module", params=["halfcar", "truck3"])
def case(request):
    return request.param, *_case(request.param)


def _both(monkeypatch, function):
    """``function()`` on the numpy path, then on the compiled path."""
    results = []
    for setting in ("0", "1"):
        monkeypatch.setenv(_kernels.ENVIRONMENT_VARIABLE, setting)
        results.append(function())
    return results


def _close(actual, reference, rtol=RTOL):
    actual, reference = np.asarray(actual), np.asarray(reference)
    scale = np.max(np.abs(reference))
    assert np.max(np.abs(actual - reference)) <= rtol * scale, (
        np.max(np.abs(actual - reference)) / scale)


def _determined(name, vehicle, system, states):
    """What the data determine of states (n_lam | 1, n_samples, n_state): the fit Q X̂ and,
    for truck3, the determinate part of the forces and of their increments."""
    fit = states @ system.observation.T
    if name == "halfcar":
        return [fit, states]
    basis = indeterminate_forces(vehicle)
    forces = np.stack([determinate_part(-x[:, system.force_slice], basis) for x in states])
    return [fit, forces, np.diff(forces, axis=1)]


@needs_numba
def test_dp_grid_equals_numpy_path(case, monkeypatch):
    name, vehicle, system, data, grid, initial = case
    pure, compiled = _both(monkeypatch, lambda: dp.solve(system, data, grid, initial))
    assert compiled.steady_steps == pure.steady_steps
    _close(compiled.residual_norm, pure.residual_norm)
    if name == "halfcar":  # truck3: includes the increments of the indeterminate part
        _close(compiled.increment_norm, pure.increment_norm)
    # truck3's determinate forces (an unknown start, one indeterminate combination) differ
    # by up to 1.01e-10 of their largest value at one λ (grid point 16) on an AMD EPYC with
    # OpenBLAS 0.3.31 (session 10; within 1e-10 on the machines before, 8.7e-11 at every
    # other λ there): 2e-10 for them, 1e-10 for everything else
    tolerances = [RTOL, 2 * RTOL, RTOL] if name == "truck3" else [RTOL, RTOL]
    for actual, reference, rtol in zip(_determined(name, vehicle, system, compiled.states),
                                       _determined(name, vehicle, system, pure.states),
                                       tolerances, strict=True):
        _close(actual, reference, rtol)


@needs_numba
@pytest.mark.parametrize("steady_tol", [1e-10, None])
def test_dp_with_known_force_and_full_recursion(monkeypatch, steady_tol):
    # the start fully known (g_1 too) and the full time-varying recursion: short record
    scenario = vbi.Scenario.from_names("halfcar", None, road_class="C", seed=4, distance=10.0)
    data = vbi.simulate(scenario, solver="wilson").measure(snr_db=20.0, seed=5).signals
    system = vehicle_state_space(scenario.vehicle, ("body1", "body2"), 1000.0)
    grid = default_lam_grid(scenario.vehicle)
    pure, compiled = _both(monkeypatch, lambda: dp.solve(
        system, data, grid, np.zeros(system.n_state), initial_force_known=True,
        steady_tol=steady_tol))
    assert compiled.steady_steps == pure.steady_steps
    for field in ("residual_norm", "increment_norm", "states", "increments"):
        _close(getattr(compiled, field), getattr(pure, field))


@needs_numba
def test_dp_blocks_do_not_change_the_numbers(case, monkeypatch):
    # dp_sweeps runs its λ in blocks of DP_BLOCK with the λ innermost, each λ's recursion its
    # own whatever its block and its neighbours: the whole default grid (3 blocks), every
    # other λ of it (2 blocks, other neighbours) and single λ give the same norms and states
    # z_j bit for bit (reference: the same kernel, other blocks)
    name, vehicle, system, data, grid, initial = case
    monkeypatch.setenv(_kernels.ENVIRONMENT_VARIABLE, "1")
    split = observable_split(system)
    known = None if initial is None else (split.observable_basis.T @ initial)[:-system.n_forces]
    full_grid = default_lam_grid(vehicle)  # the case's grid is every other λ of it
    assert grid.size > _kernels.DP_BLOCK  # more than one block in both runs

    def sweeps(lam):  # residual_sq, increment_sq, z (n_samples, n_lam, n_z)
        return dp._compiled_sweeps(split.transition, split.observation, system.n_forces, lam,
                                   data, known, 1e-10, True)[:3]

    whole = sweeps(full_grid)
    for mine, theirs in zip(sweeps(grid), whole, strict=True):
        assert np.array_equal(mine, theirs[..., ::2] if theirs.ndim == 1 else theirs[:, ::2])
    for index in (0, 17, full_grid.size - 1):
        for mine, theirs in zip(sweeps(full_grid[index:index + 1]), whole, strict=True):
            assert np.array_equal(mine, theirs[index:index + 1] if theirs.ndim == 1
                                  else theirs[:, index:index + 1])


def _smoother_case(case):
    """The case for the smoother: truck3 with an unknown start has no smoother solution (see
    :func:`test_smoother_refuses_truck3_with_an_unknown_start` on both paths), so truck3 starts
    at rest with its forces unknown (three diffuse entries), on the first 1000 samples."""
    name, vehicle, system, data, grid, initial = case
    if name == "truck3":
        data, initial = data[:1000], np.zeros(system.n_state)
    return name, vehicle, system, data, grid, initial


@needs_numba
def test_smoother_refuses_truck3_with_an_unknown_start(monkeypatch):
    # the indeterminate load sharing makes S_δ singular: both paths say so, the same way
    vehicle, system, data, grid, _ = _case("truck3")
    for setting in ("0", "1"):
        monkeypatch.setenv(_kernels.ENVIRONMENT_VARIABLE, setting)
        with pytest.raises(SolverError, match="does not determine the unknown initial state"):
            smoother.grid_statistics(system, data[:1000], grid[:3], initial_state=None)


@needs_numba
def test_grid_statistics_and_rules_equal_numpy_path(case, monkeypatch):
    name, vehicle, system, data, grid, initial = _smoother_case(case)
    pure, compiled = _both(monkeypatch, lambda: smoother.grid_statistics(
        system, data, grid, initial_state=initial))
    for field in ("residual_sq", "quadratic", "log_det"):
        _close(getattr(compiled, field), getattr(pure, field))
    # tr H = Σ tr(QᵀQ P_j) − Σ tr(P_j QᵀQ P_j N_{j−1}): a difference of sums that grow like
    # 1/λ (truck3 at the smallest λ: 1e8 times tr H), so its rounding is relative to the first
    # sum (computed here from the numpy path's filter gains), not to tr H
    monkeypatch.setenv(_kernels.ENVIRONMENT_VARIABLE, "0")
    split = observable_split(system)
    gains = smoother._filter_gains(split, grid, data.shape[0], smoother.STEADY_TOL)
    stored = np.einsum("zy,jlyz->jl", split.observation.T @ split.observation, gains.predicted)
    signal = stored[:-1].sum(axis=0) + (data.shape[0] - gains.first) * stored[-1]
    trace_tol = RTOL * np.maximum(signal, np.max(np.abs(pure.trace_influence)))
    assert np.all(np.abs(compiled.trace_influence - pure.trace_influence) <= trace_tol)
    # the rules' scores: GCV's V = n ‖d − Q X̂‖² / (n − tr H)² (lam_rules.gcv), its tolerance
    # from those of its terms; ML from the filter pass alone (influence=False)
    gcv = [s.n_data * s.residual_sq / (s.n_data - s.trace_influence) ** 2
           for s in (pure, compiled)]
    gcv_tol = RTOL + 2.0 * trace_tol / (pure.n_data - pure.trace_influence)
    assert np.all(np.abs(gcv[1] - gcv[0]) <= gcv_tol * gcv[0])
    ml = _both(monkeypatch, lambda: lam_rules.log_marginal_likelihood(
        system, data, grid, initial_state=initial))
    _close(ml[1], ml[0])


@needs_numba
def test_grid_statistics_in_batches_and_without_stationary_gains(monkeypatch):
    # the compiled grid passes run a batch of λ from an offset in the λ-last gains, and the
    # gains kernel grows its rows when a λ needs more than its first guess (1024 steps, here
    # all 1500 with the full recursion): both against the numpy path, unknown start (n_δ = 4)
    scenario = vbi.Scenario.from_names("halfcar", None, road_class="C", seed=4, distance=33.0)
    data = vbi.simulate(scenario, solver="wilson").measure(snr_db=20.0, seed=5).signals[:1500]
    system = vehicle_state_space(scenario.vehicle, ("body1", "body2"), 1000.0)
    grid = default_lam_grid(scenario.vehicle)[10:31:4]
    for options in ({"chunk": 2}, {"steady_tol": None, "chunk": 4}):
        pure, compiled = _both(monkeypatch, lambda: smoother.grid_statistics(
            system, data, grid, initial_state=None, **options))  # noqa: B023
        for field in ("residual_sq", "trace_influence", "quadratic", "log_det"):
            _close(getattr(compiled, field), getattr(pure, field))


@needs_numba
def test_smoother_equals_numpy_path(case, monkeypatch):
    name, vehicle, system, data, grid, initial = _smoother_case(case)
    outputs = smoother.output_rows(system, vehicle)[0]
    pure, compiled = _both(monkeypatch, lambda: smoother.smooth(
        system, data, float(grid[10]), initial_state=initial, outputs=outputs))
    for actual, reference in zip(_determined(name, vehicle, system, compiled.states[None]),
                                 _determined(name, vehicle, system, pure.states[None]),
                                 strict=True):
        _close(actual, reference)
    for field in ("noise_variance", "log_likelihood", "effective_dof", "residual_norm"):
        _close(getattr(compiled, field), getattr(pure, field))
    if name == "halfcar":  # truck3: the bands include the indeterminate part's spread
        _close(compiled.state_std, pure.state_std)
        _close(compiled.output_std, pure.output_std)



@needs_numba
def test_gain_lanes_do_not_change_the_numbers(case, monkeypatch):
    # filter_gains steps all λ at once, each step the lanes from the first λ still running
    # on, and stores a stopped λ's rows as copies: each λ's recursion is its own whatever the
    # others, so the gains of the λ of every other grid point (other lanes, other neighbours,
    # other λ still running) equal those of the whole grid bit for bit (reference: the same
    # kernel, another grid); and per λ the rows after its stationary row repeat it (what the
    # information kernel relies on)
    name, vehicle, system, data, grid, initial = case
    monkeypatch.setenv(_kernels.ENVIRONMENT_VARIABLE, "1")
    split = observable_split(system)
    full_grid = default_lam_grid(vehicle)  # the case's grid is every other λ of it
    whole = smoother._filter_gains(split, full_grid, data.shape[0], smoother.STEADY_TOL)
    part = smoother._filter_gains(split, full_grid[::2], data.shape[0], smoother.STEADY_TOL)
    rows = min(whole.first, part.first) + 1
    for mine, theirs in zip(part.lam_last, whole.lam_last, strict=True):
        assert np.array_equal(mine[:rows], theirs[:rows, ..., ::2])
    assert np.array_equal(part.log_det[:rows], whole.log_det[:rows, ::2])
    predicted = whole.lam_last[0]
    for index, row in enumerate(whole.stationary_rows):
        assert 0 < row <= whole.first
        held = predicted[row:whole.first + 1, ..., index]
        assert np.array_equal(held, np.broadcast_to(held[0], held.shape))
        assert not np.array_equal(predicted[row - 1, ..., index], held[0])


@needs_numba
def test_small_matrix_helpers():
    # the kernels' inverse and convergence test against numpy and vbi._lti (compiled)
    _kernels.kernel("dp_sweeps")  # compiles the helpers
    rng = np.random.default_rng(3)
    matrix = rng.standard_normal((5, 5)) + 5.0 * np.eye(5)
    inverse = np.empty((5, 5))
    _kernels._inverse(matrix, np.empty((5, 5)), inverse)
    # Gauss-Jordan with partial pivoting on a well-conditioned matrix: rounding only
    np.testing.assert_allclose(inverse, np.linalg.inv(matrix), rtol=0.0, atol=1e-14)
    # log |det| by elimination with partial pivoting, as LAPACK's LU in slogdet: rounding only
    log_det = _kernels._log_abs_det(matrix, np.empty((5, 5)))
    assert abs(log_det - np.linalg.slogdet(matrix)[1]) <= 1e-14 * abs(log_det)
    old = rng.standard_normal((4, 4))
    old = old @ old.T
    for change in (1e-12, 1e-9):
        new = old + change * np.abs(old).max()
        assert _kernels._converged(new, old, 1e-10) == bool(
            _lti.converged(new[None], old[None], 1e-10)[0])


def test_numba_off_takes_the_numpy_path(monkeypatch):
    # VBI_NUMBA=0: no kernel is ever asked for (numba installed or not)
    monkeypatch.setenv(_kernels.ENVIRONMENT_VARIABLE, "0")

    def refuse(name):
        raise AssertionError(f"kernel {name} used with VBI_NUMBA=0")

    monkeypatch.setattr(_kernels, "kernel", refuse)
    assert not _kernels.enabled()
    scenario = vbi.Scenario.from_names("halfcar", None, road_class="C", seed=4, distance=5.0)
    data = vbi.simulate(scenario, solver="wilson").measure(snr_db=20.0, seed=5).signals
    system = vehicle_state_space(scenario.vehicle, ("body1", "body2"), 1000.0)
    grid = np.geomspace(1e-10, 1e-6, 5)
    dp.solve(system, data, grid, np.zeros(system.n_state))
    lam_rules.gcv(system, data, grid, initial_state=None)
    smoother.smooth(system, data, 1e-8, initial_state=np.zeros(system.n_state))


@needs_numba
def test_numba_on_takes_the_compiled_path(monkeypatch):
    monkeypatch.setenv(_kernels.ENVIRONMENT_VARIABLE, "1")
    used = []
    compiled = _kernels.kernel

    def spy(name):
        used.append(name)
        return compiled(name)

    monkeypatch.setattr(_kernels, "kernel", spy)
    assert _kernels.enabled()
    scenario = vbi.Scenario.from_names("halfcar", None, road_class="C", seed=4, distance=5.0)
    data = vbi.simulate(scenario, solver="wilson").measure(snr_db=20.0, seed=5).signals
    system = vehicle_state_space(scenario.vehicle, ("body1", "body2"), 1000.0)
    grid = np.geomspace(1e-10, 1e-6, 5)
    dp.solve(system, data, grid, np.zeros(system.n_state))
    lam_rules.gcv(system, data, grid, initial_state=None)
    smoother.smooth(system, data, 1e-8, initial_state=np.zeros(system.n_state))
    assert set(used) == {"dp_sweeps", "filter_gains", "grid_filter", "grid_smoother",
                         "filter_means", "smoothed_means", "smoother_information",
                         "rigid_gain", "posterior_covariance"}


def test_selection_errors(monkeypatch):
    monkeypatch.setenv(_kernels.ENVIRONMENT_VARIABLE, "yes")
    with pytest.raises(ParameterError, match=r"VBI_NUMBA must be 0 .* or 1 .*got 'yes'"):
        _kernels.enabled()
    # VBI_NUMBA=1 without numba: a clear error naming the extra, not a numpy fallback
    monkeypatch.setenv(_kernels.ENVIRONMENT_VARIABLE, "1")
    monkeypatch.setattr(_kernels.importlib.util, "find_spec",
                        lambda name: None if name == "numba" else importlib.util.find_spec(name))
    with pytest.raises(MissingDependencyError, match=r"pip install 'vbi\[fast\]'"):
        _kernels.enabled()
    monkeypatch.delenv(_kernels.ENVIRONMENT_VARIABLE)
    assert not _kernels.enabled()  # unset and numba missing: the numpy path


def test_import_vbi_does_not_import_numba():
    # numba's import costs ~0.6 s: only the first compiled kernel may pay it
    import subprocess
    import sys

    code = ("import sys, vbi, vbi.identification.dp, vbi.identification.smoother; "
            "print('numba' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True)
    assert result.stdout.strip() == "False"


@needs_numba
def test_small_work_takes_the_numpy_path_unless_numba_is_loaded(monkeypatch):
    import sys

    monkeypatch.delenv(_kernels.ENVIRONMENT_VARIABLE, raising=False)
    small, large = _kernels.BREAK_EVEN_WORK - 1, _kernels.BREAK_EVEN_WORK
    with monkeypatch.context() as patch:
        patch.delitem(sys.modules, "numba", raising=False)  # a process that has not loaded it
        with _kernels.numpy_unless_it_pays(small):
            assert not _kernels.enabled()
            with _kernels.numpy_unless_it_pays(large):  # nested blocks restore the outer one
                assert _kernels.enabled()
            assert not _kernels.enabled()
        assert _kernels.enabled()  # outside any block: compiled, as without the rule
        monkeypatch.setenv(_kernels.ENVIRONMENT_VARIABLE, "1")  # the user's setting wins
        with _kernels.numpy_unless_it_pays(small):
            assert _kernels.enabled()
        monkeypatch.delenv(_kernels.ENVIRONMENT_VARIABLE)
    import numba  # noqa: F401  (loaded: its import is paid, the compiled path costs nothing more)

    with _kernels.numpy_unless_it_pays(small):
        assert _kernels.enabled()


def test_the_shared_road_prior_counts_as_work_that_pays_for_the_kernels():
    # measured: its compiled kernels save ~4.3 s of a default record's `vbi run --lam
    # matern-shared-ml` (numba's import and cache load: ~1 s), so one default-size run takes
    # them; a given λ saves ~1.3 s (1.44 s in numpy against 0.15 s compiled)
    from vbi.cli.common import identification_work

    assert identification_work(5682, "matern-shared-ml", None) >= _kernels.BREAK_EVEN_WORK
    assert identification_work(5682, 1e-8, "matern-shared") >= _kernels.BREAK_EVEN_WORK
    assert identification_work(500, "matern-shared-ml", None) < _kernels.BREAK_EVEN_WORK
    assert identification_work(5682, None, None) < _kernels.BREAK_EVEN_WORK


@needs_numba
def test_one_default_size_vbi_run_does_not_load_numba(tmp_path):
    # 20 m of road at 1000 Hz and 22 m/s: about 900 samples × 41 λ of the default Matérn prior
    # (× 1.5, vbi.cli.common.LATENT_WORK_FACTOR), far below the break-even
    import subprocess
    import sys

    code = ("import sys; from vbi.cli import main; "
            f"code = main(['run', '--no-plots', '--bridge', 'none', '--approach', '20', '-q', "
            f"'--out', {str(tmp_path / 'small')!r}]); print(code, 'numba' in sys.modules)")
    env = {key: value for key, value in __import__("os").environ.items()
           if key != _kernels.ENVIRONMENT_VARIABLE}
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True, env=env)
    assert result.stdout.split()[-2:] == ["0", "False"]
