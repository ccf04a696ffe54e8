"""The Crossing pipeline: one chain simulate → measure → identify → score (vbi.crossing)."""

from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import vbi
from vbi import io as vbi_io
from vbi.crossing import ARRAY_NAMES, Crossing, noise_seed
from vbi.errors import ParameterError, ParameterTypeError, SolverError, VbiError
from vbi.profiles import remove_chord
from vbi.solvers import DEFAULT_SOLVER


def _read_columns(path):
    with open(path, newline="") as stream:
        rows = [row for row in csv.reader(stream) if not row[0].startswith("#")]
    return {name: np.array([float(row[k]) for row in rows[1:]])
            for k, name in enumerate(rows[0])}


def test_defaults_are_the_package_defaults(default_result):
    crossing = default_result.crossing
    assert crossing.solver == DEFAULT_SOLVER == "wilson"
    assert default_result.response.solver == "wilson"
    assert crossing.scenario.substeps == 1  # 1 ms at 1000 Hz
    # The noise seed follows from the road seed by the one rule (an independent stream).
    assert crossing.noise_seed == noise_seed(0) != 0
    assert Crossing.from_names(seed=7).noise_seed == noise_seed(7)
    assert Crossing.from_names(seed=7, noise_seed=3).noise_seed == 3
    assert set(default_result.times) == {"simulate", "measure", "identify"}


def test_scores_agree_with_an_independent_recomputation(default_result):
    result = default_result
    scores = result.scores()
    truth = result.response
    # Table 4's measure, recomputed from the arrays: RMSE % of the peak true dynamic force.
    error = result.identification.forces - truth.tyre_force
    expected = 100 * np.sqrt(np.mean(error**2, axis=0)) / np.abs(truth.tyre_force).max(axis=0)
    assert_allclose(scores.force_rmse_percent, expected, rtol=1e-12)
    # Profiles on the approach (0..100 m), each relative to its chord between the stretch's
    # ends; IRI does not see the chord, so it equals the IRI of the raw road.
    rear = 1
    x = truth.axle_positions[:, rear]
    inside = x <= 100.0
    road = vbi.Profile(x[inside], truth.road_height[inside, rear])
    assert_allclose(scores.iri_true[rear], vbi.iri(road), rtol=1e-9)
    raw = vbi.Profile(x[inside], result.identification.contact_displacement[inside, rear])
    assert_allclose(scores.iri_identified[rear], vbi.iri(raw), rtol=1e-9)
    true_z = remove_chord(x, truth.contact_displacement[:, rear], 0.0, 100.0)[inside]
    found_z = remove_chord(x, result.identification.contact_displacement[:, rear], 0.0,
                           100.0)[inside]
    assert_allclose(scores.profile_rmse[rear], np.sqrt(np.mean((found_z - true_z) ** 2)),
                    rtol=1e-12)
    # The front wheel starts 4.75 m in: its stretch begins there.
    assert_allclose(scores.scored_range[0, 0], 4.75, atol=1e-9)
    assert_allclose(scores.scored_range[:, 1], 100.0, atol=0.03)
    flat = scores.as_dict()
    assert flat["force_rmse_axle2"] == scores.force_rmse_percent[1]
    assert flat["iri_error_axle2"] == pytest.approx(
        100 * (scores.iri_identified[1] / scores.iri_true[1] - 1))


def test_arrays_use_the_one_vocabulary_and_write_round_trips(default_result, tmp_path):
    arrays = default_result.to_arrays()
    names = {name.replace("axle1", "axle{a}").replace("axle2", "axle{a}") for name in arrays}
    assert names <= set(ARRAY_NAMES)
    assert_array_equal(arrays["force"], default_result.identification.forces)
    assert_array_equal(arrays["true_force"], default_result.response.tyre_force)
    paths = default_result.write(tmp_path)
    forces = _read_columns(paths["forces.csv"])
    assert {"time", "x_axle1", "true_force_axle1", "force_axle1", "true_force_axle2"} <= set(
        forces)
    assert_allclose(forces["force_axle2"], arrays["force"][:, 1], rtol=1e-10, atol=1e-9)
    # The record in measurement.csv is the one `vbi identify` reads, and it identifies again.
    record = vbi_io.read_accelerations(paths["measurement.csv"])
    assert record.sensors == default_result.measurement.sensors
    assert_allclose(record.signals, default_result.measurement.signals, rtol=1e-10, atol=1e-12)
    with np.load(paths["results.npz"]) as stored:
        assert_array_equal(stored["contact_displacement"], arrays["contact_displacement"])
    with pytest.raises(ParameterError, match="exists"):
        default_result.write(tmp_path)


