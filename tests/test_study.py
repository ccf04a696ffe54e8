"""Tests of the study framework (vbi/study): seeds, cache, executors, runner and reports."""

from __future__ import annotations

import concurrent.futures as cf
import csv
import importlib.util
import io as text_io
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import scipy.stats
from numpy.testing import assert_allclose

from vbi.errors import ParameterError
from vbi.seeds import derived_seed
from vbi.study import STUDIES, Study, run_study
from vbi.study import runner as study_runner
from vbi.study.cache import CaseResult, ResultCache, case_key, source_fingerprint
from vbi.study.cases import (
    CrossingCase,
    LabCase,
    LambdaRulesCase,
    compute,
    compute_sharing,
    crossing_of,
    simulation_key,
)
from vbi.study.executor import SerialExecutor, open_executor, run_cases
from vbi.study.lab import _better, _verdict
from vbi.study.paper import PAPER_TABLE4, PAPER_TABLE4_SUMMARY, PAPER_TABLE5
from vbi.study.report import Table, mean_std, pm, runs_csv, write_text

REPO = Path(__file__).resolve().parents[1]

# Two cheap real cases (about 0.3 s each): a lab run at the highest speed, and the half-car
# over the 15 m bridge with a 20 m approach.
CHEAP_CASES = (
    LabCase(vehicle="lab-v1", speed=1.63, profile_seed=3, noise_seed=4),
    CrossingCase(bridge="span15", road_class="C", profile_seed=5, noise_seed=6,
                 approach_length=20.0),
)


# ------------------------------------------------------------------------------- paper table
def test_paper_table4_matches_the_papers_own_summary():
    # The paper (§3.1.1) states mean 7.77 % and std 1.49 % of its 30 values: the transcription
    # must reproduce both to the rounding of the published figures (0.005 on the mean; the std
    # convention is not stated, so either ddof gives 1.49 within 0.03).
    values = np.array(list(PAPER_TABLE4.values())).ravel()
    assert values.size == 30
    assert_allclose(values.mean(), PAPER_TABLE4_SUMMARY["mean"], atol=0.005)
    assert_allclose(values.std(ddof=1), PAPER_TABLE4_SUMMARY["std"], atol=0.03)


def test_paper_table5_errors_match_its_iri_columns():
    # Table 5's error column is (true - identified) / true of its own IRI columns. Tolerance:
    # the errors are rounded to 0.1 % (±0.05) and the IRIs to 0.01 m/km (±0.005 each), which
    # moves the error of class A (true 1.99) by up to 100·0.01/1.99 ≈ 0.5 %: 0.55 in all.
    for true, identified, error in PAPER_TABLE5.values():
        assert_allclose(100 * (true - identified) / true, error, atol=0.55)


# ------------------------------------------------------------------------------------- seeds
def test_derived_seed_is_stable_and_distinct():
    assert derived_seed("noise", "A", 25, 0) == derived_seed("noise", "A", 25, 0)
    seeds = {derived_seed("noise", c, s, k) for c in "ABCDE" for s in (15, 25, 35)
             for k in range(10)}
    assert len(seeds) == 150
    assert all(0 <= seed < 2**63 for seed in seeds)
    assert derived_seed("noise", 1) != derived_seed("profile", 1)


# ------------------------------------------------------------------------------------- cache
def test_case_key_depends_on_every_parameter_and_version():
    base = CrossingCase()
    keys = {
        case_key(base, version="0.1.0"),
        case_key(CrossingCase(road_class="B"), version="0.1.0"),
        case_key(CrossingCase(noise_seed=1), version="0.1.0"),
        case_key(CrossingCase(tyre_factor=1.1), version="0.1.0"),
        case_key(base, version="0.2.0"),
        case_key(base, version="0.1.0+fingerprint"),
        case_key(LabCase(), version="0.1.0"),
    }
    assert len(keys) == 7
    assert case_key(CrossingCase(), version="0.1.0") in keys
    # keep_arrays is an output flag, not a parameter: the figures share Table 4's entries.
    assert case_key(CrossingCase(keep_arrays=True), version="0.1.0") == case_key(
        base, version="0.1.0")


def test_an_entry_without_arrays_does_not_serve_a_case_that_asks_for_them(tmp_path):
    cache = ResultCache(tmp_path, version="test")
    cache.put(CrossingCase(), CaseResult(metrics={"a": 1.0}))
    assert cache.get(CrossingCase()) is not None
    assert cache.get(CrossingCase(keep_arrays=True)) is None  # recomputed with the arrays
    cache.put(CrossingCase(keep_arrays=True),
              CaseResult(metrics={"a": 1.0}, arrays={"x": np.arange(3.0)}))
    assert cache.get(CrossingCase()).arrays["x"].tolist() == [0.0, 1.0, 2.0]