def test_reidentify_changes_only_the_identification(default_result):
    # the default rule's method at its λ (a given λ alone would take "dp", the random walk)
    again = default_result.with_identification(lam=default_result.identification.lam,
                                               method=default_result.identification.method)
    assert again.response is default_result.response
    assert_allclose(again.identification.forces, default_result.identification.forces,
                    rtol=1e-10, atol=1e-9)
    assert again.crossing.identification["lam"] == default_result.identification.lam


def test_a_users_solver_is_a_callable_with_the_contract():
    crossing = Crossing.from_names(bridge=None, distance=8.0, snr_db=None,
                                   identification={"lam": 1e-8})
    calls = []

    def my_solver(scenario, **options):
        calls.append(options)
        return vbi.simulate(scenario, "wilson")

    mine = dataclasses.replace(crossing, solver=my_solver, solver_options={}).simulate()
    reference = crossing.simulate()
    assert calls == [{}]
    assert_array_equal(mine.tyre_force, reference.tyre_force)
    assert dataclasses.replace(crossing, solver=my_solver).solver_label.endswith("my_solver")
    with pytest.raises(SolverError, match="not a vbi Response"):
        vbi.simulate(crossing.scenario, lambda scenario: "nonsense")
    with pytest.raises(ParameterTypeError, match="solver must be one of"):
        vbi.simulate(crossing.scenario, 3)


def test_record_start_cuts_the_record_before_the_trigger():
    crossing = Crossing.from_names("lab-v1", "lab-beam", speed=1.63, approach_length=1.0,
                                   fs=100.0, distance=6.5, record_start=1.0, scored_range=(1.0, 6.4),
                                   identification={"initial_state": "unknown",
                                                   "drift_correction": (1.0, 6.4)})
    result = crossing.run()
    front = result.measurement.axle_positions[:, 0]
    assert front[0] < 1.0 <= front[1]
    assert result.measurement.n_samples < result.response.time.size
    # Truth is aligned with the record: the same positions, sample by sample.
    assert_array_equal(result.truth("axle_positions"), result.measurement.axle_positions)
    scores = result.scores()
    assert np.isfinite(scores.profile_rmse).all()
    assert "IRI" in scores.notes[1]  # 5.4 m of beam is shorter than IRI's 11 m minimum


@pytest.mark.parametrize(
    ("options", "error", "fragment"),
    [
        ({"identification": {"lamda": 1.0}}, ParameterTypeError, "unknown option(s) lamda"),
        ({"noise_seed": -1}, ParameterError, "noise_seed must be >= 0"),
        ({"noise_seed": 1.5}, ParameterTypeError, "noise_seed must be an int"),
        ({"scored_range": (5.0, 1.0)}, ParameterError, "x_a < x_b"),
        ({"snr_db": "20"}, ParameterTypeError, "snr_db must be a real number"),
        ({"solver": 3}, ParameterTypeError, "solver must be"),
    ],
)
def test_bad_crossing_options_name_the_parameter(options, error, fragment):
    with pytest.raises(error, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        Crossing.from_names(bridge=None, distance=8.0, **options)


def test_type_errors_of_vbi_are_vbi_errors():
    assert issubclass(ParameterTypeError, TypeError) and issubclass(ParameterTypeError, VbiError)
    with pytest.raises(ParameterTypeError):
        vbi.Scenario.from_names(speed="fast")


def test_the_default_step_is_at_most_one_millisecond():
    from vbi.scenario import default_substeps

    assert [default_substeps(fs) for fs in (1000.0, 100.0, 999.0, 2000.0, 50.0)] == [
        1, 10, 2, 1, 20]
    scenario = vbi.Scenario.from_names("lab-v2", "lab-beam", fs=100.0, speed=1.63,
                                       approach_length=1.0)
    assert scenario.substeps == 10 and scenario.step <= 1e-3


@pytest.mark.exudyn
def test_default_step_makes_the_engines_agree_on_a_lab_crossing():
    # Issue 11, item 6: at 100 Hz with one step per sample (10 ms) Exudyn and Wilson-θ differed
    # by 15 % of the peak; with the default step (1 ms) by 0.14 % (model-to-model study). The
    # bound 0.3 % is the 1 ms difference with a margin for this seed.
    profile = vbi.iso8608_profile("A", 8.0, seed=4, spacing=0.005)
    scenario = vbi.Scenario(vbi.load_vehicle("lab-v2"), vbi.load_bridge("lab-beam"), profile,
                            speed=1.63, approach_length=1.0, fs=100.0)
    wilson, exudyn = (Crossing(scenario, solver=name).simulate() for name in ("wilson",
                                                                               "exudyn"))
    peak = np.abs(wilson.tyre_force).max()
    assert np.abs(exudyn.tyre_force - wilson.tyre_force).max() <= 3e-3 * peak