def test_cache_round_trip_without_temporary_files(tmp_path):
    cache = ResultCache(tmp_path, version="test")
    case = CrossingCase(profile_seed=7)
    assert cache.get(case) is None and case not in cache
    arrays = {"x": np.linspace(0.0, 1.0, 5), "f": np.arange(6.0).reshape(3, 2)}
    cache.put(case, CaseResult(metrics={"rmse": 5.25, "missing": float("nan")}, arrays=arrays))
    stored = cache.get(case)
    assert case in cache and len(cache) == 1
    assert stored.metrics["rmse"] == 5.25 and np.isnan(stored.metrics["missing"])
    for name, value in arrays.items():
        np.testing.assert_array_equal(stored.arrays[name], value)
    assert not list(tmp_path.rglob("*.tmp"))


def test_cache_unreadable_entry_is_recomputed(tmp_path, caplog):
    cache = ResultCache(tmp_path, version="test")
    case = CrossingCase()
    cache.put(case, CaseResult(metrics={"a": 1.0}))
    json_file = next(tmp_path.rglob("*.json"))
    json_file.write_text("{not json", encoding="utf-8")
    with caplog.at_level(logging.WARNING, logger="vbi.study.cache"):
        assert cache.get(case) is None
    assert "unreadable" in caplog.text


def test_source_fingerprint_follows_the_code(tmp_path):
    (tmp_path / "pkg" / "study").mkdir(parents=True)
    (tmp_path / "pkg" / "a.py").write_text("x = 1\n")
    (tmp_path / "pkg" / "model.toml").write_text("k = 1\n")
    (tmp_path / "pkg" / "study" / "report.py").write_text("y = 1\n")
    root = tmp_path / "pkg"
    first = source_fingerprint(root, exclude=("study/report.py",))
    assert first == source_fingerprint(root, exclude=("study/report.py",))
    (root / "study" / "report.py").write_text("y = 2\n")  # excluded: no change
    assert source_fingerprint(root, exclude=("study/report.py",)) == first
    (root / "model.toml").write_text("k = 2\n")
    changed = source_fingerprint(root, exclude=("study/report.py",))
    assert changed != first
    (root / "b.py").write_text("")
    assert source_fingerprint(root, exclude=("study/report.py",)) not in (first, changed)


def test_cache_rejects_parameters_without_a_stable_key():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Odd:
        values: list

    with pytest.raises(TypeError, match="values"):
        case_key(Odd([1, 2]), version="x")
    with pytest.raises(TypeError, match="dataclass"):
        case_key({"a": 1}, version="x")


# --------------------------------------------------------------------------------- executors
CALLS: list = []


def _recording(case):
    CALLS.append(case)
    return CaseResult(metrics={"seed": float(case.profile_seed)})


def _failing_on_three(case):
    if case.profile_seed == 3:
        raise RuntimeError("interrupted")
    return _recording(case)


def test_interrupted_run_resumes_and_repeat_costs_nothing(tmp_path):
    cache = ResultCache(tmp_path, version="test")
    cases = [CrossingCase(profile_seed=k) for k in range(6)]
    CALLS.clear()
    with pytest.raises(RuntimeError, match="interrupted"):
        run_cases(cases, SerialExecutor(), cache, function=_failing_on_three)
    stored = len(cache)
    # The serial run stores each case before it starts the next, and starts none after the
    # failure: the three cases before it are stored, the two after it never ran.
    assert stored == len(CALLS) == 3
    CALLS.clear()
    results = run_cases(cases, SerialExecutor(), cache, function=_recording)
    assert len(CALLS) == len(cases) - stored  # only the missing cases were computed
    assert [results[c].metrics["seed"] for c in cases] == list(range(6))
    CALLS.clear()
    run_cases(cases + cases, SerialExecutor(), cache, function=_recording)
    assert CALLS == []  # a repeated run computes nothing
    run_cases(cases, SerialExecutor(), cache, function=_recording, force=True)
    assert len(CALLS) == len(cases)  # force recomputes every case


def test_serial_run_stores_each_case_before_the_next(tmp_path):
    cache = ResultCache(tmp_path, version="test")
    sizes = []

    def counting(case):  # the cache size each case sees when it starts
        sizes.append(len(cache))
        return _recording(case)

    run_cases([CrossingCase(profile_seed=k) for k in range(4)], SerialExecutor(), cache,
              function=counting)
    assert sizes == [0, 1, 2, 3]


def test_same_numbers_on_every_executor():
    distributed = pytest.importorskip("distributed")
    serial = run_cases(CHEAP_CASES, SerialExecutor())
    with cf.ProcessPoolExecutor(max_workers=2) as pool:
        processes = run_cases(CHEAP_CASES, pool)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        with open_executor(scheduler=cluster.scheduler_address) as executor:
            dask = run_cases(CHEAP_CASES, executor)
    for case in CHEAP_CASES:
        reference = serial[case].metrics
        assert np.isfinite(list(reference.values())).all()
        for other in (processes[case].metrics, dask[case].metrics):
            for name in reference:
                if name.startswith("time_"):
                    continue  # wall times differ by design
                # Same inputs, same seeds, same code: the numbers agree to rounding (only the
                # summation order of threaded BLAS could differ between processes).
                assert_allclose(other[name], reference[name], rtol=1e-12, atol=0.0,
                                err_msg=f"{type(case).__name__}.{name}")


# Cases of one crossing of the 15 m bridge with a 20 m approach (about 0.3 s of simulation):
# Table 4's, the same with a tyre-stiffness error in the model, the λ rules', and the figures'
# (Table 4's case asking for arrays).
SHARED_CASES = (
    CrossingCase(bridge="span15", road_class="C", profile_seed=5, noise_seed=6,
                 approach_length=20.0),
    CrossingCase(bridge="span15", road_class="C", profile_seed=5, noise_seed=6,
                 approach_length=20.0, tyre_factor=0.9),
    LambdaRulesCase(bridge="span15", road_class="C", profile_seed=5, noise_seed=6,
                    approach_length=20.0),
    CrossingCase(bridge="span15", road_class="C", profile_seed=5, noise_seed=6,
                 approach_length=20.0, keep_arrays=True),
)


def _timeless(metrics):
    return {name: value for name, value in metrics.items() if not name.endswith("time")
            and not name.startswith("time_")}


def test_shared_simulation_gives_each_cases_own_numbers():
    assert len({simulation_key(case) for case in SHARED_CASES}) == 1
    # The λ-rule case builds the grid crossing's scenario (same sampling, substeps, road).
    table4, _, rules, _ = (crossing_of(case).scenario for case in SHARED_CASES)
    assert (rules.fs, rules.substeps, rules.approach_length) == (
        table4.fs, table4.substeps, table4.approach_length)
    np.testing.assert_array_equal(rules.profile.z, table4.profile.z)
    shared = compute_sharing(SHARED_CASES)
    for case, result in zip(SHARED_CASES, shared, strict=True):
        # One simulation or one per case: the same floating-point operations, the same bits.
        assert _timeless(result.metrics) == _timeless(compute(case).metrics), case
    assert shared[3].arrays and not shared[0].arrays
    with pytest.raises(ParameterError, match="one simulation key"):
        compute_sharing((SHARED_CASES[0], CHEAP_CASES[0]))


def test_run_cases_shares_simulations_and_output_flags(tmp_path, monkeypatch):
    from vbi.crossing import Crossing

    simulated = []
    original = Crossing.simulate

    def counting(crossing):
        simulated.append(crossing)
        return original(crossing)

    monkeypatch.setattr(Crossing, "simulate", counting)
    cases = [case for case in SHARED_CASES if isinstance(case, CrossingCase)]  # the cheap ones
    cache = ResultCache(tmp_path, version="test")
    computed: set = set()
    results = run_cases(cases, SerialExecutor(), cache, share=True, computed=computed)
    # One simulation for the three cases; the figures' case serves Table 4's (they differ only
    # in the output flag keep_arrays), so two entries are stored.
    assert len(simulated) == 1
    assert computed == set(cases) and len(cache) == 2
    assert results[cases[0]] is results[cases[2]]
    simulated.clear()
    assert run_cases(cases, SerialExecutor(), cache, share=True).keys() == results.keys()
    assert simulated == []  # every case from the cache
    with pytest.raises(TypeError, match="share"):
        run_cases(cases, SerialExecutor(), share=True, function=_recording)


def test_open_executor_rejects_bad_options():
    with pytest.raises(TypeError, match="not both"):
        with open_executor(workers=2, scheduler="tcp://127.0.0.1:1"):
            pass
    with pytest.raises(ParameterError, match="workers"):
        with open_executor(workers=0):
            pass
    with open_executor(workers=1) as executor:
        assert isinstance(executor, SerialExecutor)


@pytest.mark.parametrize("address", ["notanaddress", "tcp://host", "http://host:8786", "", 8786])
def test_a_scheduler_that_is_not_an_address_is_refused_before_connecting(address):
    # Issue 15: "notanaddress" reached distributed, whose ValueError made the CLI exit 1.
    with pytest.raises(ParameterError, match="address of a Dask scheduler, as tcp://HOST:PORT"):
        with open_executor(scheduler=address):
            pass


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:8786", "localhost:8786", "tls://[::1]:1",
                                     "inproc://10.0.0.1/1234/1"])
def test_scheduler_addresses_of_every_form_are_accepted(address):
    from vbi.study.executor import scheduler_address

    assert scheduler_address(address) == address


_ORPHAN_SCRIPT = """
import multiprocessing, sys, time
from vbi.study.executor import open_executor
if __name__ == "__main__":
    with open_executor(workers=2) as pool:
        futures = [pool.submit(time.sleep, 120) for _ in range(2)]
        time.sleep(1.0)  # the workers have started their 120 s cases
        print(" ".join(str(p.pid) for p in multiprocessing.active_children()), flush=True)
        time.sleep(120)
"""


def _alive(pid: int) -> bool:
    """True if process ``pid`` exists and is not a zombie (Linux /proc, else os.kill)."""
    status = Path(f"/proc/{pid}/status")
    if Path("/proc/self").exists():
        try:
            state = next(line for line in status.read_text().splitlines()
                         if line.startswith("State:"))
        except (FileNotFoundError, ProcessLookupError, StopIteration):
            return False
        return "Z" not in state.split()[1]
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.skipif(sys.platform == "win32", reason="SIGKILL is POSIX")
def test_pool_workers_exit_when_their_parent_is_killed(tmp_path):
    # Issue 15: SIGKILL (or SIGTERM) to the study's process left its pool workers running
    # for ever. Each worker polls its parent (vbi.study.executor.PARENT_POLL = 0.5 s).
    with subprocess.Popen([sys.executable, "-c", _ORPHAN_SCRIPT], stdout=subprocess.PIPE,
                          text=True, cwd=tmp_path) as parent:
        try:
            line = parent.stdout.readline()
            workers = [int(pid) for pid in line.split()]
            assert workers and all(_alive(pid) for pid in workers), line
        finally:
            parent.kill()
            parent.wait(timeout=30)
    deadline = time.monotonic() + 20.0  # 0.5 s polling; generous for a loaded 2-core machine
    while time.monotonic() < deadline and any(_alive(pid) for pid in workers):
        time.sleep(0.2)
    left = [pid for pid in workers if _alive(pid)]
    for pid in left:  # do not leave them behind if the test fails
        os.kill(pid, signal.SIGKILL)
    assert not left, f"workers {left} outlived their parent"


def test_compute_rejects_other_objects():
    with pytest.raises(TypeError, match="CrossingCase, LabCase or LambdaRulesCase"):
        compute(object())


# ------------------------------------------------------------------------------ case scoring
def test_trend_verdict_is_computed_from_the_numbers():
    rng = np.random.default_rng(2)
    small, large = 1.0 + 0.01 * rng.standard_normal(8), 2.0 + 0.01 * rng.standard_normal(8)
    assert _better(small, large) == (True, True)
    assert _better(large, small) == (False, False)
    noisy = 1.05 + rng.standard_normal(8)
    assert _better(small, noisy)[1] is False
    assert _verdict([(True, True), (True, True)]).startswith("holds (every")
    assert _verdict([(True, True), (False, False)]).startswith("does not hold (1 of 2")


# ----------------------------------------------------------------------------------- reports
def test_table_markdown_and_csv(tmp_path):
    table = Table(["class", "RMSE [%]"])
    table.add("A", 5.123456)
    table.add("B", pm([1.0, 2.0, 3.0]))
    text = table.write(tmp_path, "t")
    assert text.splitlines()[2] == "| A | 5.12 |"
    assert "2.00 ± 1.00" in text
    assert (tmp_path / "t.csv").read_text().splitlines()[1] == "A,5.123456"
    with pytest.raises(ValueError, match="cells"):
        table.add("C")
    assert mean_std([2.0])[0] == 2.0 and np.isnan(mean_std([2.0])[1])
    write_text(tmp_path / "sub" / "r.md", "x")
    assert (tmp_path / "sub" / "r.md").read_text() == "x"


def test_runs_csv_has_every_case_parameter_and_metric():
    results = {CrossingCase(road_class="B"): CaseResult({"force_rmse_axle1": 1 / 3}),
               LabCase(speed=0.93): CaseResult({"profile_rmse": 2e-4})}
    rows = list(csv.DictReader(text_io.StringIO(runs_csv(results))))
    assert [row["case"] for row in rows] == ["CrossingCase", "LabCase"]
    assert rows[0]["road_class"] == "B" and rows[0]["profile_rmse"] == ""
    assert float(rows[0]["force_rmse_axle1"]) == 1 / 3  # full precision
    assert float(rows[1]["speed"]) == 0.93 and rows[1]["bridge"] == ""


def test_run_study_rejects_bad_arguments(tmp_path):
    with pytest.raises(ParameterError, match="table4"):
        run_study("table6", tmp_path)
    with pytest.raises(TypeError, match="quick"):
        run_study("lab", tmp_path, quick="yes")


def test_registry_lists_the_studies():
    assert set(STUDIES) == {"table4", "table5", "identify_accuracy", "figures", "lab",
                            "speed", "vehicles", "lambda_rules", "driveby", "uncertainty",
                            "uncertainty_subset", "trucks"}
    # The issue's `vbi study all` of its time target (issue 18): the paper's studies and the
    # sweeps beyond it, without the long drive-by, uncertainty and truck studies.
    assert study_runner.GROUPS["core"] == tuple(STUDIES)[:8]
    assert not set(study_runner.GROUPS) & set(STUDIES)
    for study in STUDIES.values():
        quick, full = study.cases(True), study.cases(False)
        assert 0 < len(quick) <= len(full)
    # >= 10 seeds per cell at full size (issue 6): 3 spans x 5 classes x 2 simulators.
    assert len(STUDIES["table4"].cases(False)) == 3 * 5 * 2 * 10
    assert len(set(STUDIES["table5"].cases(False)) - set(STUDIES["table4"].cases(False))) == 0
    # λ rules: 3 spans x 5 classes x 10 seeds, on the profile and noise seeds of Table 4.
    lambda_cases = STUDIES["lambda_rules"].cases(False)
    assert len(set(lambda_cases)) == 3 * 5 * 10
    table4_seeds = {(c.bridge, c.road_class, c.profile_seed, c.noise_seed)
                    for c in STUDIES["table4"].cases(False)}
    assert {(c.bridge, c.road_class, c.profile_seed, c.noise_seed)
            for c in lambda_cases} <= table4_seeds
    # uncertainty (issue 16): the Table 4 grid x 10 seeds, then the speed sweep (A, C x 3 x 10)
    uncertainty_cases = STUDIES["uncertainty"].cases(False)
    assert len(set(uncertainty_cases)) == 3 * 5 * 10 + 2 * 3 * 10
    assert {(c.bridge, c.road_class, c.profile_seed, c.noise_seed)
            for c in uncertainty_cases if c.speed == 22.0} <= table4_seeds


def _tiny_cases(quick):
    return list(CHEAP_CASES[:1])


def _tiny_report(results, folder, quick):
    (case,) = results
    return f"profile RMSE {results[case].metrics['profile_rmse_axle2']:.6e} m\n"


def test_run_study_caches_between_runs(tmp_path, monkeypatch):
    tiny = Study("tiny", "Tiny", _tiny_cases, _tiny_report)
    monkeypatch.setattr(study_runner, "STUDIES", {"tiny": tiny})
    first = run_study("tiny", tmp_path, workers=1, progress=None).read_text()
    second = run_study("tiny", tmp_path, workers=1, progress=None).read_text()
    assert "0 from the cache, 1 computed in this run" in first
    assert "1 from the cache, 0 computed in this run" in second
    assert first.splitlines()[-1] == second.splitlines()[-1]  # same numbers from the cache
    forced = run_study("tiny", tmp_path, workers=1, progress=None, force=True).read_text()
    assert "0 from the cache, 1 computed in this run" in forced


def _script(name):
    spec = importlib.util.spec_from_file_location(f"study_script_{name}",
                                                  REPO / "studies" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.long
def test_all_studies_quick(tmp_path, capsys):
    # `vbi study all --quick` through its script, on the local process pool: every study's
    # report, tables and figures (about 90 s on 2 cores; issue 6 asks for it in CI).
    # The scripts are `vbi study NAME` (one parser): --quiet prints nothing, exit status 0.
    assert _script("run_all").main(["--quick", "--out", str(tmp_path), "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    index = (tmp_path / "report.md").read_text()
    for name in STUDIES:
        assert f"({name}/report.md)" in index
        assert (tmp_path / name / "report.md").stat().st_size > 0
    assert len(list((tmp_path / "figures").glob("figure*.png"))) == 7
    lab = (tmp_path / "lab" / "report.md").read_text()
    assert "Stand-in profile" in lab and "Dividing or multiplying λ by 100" in lab
    assert lab.count("Lower speed better") == 4 and lab.count("V1 better than V2") == 2
    for name in ("lab.csv", "lab.md", "figure12_lab-v1_profiles.png", "figure15_lab-v2_psd.png"):
        assert (tmp_path / "lab" / name).stat().st_size > 0
    table4 = (tmp_path / "table4" / "table4_wilson.csv").read_text().splitlines()
    assert len(table4) == 1 + 5  # header and classes A-E
    # λ rules: each case has the seeds of a Table 4 (Wilson-θ) case and identifies it with the
    # smoother; at the L-curve λ (chosen by DP on the same grid) the smoother's mean is the DP
    # solution of Eq. (11), so the force RMSE is Table 4's (observed: 8e-10 relative at most;
    # 1e-6 leaves room for other BLAS builds).
    def runs(name):
        with (tmp_path / name / "runs.csv").open(encoding="utf-8") as stream:
            return list(csv.DictReader(stream))

    def seeds(run):
        return run["bridge"], run["road_class"], run["profile_seed"], run["noise_seed"]

    table4_runs = {seeds(run): run for run in runs("table4") if run["solver"] == "wilson"}
    for run in runs("lambda_rules"):
        for axle in (1, 2):
            assert_allclose(float(run[f"lcurve_force_rmse_{axle}"]),
                            float(table4_runs[seeds(run)][f"force_rmse_axle{axle}"]), rtol=1e-6)
        for rule in ("lcurve", "gcv", "ml"):
            assert 0.0 <= float(run[f"{rule}_coverage_force"]) <= 1.0
    with (tmp_path / "lambda_rules" / "lambda_rules_summary.csv").open(encoding="utf-8") as f:
        assert [row[0] for row in csv.reader(f)][1:] == ["lcurve", "gcv", "ml"]


@pytest.mark.parametrize(("hits", "n"), [(49, 60), (44, 60), (134, 150), (10, 10), (0, 7)])
def test_iri_calibration_wilson_interval_equals_scipys(hits, n):
    """The Wilson score interval of ``studies/iri_calibration.py`` against SciPy's own
    (``binomtest(...).proportion_ci(method="wilson")``), to rounding."""
    low, high = _script("iri_calibration").wilson(hits, n)
    expected = scipy.stats.binomtest(hits, n).proportion_ci(0.95, method="wilson")
    assert low == pytest.approx(expected.low, abs=1e-6)
    assert high == pytest.approx(expected.high, abs=1e-6)


def test_cell_coverage_judges_each_cell_by_its_crossings(tmp_path, capsys):
    """A cell whose crossings' shares all lie near 95 % meets the target, one at 99.5 %
    misses it, one of all-or-nothing crossings is undecided; the interval is Student's t
    over crossings (mean ± t₀.₉₇₅,₉ s / √10)."""
    module = _script("cell_coverage")
    shares = 0.95 + 0.01 * np.array([1, -1] * 5)
    mean, low, high = module.interval(shares)
    half = scipy.stats.t.ppf(0.975, 9) * shares.std(ddof=1) / np.sqrt(10)
    assert (mean, low, high) == pytest.approx((0.95, 0.95 - half, 0.95 + half))
    cells = {"A": shares, "B": np.full(10, 0.995), "C": np.array([1.0, 0.6] * 5)}
    path = tmp_path / "runs.csv"
    with path.open("w", encoding="utf-8") as stream:
        stream.write("bridge,road_class,speed,x_coverage_force,x_coverage_profile\n")
        for road_class, values in cells.items():
            for value in values:
                stream.write(f"span25,{road_class},22.0,{value},{value}\n")
    assert module.main([str(path)]) == 0
    out = capsys.readouterr().out
    assert "x | profile | span25 A 22 m/s | 10 | 95.0 %" in out
    assert "x | profile | cells: 1 met, 1 undecided, 1 missed" in out
