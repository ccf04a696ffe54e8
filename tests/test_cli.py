"""The ``vbi`` command end to end (subprocesses on short crossings) and its error handling."""

from __future__ import annotations

import argparse
import io as text_io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_main_input_error
from numpy.testing import assert_allclose, assert_array_equal

import vbi
import vbi.crossing  # `vbi.crossing.X` below: vbi.cli imports only the command it runs
import vbi.plotting
from vbi import cli
from vbi import io as vbi_io
from vbi.cli.progress import Stages

#: A short crossing that runs in about a second: rigid road, 25 m, Wilson-θ.
SHORT = ["--bridge", "none", "--approach", "25", "--solver", "wilson"]
RUN_FILES = {"summary.json", "measurement.csv", "forces.csv", "profiles.csv", "results.npz",
             "accelerations.png", "forces.png", "profiles.png"}  # lcurve.png with --lam lcurve


def vbi_command(*args: str | Path, cwd: Path) -> subprocess.CompletedProcess:
    """Run ``python -m vbi.cli ARGS`` in ``cwd``."""
    return subprocess.run([sys.executable, "-m", "vbi.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300, check=False)


def read_columns(path: Path) -> dict[str, np.ndarray]:
    """The columns of a CSV written by vbi (``#`` comment lines, a header, numbers)."""
    lines = [line for line in path.read_text().splitlines() if not line.startswith("#")]
    names = lines[0].split(",")
    values = np.array([[float(field) for field in line.split(",")] for line in lines[1:]])
    return {name: values[:, k] for k, name in enumerate(names)}


def assert_input_error(result: subprocess.CompletedProcess, *fragments: str) -> None:
    """Exit status 2, one line on stderr naming the problem, no traceback."""
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]




@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    """Outputs of one short ``vbi run`` (shared by the tests that read them)."""
    cwd = tmp_path_factory.mktemp("run")
    result = vbi_command("run", *SHORT, cwd=cwd)
    assert result.returncode == 0, result.stderr
    (cwd / "stdout.txt").write_text(result.stdout)
    return cwd / "vbi-output"


# ----------------------------------------------------------------------------- vbi run
def test_run_writes_every_output_and_a_table_that_matches_the_data(run_folder):
    assert RUN_FILES <= {path.name for path in run_folder.iterdir()}
    stdout = (run_folder.parent / "stdout.txt").read_text()
    summary = json.loads((run_folder / "summary.json").read_text())
    assert summary["settings"]["bridge"] is None and summary["settings"]["solver"] == "wilson"
    assert f"λ = {summary['lam']:.3g}" in stdout
    # The RMSE of the table, recomputed independently from the CSV data it claims to describe.
    forces = read_columns(run_folder / "forces.csv")
    for axle in (1, 2):
        rmse = vbi.force_rmse_percent(forces[f"force_axle{axle}"],
                                      forces[f"true_force_axle{axle}"])[0]
        reported = summary["axles"][axle - 1]["force_rmse_percent"]
        # The CSV keeps 12 significant digits: the RMSE agrees to ~1e-10 relative.
        assert_allclose(reported, rmse, rtol=1e-8)
        assert f"{reported:.2f}" in stdout
        # Identification of 20 dB data recovers the forces (paper Table 4: 5-11 %); a broken
        # pipeline (sign, scaling, time shift) gives errors of order 100 %.
        assert reported < 20.0
    # IRI of the true road under the rear axle, from profiles.csv, equals the reported one.
    profiles = read_columns(run_folder / "profiles.csv")
    road = vbi.Profile(profiles["x_axle2"], profiles["road_height_axle2"])
    assert_allclose(summary["axles"][1]["iri_true"], vbi.iri(road), rtol=1e-8)
    # Identified IRI within 25 % of the true one (paper Table 5: 4.5-8 % errors).
    assert abs(summary["axles"][1]["iri_error_percent"]) < 25.0


def test_run_measurement_csv_is_the_noisy_record(run_folder):
    record = vbi_io.read_accelerations(run_folder / "measurement.csv")
    with np.load(run_folder / "results.npz") as results:
        # 12 significant digits in the CSV.
        assert_allclose(record.signals, results["signals"], rtol=1e-10, atol=1e-12)
        assert record.sensors == tuple(results["sensors"])
        noise = results["signals"] - results["true_signals"]
        # SNR 20 dB: the noise std is 10 % of the RMS of the clean signal (SPEC §7); with
        # ~1100 samples the sample std of the noise is within ~5 % of it (3σ of a chi estimate).
        rms = np.sqrt(np.mean(results["true_signals"] ** 2, axis=0))
        assert_allclose(noise.std(axis=0), 0.1 * rms, rtol=0.08)
    assert_allclose(record.fs, 1000.0, rtol=1e-9)


#: An even shorter crossing, for tests that only look at files.
SHORTER = ["--bridge", "none", "--approach", "12", "--solver", "wilson"]


def test_run_refuses_to_overwrite_without_force(tmp_path):
    first = vbi_command("run", *SHORTER, "--out", "out", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    before = (tmp_path / "out" / "summary.json").read_bytes()
    again = vbi_command("run", *SHORTER, "--out", "out", "--seed", "4", cwd=tmp_path)
    assert_input_error(again, "exists", "--force")
    assert (tmp_path / "out" / "summary.json").read_bytes() == before
    forced = vbi_command("run", *SHORTER, "--out", "out", "--seed", "4", "--force",
                         cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["settings"]["seed"] == 4
    # Atomic writes leave no temporary files behind.
    assert not [path for path in (tmp_path / "out").iterdir() if path.name.startswith(".")]


def test_run_no_plots_writes_the_same_data_and_no_figure(run_folder, tmp_path):
    result = vbi_command("run", *SHORT, "--no-plots", "--out", "bare", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    written = {path.name for path in (tmp_path / "bare").iterdir()}
    assert written == {name for name in RUN_FILES if not name.endswith(".png")}
    # Same settings, same derived noise seed (the default is the stream derived from --seed,
    # vbi.crossing.noise_seed): the record and the identified forces are the same files.
    for name in ("measurement.csv", "forces.csv", "profiles.csv"):
        assert (tmp_path / "bare" / name).read_bytes() == (run_folder / name).read_bytes()
    summary = json.loads((tmp_path / "bare" / "summary.json").read_text())
    assert summary["settings"]["noise_seed"] == vbi.crossing.noise_seed(0)


def test_run_scenario_file_is_overridden_by_options_and_quiet_is_silent(tmp_path):
    (tmp_path / "s.toml").write_text('bridge = "none"\napproach = 20.0\nsolver = "wilson"\n'
                                     'speed = 15.0\nroad_class = "B"\nseed = 3\n'
                                     'method = "smoother"\n')
    result = vbi_command("run", "--scenario", "s.toml", "--speed", "18", "--quiet",
                         cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout == "" and result.stderr == ""
    settings = json.loads((tmp_path / "vbi-output" / "summary.json").read_text())["settings"]
    assert (settings["speed"], settings["road_class"], settings["seed"]) == (18.0, "B", 3)
    assert settings["approach"] == 20.0 and settings["method"] == "smoother"
    # The smoother's posterior std is written (and drawn as the ±2σ band of forces.png).
    forces = read_columns(tmp_path / "vbi-output" / "forces.csv")
    assert (forces["force_std_axle1"][1:] > 0.0).all()


@pytest.mark.exudyn
def test_run_with_the_exudyn_solver_on_a_short_bridge(tmp_path):
    result = vbi_command("run", "--bridge", "span15", "--approach", "15", "--solver", "exudyn",
                         cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    summary = json.loads((tmp_path / "vbi-output" / "summary.json").read_text())
    assert summary["settings"]["solver"] == "exudyn"
    assert "solver exudyn" in result.stdout
    assert all(axle["force_rmse_percent"] < 20.0 for axle in summary["axles"])


@pytest.mark.parametrize(
    ("toml", "fragments"),
    [
        ('speed = 20.0\nwheels = 3\n', ("unknown key(s) wheels", "accepted")),
        ('speed = "fast"\n', ("speed", "'fast'")),
        ('speed = -1.0\n', ("speed", "[0.1, 60] m/s")),
        ('speed = 20.0\nspeed = 21.0\n', ("not valid TOML",)),
        ('solver = "euler"\n', ("solver must be one of", "'euler'")),
    ],
)
def test_bad_scenario_files_exit_2(tmp_path, capsys, toml, fragments):
    (tmp_path / "s.toml").write_text(toml)
    assert_main_input_error(["run", "--scenario", str(tmp_path / "s.toml"), "--out",
                             str(tmp_path / "out")], capsys, *fragments)


# ----------------------------------------------------------------------------- identify
def test_identify_the_run_measurement_reproduces_the_run(run_folder, tmp_path):
    result = vbi_command("identify", run_folder / "measurement.csv", "--vehicle", "halfcar",
                         "--speed", "22", "--iri-threshold", "2.7,3.5", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    out = tmp_path / "vbi-identify"
    assert "P(>2.7)" in result.stdout and "P(>3.5)" in result.stdout
    # the default prior draws them itself, and the output says so
    assert ("posterior draws of the identification's prior: lam matern-ml, method matern"
            in result.stdout)
    exceedance = read_columns(out / "iri_exceedance.csv")
    # interval around the mean, probabilities in [0, 1] and falling with the threshold
    assert np.all(exceedance["lower"] <= exceedance["mean"])
    assert np.all(exceedance["mean"] <= exceedance["upper"])
    assert np.all((0.0 <= exceedance["p_above_3.5"])
                  & (exceedance["p_above_3.5"] <= exceedance["p_above_2.7"])
                  & (exceedance["p_above_2.7"] <= 1.0))
    assert (out / "iri_exceedance.png").stat().st_size > 0
    summary = json.loads((out / "summary.json").read_text())
    run = json.loads((run_folder / "summary.json").read_text())
    # Same data (to 12 digits) and the same λ grid: the default rule picks the same λ.
    assert summary["lam"] == run["lam"]
    forces = read_columns(out / "forces.csv")
    truth = read_columns(run_folder / "forces.csv")
    for axle in (1, 2):
        identified = truth[f"force_axle{axle}"]
        # The estimate is linear in the data; 12-digit inputs change it by ~1e-10 of its peak.
        assert_allclose(forces[f"force_axle{axle}"], identified,
                        atol=1e-7 * np.abs(identified).max())
    # The profile files feed `vbi profile`; IRI per segment is consistent with the profile.
    profile = vbi_io.read_profile(out / "profile_axle2.csv")
    segments = vbi.iri_segments(profile, 10.0)
    # The CSV holds 12 significant digits of the profile: IRI agrees to ~1e-11 relative.
    assert_allclose([s["iri"] for s in summary["axles"][1]["segments"]], segments.values,
                    rtol=1e-9)
    assert summary["axles"][1]["iso_class_note"] is not None  # 25 m is too short for a class
    assert {"forces.png", "profiles.png", "iri_segments.csv"} <= {
        path.name for path in out.iterdir()}


def test_identify_reads_mapped_columns_and_npz(run_folder, tmp_path):
    text = (run_folder / "measurement.csv").read_text().replace("time,body1,body2",
                                                                 "t,front,rear")
    (tmp_path / "renamed.csv").write_text(text)
    mapped = vbi_command("identify", "renamed.csv", "--vehicle", "halfcar", "--speed", "22",
                         "--time-column", "t", "--column", "body1=front", "--column",
                         "body2=rear", "--out", "a", cwd=tmp_path)
    assert mapped.returncode == 0, mapped.stderr
    npz = vbi_command("identify", run_folder / "results.npz", "--vehicle", "halfcar",
                      "--speed", "22", "--out", "b", cwd=tmp_path)
    assert npz.returncode == 0, npz.stderr
    with np.load(tmp_path / "a" / "results.npz") as a, np.load(tmp_path / "b" / "results.npz") as b:
        assert_array_equal(a["sensors"], b["sensors"])
        # CSV (12 digits) against NPZ (exact) input.
        assert_allclose(a["force"], b["force"], atol=1e-7 * np.abs(b["force"]).max())


MALFORMED = [
    ("missing.csv", None, ("no such file",)),
    ("empty.csv", "", ("empty",)),
    ("one.csv", "time,body1\n" + "".join(f"{k / 1000},{k}\n" for k in range(20)),
     ("channels", "body1")),
    ("text.csv", "time,body1,body2\n0,1,2\n0.001,1,two\n", ("line 3", "'body2'", "'two'")),
    ("nan.csv", "time,body1,body2\n0,1,2\n0.001,nan,2\n", ("line 3", "'nan'", "not finite")),
    ("ragged.csv", "time,body1,body2\n0,1,2\n0.001,1\n", ("line 3", "same length")),
    ("semicolon.csv", "time;body1;body2\n0;1;2\n0.001;1;2\n", ("wrong delimiter", "';'")),
    ("noname.csv", "time,a,b\n0,1,2\n0.001,1,2\n", ("no sensor column", "--column")),
    ("notime.csv", "body1,body2\n1,2\n1,2\n", ("no time column", "--fs")),
]


@pytest.mark.parametrize(("name", "text", "fragments"), MALFORMED,
                         ids=[case[0] for case in MALFORMED])
def test_identify_malformed_inputs_exit_2_naming_the_problem(tmp_path, name, text, fragments):
    if text is not None:
        (tmp_path / name).write_text(text)
    result = vbi_command("identify", name, "--vehicle", "halfcar", "--speed", "22",
                         cwd=tmp_path)
    assert_input_error(result, *fragments)
    assert not (tmp_path / "vbi-identify").exists() or not any(
        (tmp_path / "vbi-identify").iterdir())


def test_identify_unknown_vehicle_exits_2_listing_the_known_ones(run_folder, tmp_path):
    result = vbi_command("identify", run_folder / "measurement.csv", "--vehicle", "lorry",
                         "--speed", "22", cwd=tmp_path)
    assert_input_error(result, "unknown vehicle 'lorry'", "halfcar")


# ----------------------------------------------------------------------------- profile
def test_profile_command_reports_iri_psd_and_class(tmp_path):
    profile = vbi.iso8608_profile("C", 120.0, seed=5)
    vbi_io.write_csv(tmp_path / "road.csv", {"x": profile.x, "z": profile.z})
    result = vbi_command("profile", "road.csv", "--segment-length", "20", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    summary = json.loads((tmp_path / "vbi-profile" / "summary.json").read_text())
    entry = summary["profiles"][0]
    read = vbi_io.read_profile(tmp_path / "road.csv")
    assert_allclose(entry["iri"], vbi.iri(read), rtol=1e-12)
    assert entry["iso_class"] == vbi.iso_class(read).letter
    assert len(entry["segments"]) == 6
    psd = read_columns(tmp_path / "vbi-profile" / "psd.csv")
    assert_allclose(psd["G_d"], vbi.psd(read).G_d, rtol=1e-11)
    bad = vbi_command("profile", "road.csv", "--z-column", "height", "--out", "x",
                      cwd=tmp_path)
    assert_input_error(bad, "no column 'height'")


# ----------------------------------------------------------------------------- conventions
@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (["run", "--speed", "-3"], ("--speed", "[0.1, 60] m/s", "'-3'")),
        (["run", "--fs", "fast"], ("--fs", "'fast'")),
        (["run", "--solver", "euler"], ("--solver", "euler")),
        (["run", "--lam", "big"], ("--lam", "lcurve")),
        (["identify", "x.csv", "--speed", "22"], ("--vehicle",)),
        (["identify", "x.csv", "--vehicle", "halfcar", "--speed", "22", "--column", "body1"],
         ("SENSOR=COLUMN",)),
        (["identify", "x.csv", "--vehicle", "halfcar", "--speed", "22", "--column", "body1=a",
          "--column", "body1=b"], ("body1 more than once",)),
        (["run", "--bridge", "tower"], ("unknown bridge 'tower'", "span25")),
        (["frobnicate"], ("frobnicate",)),
    ],
)
def test_usage_errors_exit_2_with_one_line(tmp_path, capsys, args, fragments):
    assert_main_input_error([*args, "--out", str(tmp_path / "out")] if args[0] in (
        "run", "identify") else args, capsys, *fragments)


@pytest.mark.parametrize(("command", "units"), [
    ("run", ("[m/s]", "[Hz]", "[m]", "[dB]")), ("identify", ("[m/s]", "[Hz]", "[m]")),
    ("profile", ("[m]",)), ("study", ("--quick", "--workers"))])
def test_every_command_has_help_with_units(capsys, command, units):
    with pytest.raises(SystemExit) as exit_:
        cli.main([command, "--help"])
    assert exit_.value.code == 0
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps lines
    assert all(unit in text for unit in units)


def test_entry_point_is_installed(tmp_path):
    executable = shutil.which("vbi")
    if executable is None:
        pytest.skip("the vbi entry point is not on PATH (package not installed)")
    result = subprocess.run([executable, "--version"], capture_output=True, text=True,
                            check=False, timeout=60)
    assert result.returncode == 0 and vbi.__version__ in result.stdout


def test_run_is_reproducible_and_its_noise_seed_follows_the_rule(tmp_path):
    from vbi.crossing import noise_seed

    summaries = []
    for folder in ("a", "b"):
        assert cli.main(["run", *SHORT, "--quiet", "--out", str(tmp_path / folder)]) == 0
        summaries.append(json.loads((tmp_path / folder / "summary.json").read_text()))
    first, second = summaries
    assert first["settings"]["noise_seed"] == noise_seed(first["settings"]["seed"])
    assert first["axles"] == second["axles"] and first["lam"] == second["lam"]
    with np.load(tmp_path / "a" / "results.npz") as a, np.load(tmp_path / "b" / "results.npz") as b:
        assert_array_equal(a["signals"], b["signals"])


def test_internal_failure_exits_1_with_a_hint(monkeypatch, tmp_path, capsys):
    import vbi.crossing

    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(vbi.crossing, "simulate", broken)
    out = tmp_path / "out"
    assert cli.main(["run", *SHORT, "--out", str(out)]) == 1
    error = capsys.readouterr().err
    assert "internal error: RuntimeError: boom" in error and "--verbose" in error
    assert "Traceback" not in error
    assert not out.exists() or not any(out.iterdir())  # nothing half-done was written
    assert cli.main(["run", *SHORT, "--out", str(out), "--verbose"]) == 1
    assert "Traceback" in capsys.readouterr().err


def test_type_errors_exit_2_only_when_vbi_raised_them_on_purpose(monkeypatch, tmp_path,
                                                                 capsys):
    import vbi.crossing
    from vbi import _checks

    monkeypatch.setattr(vbi.crossing, "simulate", lambda *a, **k: _checks.real("speed", "fast"))
    assert cli.main(["run", *SHORT, "--out", str(tmp_path)]) == 2
    assert "speed must be a real number" in capsys.readouterr().err
    monkeypatch.setattr(vbi.crossing, "simulate", lambda *a, **k: None + 1)  # a bug
    assert cli.main(["run", *SHORT, "--out", str(tmp_path)]) == 1


def test_study_calls_run_study_with_the_contract_arguments(monkeypatch, tmp_path, capsys):
    import vbi.study

    calls = []

    def run_study(name, out, **kwargs):
        calls.append((name, out, kwargs))
        return out / "report.md"

    monkeypatch.setattr(vbi.study, "run_study", run_study)
    assert cli.main(["study", "demo", "--quick", "--workers", "2", "--out", str(tmp_path),
                     "--force"]) == 0
    assert calls == [("demo", tmp_path, {"quick": True, "workers": 2, "scheduler": None,
                                         "force": True, "progress": None})]
    assert "report.md" in capsys.readouterr().out


def test_study_unknown_name_exits_2_listing_the_studies(tmp_path, capsys):
    assert_main_input_error(["study", "no-such-study", "--out", str(tmp_path)], capsys,
                            "no-such-study")


class _Terminal(text_io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_is_drawn_on_a_terminal_only():
    terminal = _Terminal()
    stages = Stages(stream=terminal, interval=0.01)
    with stages.stage("identify", "100 samples"):
        pass
    assert "identify (100 samples) ... done" in terminal.getvalue()
    assert list(stages.times) == ["identify"]
    pipe = text_io.StringIO()
    quiet = Stages(stream=pipe)
    with pytest.raises(ValueError, match="bad"), quiet.stage("read"):
        raise ValueError("bad")
    assert pipe.getvalue() == "" and quiet.times == {}  # a failed stage has no time
    off = Stages(enabled=False, stream=_Terminal())
    with off.stage("write"):
        pass
    assert off.stream.getvalue() == "" and not off.live


# ----------------------------------------------------------------------------- issue 15
def _with_value(source: Path, target: Path, row: int, value: str) -> Path:
    """A copy of the CSV ``source`` with the body1 field of data row ``row`` set to ``value``."""
    lines = source.read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("time"))
    fields = lines[first + row].split(",")
    fields[1] = value
    lines[first + row] = ",".join(fields)
    target.write_text("\n".join(lines) + "\n")
    return target


@pytest.mark.parametrize("value", ["1e300", "1e30", "-600"])
def test_values_beyond_50_g_exit_2_naming_the_sample(run_folder, tmp_path, capsys, value):
    # Issue 15: 1e300 exited 1 (internal error) and a 1e30 spike gave IRI 1.1e28 m/km, exit 0.
    record = _with_value(run_folder / "measurement.csv", tmp_path / "bad.csv", 100, value)
    assert_main_input_error(["identify", str(record), "--vehicle", "halfcar", "--speed", "22",
                             "--out", str(tmp_path / "out")], capsys,
                            "body1 sample 100 (t = 0.099 s)", "beyond ±50 g", "--remove-spikes")


def test_a_spike_is_reported_and_removed_only_on_request(run_folder, tmp_path, capsys):
    record = _with_value(run_folder / "measurement.csv", tmp_path / "spike.csv", 300, "50")
    common = ["identify", str(record), "--vehicle", "halfcar", "--speed", "22", "--quiet"]
    assert cli.main([*common, "--out", str(tmp_path / "kept")]) == 0
    kept = json.loads((tmp_path / "kept" / "summary.json").read_text())
    assert any("spike (kept" in note and "t = 0.299 s" in note for note in kept["record_notes"])
    assert cli.main([*common, "--remove-spikes", "--out", str(tmp_path / "removed")]) == 0
    assert cli.main(["identify", str(run_folder / "measurement.csv"), "--vehicle", "halfcar",
                     "--speed", "22", "--quiet", "--out", str(tmp_path / "clean")]) == 0
    removed, clean = (json.loads((tmp_path / name / "summary.json").read_text())
                      for name in ("removed", "clean"))
    assert any("spike removed" in note for note in removed["record_notes"])
    # The spike replaced by the mean of its neighbours differs from the clean sample by about
    # the noise (10 % of the signal rms) on one sample of 1137: the IRI moves by far less than
    # 1 %; the kept 50 m/s² spike (about 100 times the signal) moves it visibly.
    for axle in (0, 1):
        assert_allclose(removed["axles"][axle]["iri"], clean["axles"][axle]["iri"], rtol=1e-2)
        assert abs(kept["axles"][axle]["iri"] / clean["axles"][axle]["iri"] - 1.0) > 1e-2


@pytest.mark.parametrize("value", ["-1000", "-10.5", "80.5", "1e9"])
def test_snr_outside_minus_10_to_80_db_is_refused(tmp_path, capsys, value):
    # Issue 15: --snr-db -1000 ran, and printed a force RMSE of 1.2e53 %.
    assert_main_input_error(["run", *SHORT, "--snr-db", value, "--out", str(tmp_path / "o")],
                            capsys, "--snr-db", "[-10, 80] dB")
    (tmp_path / "s.toml").write_text(f"snr_db = {value}\n")
    assert_main_input_error(["run", "--scenario", str(tmp_path / "s.toml"), "--out",
                             str(tmp_path / "o")], capsys, "snr_db", "[-10, 80] dB")


@pytest.mark.parametrize("value", ["0.05", "61", "80"])
def test_speeds_outside_0_1_to_60_m_s_are_refused(run_folder, tmp_path, capsys, value):
    assert_main_input_error(["run", *SHORT, "--speed", value, "--out", str(tmp_path / "o")],
                            capsys, "--speed", "[0.1, 60] m/s")
    assert_main_input_error(["identify", str(run_folder / "measurement.csv"), "--vehicle",
                             "halfcar", "--speed", value, "--out", str(tmp_path / "o")],
                            capsys, "--speed", "[0.1, 60] m/s")


def test_negative_seeds_are_refused_by_the_command_line_and_the_scenario_file(tmp_path, capsys):
    assert_main_input_error(["run", *SHORT, "--seed", "-1", "--out", str(tmp_path / "o")],
                            capsys, "--seed", "integer >= 0")
    (tmp_path / "s.toml").write_text("seed = -1\n")
    assert_main_input_error(["run", "--scenario", str(tmp_path / "s.toml"), "--out",
                             str(tmp_path / "o")], capsys, "seed", "integer >= 0")


def test_study_refuses_a_bad_scheduler_and_an_output_file_before_any_work(monkeypatch,
                                                                          tmp_path, capsys):
    import vbi.study

    def run_study(*args, **kwargs):
        raise AssertionError("the study must not start")

    monkeypatch.setattr(vbi.study, "run_study", run_study)
    assert_main_input_error(["study", "table4", "--scheduler", "notanaddress", "--out",
                             str(tmp_path / "o")], capsys, "scheduler", "tcp://HOST:PORT")
    (tmp_path / "file").write_text("")
    assert_main_input_error(["study", "table4", "--out", str(tmp_path / "file")], capsys,
                            "exists and is not a folder")


def test_study_help_lists_the_studies(capsys):
    from vbi.study import STUDIES
    from vbi.study.runner import GROUPS

    with pytest.raises(SystemExit):
        cli.main(["study", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert all(name in text for name in (*STUDIES, *GROUPS))


def test_identify_a_folder_says_it_is_a_folder(tmp_path, capsys):
    (tmp_path / "records").mkdir()
    assert_main_input_error(["identify", str(tmp_path / "records"), "--vehicle", "halfcar",
                             "--speed", "22", "--out", str(tmp_path / "o")], capsys,
                            "is a folder, not a file")


@pytest.mark.parametrize("option", [["--fs", "1e6"], ["--approach", "1e5"]])
def test_runs_too_large_for_memory_are_refused_with_the_estimate(tmp_path, capsys, option):
    # Issue 15: a MemoryError after allocating. The estimate (vbi.cli.run.memory_estimate) is
    # tens of GB here, against the documented 4 GB limit; nothing is written.
    assert_main_input_error(["run", *option, "--out", str(tmp_path / "o")], capsys,
                            "GB of memory", "integration steps", "up to 4 GB")
    assert not (tmp_path / "o").exists()


def test_memory_estimate_grows_with_the_integration_steps():
    from vbi.cli import run as run_command

    args = run_command.run_settings(cli.build_parser().parse_args(["run"]))
    base, steps = run_command.memory_estimate(args)
    double, twice = run_command.memory_estimate(
        run_command.RunSettings(**{**vars(args), "fs": 2 * args.fs}))
    # The default run: 125 m at 22 m/s is 5.682 s: 5682 steps at 1000 Hz, 11364 at 2000 Hz.
    assert (steps, twice) == (5682, 11364)
    # linear in the samples: each added sample costs 32 B for each of the 44 coupled DOFs
    assert double - base == pytest.approx(5682 * 44 * run_command._BYTES_PER_SAMPLE_DOF)


def test_runtime_warnings_reach_the_user_without_internal_paths(tmp_path):
    # Issue 15: numpy's RuntimeWarnings printed vbi's and numpy's file paths.
    code = "\n".join([
        "import numpy as np, vbi.crossing",
        "from vbi import cli",
        "def broken(*args, **kwargs):",
        "    np.multiply(np.array([1e308]), 10.0)",
        "    raise RuntimeError('stop')",
        "vbi.crossing.simulate = broken",
        f"raise SystemExit(cli.main(['run', *{SHORT!r}, '--out', 'o']))",
    ])
    result = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                            text=True, timeout=300, check=False)
    assert result.returncode == 1
    warning = result.stderr.splitlines()[0]
    assert warning.startswith("WARNING: numerical problem") and "overflow" in warning
    assert ".py" not in result.stderr and "site-packages" not in result.stderr


def _columns_of(path: Path) -> tuple[list[str], list[str], list[list[float]]]:
    """Comment lines, header and rows of a CSV written by vbi."""
    lines = path.read_text().splitlines()
    comments = [line for line in lines if line.startswith("#")]
    data = [line for line in lines if not line.startswith("#")]
    return comments, data[0].split(","), [[float(v) for v in line.split(",")] for line in data[1:]]


def _write_table(path: Path, header: list[str], rows) -> Path:
    path.write_text(",".join(header) + "\n" + "".join(
        ",".join(f"{v:.12g}" if isinstance(v, float) else str(v) for v in row) + "\n"
        for row in rows))
    return path


def test_identify_removes_gravity_with_a_note_unless_kept(run_folder, tmp_path):
    _, header, rows = _columns_of(run_folder / "measurement.csv")
    g = 9.80665
    _write_table(tmp_path / "g.csv", header, [[t, a + g, b + g] for t, a, b in rows])
    common = ["identify", str(tmp_path / "g.csv"), "--vehicle", "halfcar", "--speed", "22",
              "--quiet"]
    assert cli.main([*common, "--out", str(tmp_path / "removed")]) == 0
    # What removal does, independently: the record without gravity and with each channel's
    # mean removed (gravity and the sensor offset go together, docs/cli.md).
    signals = np.array([row[1:] for row in rows])
    centred = signals - signals.mean(axis=0)
    _write_table(tmp_path / "centred.csv", header,
                 [[row[0], *values] for row, values in zip(rows, centred.tolist(), strict=True)])
    assert cli.main(["identify", str(tmp_path / "centred.csv"), "--vehicle", "halfcar",
                     "--speed", "22", "--quiet", "--out", str(tmp_path / "centred")]) == 0
    removed, centred = (json.loads((tmp_path / name / "summary.json").read_text())
                        for name in ("removed", "centred"))
    assert [note.split(":")[0] for note in removed["record_notes"]] == [
        "gravity removed from body1", "gravity removed from body2"]
    # Same input to ~1e-11 (12-digit CSV fields of values near 9.81): the same IRI to 1e-6.
    for axle in (0, 1):
        assert_allclose(removed["axles"][axle]["iri"], centred["axles"][axle]["iri"], rtol=1e-6)
    assert cli.main([*common, "--keep-gravity", "--out", str(tmp_path / "kept")]) == 0
    kept = json.loads((tmp_path / "kept" / "summary.json").read_text())
    assert kept["record_notes"] == []


def test_identify_reads_a_time_column_in_ms(run_folder, tmp_path):
    _, header, rows = _columns_of(run_folder / "measurement.csv")
    _write_table(tmp_path / "ms.csv", header, [[round(1000.0 * t, 6), a, b] for t, a, b in rows])
    assert cli.main(["identify", str(tmp_path / "ms.csv"), "--vehicle", "halfcar", "--speed",
                     "22", "--quiet", "--out", str(tmp_path / "o")]) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert_allclose(summary["fs"], 1000.0, rtol=1e-9)  # never read as a 1 Hz record
    assert "read in ms" in summary["record_notes"][0]


def test_identify_refuses_a_sampling_rate_too_low_for_the_vehicle(run_folder, tmp_path, capsys):
    # 30 Hz < 4 × 10.21 Hz (the half-car's highest frequency).
    assert_main_input_error(["identify", str(run_folder / "measurement.csv"), "--vehicle",
                             "halfcar", "--speed", "22", "--time-unit", "s", "--fs", "30",
                             "--out", str(tmp_path / "o")], capsys, "drop one of them")
    _, header, rows = _columns_of(run_folder / "measurement.csv")
    _write_table(tmp_path / "slow.csv", header[1:], [row[1:] for row in rows[::40]])
    assert_main_input_error(["identify", str(tmp_path / "slow.csv"), "--vehicle", "halfcar",
                             "--speed", "22", "--fs", "25", "--out", str(tmp_path / "o")],
                            capsys, "below 4 × the highest natural frequency", "10.2 Hz")


def test_identify_warns_about_a_spatial_step_too_coarse_for_the_iri(run_folder, tmp_path):
    _, header, rows = _columns_of(run_folder / "measurement.csv")
    _write_table(tmp_path / "coarse.csv", header[1:], [row[1:] for row in rows[::20]])
    # 50 Hz at 20 m/s: 0.4 m steps, coarser than the 0.3 m of ASTM E1926.
    assert cli.main(["identify", str(tmp_path / "coarse.csv"), "--vehicle", "halfcar",
                     "--speed", "20", "--fs", "50", "--quiet", "--out", str(tmp_path / "o")]) == 0
    notes = json.loads((tmp_path / "o" / "summary.json").read_text())["record_notes"]
    assert any("spatial step 0.4 m" in note and "ASTM E1926" in note for note in notes)


def test_a_failing_command_leaves_no_new_file_in_out(run_folder, tmp_path, capsys, monkeypatch):
    # Issue 15: a 5-sample record left six files, so the next run needed --force.
    (tmp_path / "five.csv").write_text("time,body1,body2\n" + "".join(
        f"{k / 1000},{0.1 * k},{-0.1 * k}\n" for k in range(5)))
    out = tmp_path / "out"
    assert cli.main(["identify", str(tmp_path / "five.csv"), "--vehicle", "halfcar", "--speed",
                     "22", "--out", str(out)]) == 2
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging left
    # A failure in the middle of the write stage: the files of an earlier run stay as they
    # were, and none of the new ones appears, --force or not.
    assert cli.main(["profile", str(run_folder.parent / "vbi-output" / "results.npz"),
                     "--quiet", "--out", str(out)]) == 2  # no x, z arrays: nothing written
    assert not out.exists()
    import vbi.cli.identify as identify_command

    assert cli.main(["identify", str(run_folder / "measurement.csv"), "--vehicle", "halfcar",
                     "--speed", "22", "--quiet", "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(identify_command, "lcurve_figure", broken)
    assert cli.main(["identify", str(run_folder / "measurement.csv"), "--vehicle", "halfcar",
                     "--speed", "21", "--quiet", "--force", "--out", str(out)]) == 1
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    capsys.readouterr()


def test_profile_files_in_millimetres_are_refused(tmp_path, capsys):
    profile = vbi.iso8608_profile("C", 120.0, seed=5)
    vbi_io.write_csv(tmp_path / "mm.csv", {"x": profile.x, "z": 1000.0 * profile.z})
    assert_main_input_error(["profile", str(tmp_path / "mm.csv"), "--out", str(tmp_path / "o")],
                            capsys, "look like millimetres")
    vbi_io.write_csv(tmp_path / "xmm.csv", {"x": 1000.0 * profile.x[::25], "z": profile.z[::25]})
    assert_main_input_error(["profile", str(tmp_path / "xmm.csv"), "--out",
                             str(tmp_path / "o")], capsys, "distances are 250 apart")


def test_run_reports_the_bridge_load_effects_at_each_span_middle(tmp_path):
    # vbi run on the two-span bridge: the bridge table comes from the load effects of the
    # crossing (validated against pycba and closed forms in tests/test_load_effects.py); here
    # the summary must be those numbers, at the middle of each span by default.
    out = tmp_path / "out"
    assert cli.main(["run", "--bridge", "span2x20", "--approach", "5", "--quiet",
                     "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    bridge = summary["bridge"]
    assert bridge["positions"] == [10.0, 30.0]
    assert (out / "moment_envelope.png").stat().st_size > 0
    result = vbi.Crossing.from_names("halfcar", "span2x20", approach_length=5.0).run()
    effects = result.load_effects([10.0, 30.0])
    for k, row in enumerate(bridge["effects"]):
        assert_allclose(row["moment_max"], effects.moment[:, k].max(), rtol=1e-12)
        assert_allclose(row["daf_moment"], effects.dynamic_amplification("moment")[k],
                        rtol=1e-12)
        # A crossing at 22 m/s amplifies the static mid-span moment, by less than 1.5 (VBI
        # DAFs of 1.0-1.3 are typical for smooth roads and short spans).
        assert 1.0 <= row["daf_moment"] < 1.5
    assert cli.main(["run", "--bridge", "none", "--approach", "25", "--quiet",
                     "--out", str(tmp_path / "road")]) == 0
    assert json.loads((tmp_path / "road" / "summary.json").read_text())["bridge"] is None


@pytest.mark.parametrize(
    ("spec", "height"),
    [("bump:8:1:0.02", 0.02), ("step:8:0.01", 0.01), ("ramp:5:9:0.03", 0.03),
     ("sine:4:0.005", 0.005), ("flat", 0.0)],  # flat: no force at all, scores n/a
)
def test_run_profile_options_give_the_named_road(tmp_path, spec, height):
    out = tmp_path / "out"
    assert cli.main(["run", "--bridge", "none", "--approach", "20", "--profile", spec,
                     "--tyre-patch", "0", "--quiet", "--out", str(out)]) == 0
    profiles = read_columns(out / "profiles.csv")
    road = profiles["road_height_axle2"]
    # Heights of the road under the rear wheel: the named shape, without the tyre patch. The
    # wheel is sampled every 22 mm, so a 1 m cosine bump's top is missed by at most
    # (2π · 0.011)² / 4 ≈ 1.2e-3 of its height.
    assert_allclose(np.abs(road).max(), height, rtol=2e-3, atol=1e-12)


def test_run_profile_from_a_file_and_bad_specs(tmp_path, capsys):
    x = np.arange(0.0, 40.0, 0.01)
    vbi_io.write_csv(tmp_path / "road.csv", {"x": x, "z": 0.003 * np.sin(x)})
    out = tmp_path / "out"
    assert cli.main(["run", "--bridge", "none", "--approach", "20", "--profile",
                     str(tmp_path / "road.csv"), "--quiet", "--out", str(out)]) == 0
    assert json.loads((out / "summary.json").read_text())["settings"]["profile"].endswith(
        "road.csv")
    for spec, fragment in (("nope", "neither a profile kind"), ("step:10", "takes 2 value"),
                           ("bump:a:1:1", "must be numbers")):
        assert_main_input_error(["run", "--profile", spec, "--out", str(tmp_path / "bad")],
                                capsys, fragment)


def test_identify_takes_the_speed_from_a_speed_or_odometer_column(run_folder, tmp_path):
    # The run's record is at a constant 22 m/s; a 10 Hz speed column and a 5 Hz odometer
    # (empty fields between their samples) must reproduce the --speed identification.
    _, header, rows = _columns_of(run_folder / "measurement.csv")
    table = [[*row, f"{22.0:.1f}" if k % 100 == 0 else "",
              f"{22.0 * row[0]:.6f}" if k % 200 == 0 else ""] for k, row in enumerate(rows)]
    _write_table(tmp_path / "logger.csv", [*header, "v", "odo"], table)
    common = ["identify", str(tmp_path / "logger.csv"), "--vehicle", "halfcar", "--quiet"]
    assert cli.main([*common, "--speed", "22", "--out", str(tmp_path / "speed")]) == 0
    assert cli.main([*common, "--speed-column", "v", "--out", str(tmp_path / "column")]) == 0
    assert cli.main([*common, "--distance-column", "odo", "--out", str(tmp_path / "odo")]) == 0
    reference = read_columns(tmp_path / "speed" / "forces.csv")
    for name in ("column", "odo"):
        summary = json.loads((tmp_path / name / "summary.json").read_text())
        assert_allclose(summary["speed"], 22.0, rtol=1e-6)
        forces = read_columns(tmp_path / name / "forces.csv")
        # Same positions to the 6 decimals of the odometer field (1e-6 m): same profiles.
        assert_allclose(forces["x_axle2"], reference["x_axle2"], atol=1e-5)
        assert_allclose(forces["force_axle1"], reference["force_axle1"], rtol=1e-9)
    # A speed check needs two 20 m stretches; this record's common stretch is 20 m.
    assert cli.main([*common, "--speed", "22", "--correct-speed", "--out",
                     str(tmp_path / "c")]) == 2


def test_identify_takes_the_speed_from_npz_speed_odometer_and_gps_arrays(run_folder, tmp_path):
    # The run's record (22 m/s) as an NPZ: a speed array at the samples (NaN between its
    # 10 Hz values), a 5 Hz odometer with its own times and a 2 Hz GPS track along a
    # meridian (lat/lon with gps_time). Each must reproduce the --speed identification.
    _, header, rows = _columns_of(run_folder / "measurement.csv")
    table = np.array(rows)
    time, signals = table[:, 0], table[:, 1:]
    speed = np.full(time.size, np.nan)
    speed[::100] = 22.0
    odo_time = time[::200]
    gps_time = time[::500]
    from vbi import track

    meridian, _ = track._radii(np.radians(47.0))  # WGS84 M(47°), checked in test_track.py
    lat = 47.0 + np.degrees(22.0 * gps_time / meridian)
    np.savez(tmp_path / "logger.npz", signals=signals, sensors=np.array(header[1:]), time=time,
             v=speed, odo=22.0 * odo_time, odo_time=odo_time, lat=lat,
             lon=np.full(lat.size, 8.5), gps_time=gps_time)
    common = ["identify", str(tmp_path / "logger.npz"), "--vehicle", "halfcar", "--quiet",
              "--no-plots"]
    assert cli.main([*common, "--speed", "22", "--out", str(tmp_path / "speed")]) == 0
    reference = read_columns(tmp_path / "speed" / "forces.csv")
    for name, option in (("v", ["--speed-column", "v"]), ("odo", ["--distance-column", "odo"]),
                         ("gps", ["--gps-columns", "lat", "lon"])):
        assert cli.main([*common, *option, "--out", str(tmp_path / name)]) == 0
        summary = json.loads((tmp_path / name / "summary.json").read_text())
        # Exact speed and odometer values; GPS: a straight track at constant speed is a line
        # the spline fits exactly, and the local plane's error over 25 m is ~(25 m / R)² ~ 1e-11.
        assert_allclose(summary["speed"], 22.0, rtol=1e-6)
        forces = read_columns(tmp_path / name / "forces.csv")
        assert_allclose(forces["x_axle2"], reference["x_axle2"], atol=1e-5)
        assert_allclose(forces["force_axle1"], reference["force_axle1"], rtol=1e-9)
    np.savez(tmp_path / "short.npz", signals=signals, sensors=np.array(header[1:]), time=time,
             odo=22.0 * odo_time)
    assert cli.main([*common[:1], str(tmp_path / "short.npz"), *common[2:],
                     "--distance-column", "odo", "--out", str(tmp_path / "x")]) == 2


def test_identify_reports_the_gps_fit_and_that_two_sensors_cannot_check_the_vehicle(
        run_folder, tmp_path, capsys):
    # The run's record (22 m/s, body1 and body2) with a 1 Hz GPS track along a meridian, 2 m of
    # seeded noise on north: the printed source names the fitted basis, its criterion and the
    # speed's uncertainty; the two accelerometers for two forces cannot check the vehicle.
    from vbi import track

    _, header, rows = _columns_of(run_folder / "measurement.csv")
    meridian, _ = track._radii(np.radians(47.0))  # WGS84 M(47°), checked in test_track.py
    rng = np.random.default_rng(8)
    table = []
    for k, row in enumerate(rows):
        fix = k % 1000 == 0
        north = 22.0 * row[0] + 2.0 * rng.standard_normal()
        table.append([*row, f"{47.0 + np.degrees(north / meridian):.9f}" if fix else "",
                      "8.5" if fix else ""])
    _write_table(tmp_path / "logger.csv", [*header, "lat", "lon"], table)
    common = ["identify", str(tmp_path / "logger.csv"), "--vehicle", "halfcar", "--no-plots"]
    assert cli.main([*common, "--gps-columns", "lat", "lon", "--gps-noise", "2",
                     "--out", str(tmp_path / "gps")]) == 0
    out = capsys.readouterr().out
    assert "polynomial of degree 1 by BIC, noise 2 m given; mean speed ±" in out
    assert "vehicle check: 2 accelerometer(s) (2 independent) for 2 axle force(s)" in out
    summary = json.loads((tmp_path / "gps" / "summary.json").read_text())
    assert summary["vehicle_check"]["fits"] is None
    # A line through the 2 fixes of the 25 m record (1 s apart): its slope's error is
    # √2 σ / 1 s = 2.8 m/s; 3 of it.
    assert abs(summary["speed"] - 22.0) < 3 * 2.8
    assert cli.main([*common, "--speed", "22", "--gps-noise", "2", "--out",
                     str(tmp_path / "x")]) == 2
    assert "--gps-noise SIGMA is the noise of --gps-columns" in capsys.readouterr().err


def test_identified_profiles_state_their_reference_and_warn_about_drift(run_folder, tmp_path):
    common = ["identify", str(run_folder / "measurement.csv"), "--vehicle", "halfcar",
              "--speed", "22", "--quiet"]
    assert cli.main([*common, "--out", str(tmp_path / "raw")]) == 0
    assert cli.main([*common, "--drift-correction", "5", "24", "--out",
                     str(tmp_path / "fixed")]) == 0
    comments, _, _ = _columns_of(tmp_path / "raw" / "profile_axle1.csv")
    assert any(line.startswith("# reference: raw") for line in comments)
    comments, _, _ = _columns_of(tmp_path / "fixed" / "profile_axle1.csv")
    assert "# reference: drift corrected: relative to its chord between x = 5 and 24 m" in comments
    raw, fixed = (json.loads((tmp_path / name / "summary.json").read_text())
                  for name in ("raw", "fixed"))
    # The drift of a raw identified profile, independently: the rise of its least-squares
    # line, against the rms about that line.
    profile = vbi_io.read_profile(tmp_path / "raw" / "profile_axle2.csv")
    line = np.polyval(np.polyfit(profile.x, profile.z, 1), profile.x)
    rise, rms = abs(line[-1] - line[0]), np.sqrt(np.mean((profile.z - line) ** 2))
    assert (raw["axles"][1]["drift"] is not None) == (rise > rms)
    assert f"{rise:.3g} m" in raw["axles"][1]["drift"]
    assert fixed["axles"][1]["drift"] is None


def test_identify_reports_the_approach_and_the_bridge_separately(run_folder, tmp_path):
    assert cli.main(["identify", str(run_folder / "measurement.csv"), "--vehicle", "halfcar",
                     "--speed", "22", "--quiet", "--bridge-start", "12", "--bridge-end", "24",
                     "--out", str(tmp_path / "o")]) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    profile = vbi_io.read_profile(tmp_path / "o" / "profile_axle2.csv")
    parts = summary["axles"][1]["parts"]
    # Recomputed from the written profile (12 significant digits): the same IRI to 1e-9.
    assert_allclose(parts["approach"]["iri"], vbi.iri(profile.segment(profile.start, 12.0)),
                    rtol=1e-9)
    assert_allclose(parts["bridge"]["range"], [12.0, 24.0], atol=0.03)  # within one 0.022 m step
    assert_allclose(parts["bridge"]["iri"], vbi.iri(profile.segment(12.0, 24.0)), rtol=1e-9)
    assert cli.main(["identify", str(run_folder / "measurement.csv"), "--vehicle", "halfcar",
                     "--speed", "22", "--bridge-start", "12", "--out", str(tmp_path / "p")]) == 2


@pytest.mark.parametrize("raw", [False, True])
def test_profile_plots_show_the_detrended_profile_unless_raw(tmp_path, monkeypatch, raw):
    import vbi.plotting

    drawn = []
    original = vbi.plotting.plot_profiles

    def spy(profiles, *args, **kwargs):
        drawn.extend(profiles)
        return original(profiles, *args, **kwargs)

    monkeypatch.setattr(vbi.plotting, "plot_profiles", spy)
    profile = vbi.iso8608_profile("C", 60.0, seed=5)
    vbi_io.write_csv(tmp_path / "road.csv", {"x": profile.x, "z": profile.z + 0.01 * profile.x})
    assert cli.main(["profile", str(tmp_path / "road.csv"), "--quiet", "--out",
                     str(tmp_path / "o"), *(["--raw"] if raw else [])]) == 0
    read = vbi_io.read_profile(tmp_path / "road.csv")
    expected = read if raw else read.drift_corrected()
    assert_allclose(drawn[0].z, expected.z, atol=1e-15)


def test_building_the_command_line_imports_no_heavy_scipy_module():
    # Issue 18: every `vbi` command builds the whole parser; the drive-by command's modules
    # once pulled in scipy.stats and scipy.signal (about 3 s) for every command.
    code = ("import sys; from vbi.cli import build_parser; build_parser(); "
            "print(sorted(m for m in ('scipy.stats', 'scipy.signal', 'scipy.special', 'matplotlib') "
            "if m in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True)
    assert result.stdout.strip() == "[]"


def test_a_command_imports_no_other_command_and_the_package_no_numpy():
    # Issue 18: `vbi run` imported every command's modules (vbi.study, vbi.driveby, ...), and
    # vbi.cli loaded numpy before main() could choose the BLAS threads.
    code = ("import sys; import vbi.cli; bare = 'numpy' in sys.modules; "
            "vbi.cli.build_parser('run'); "
            "print(bare, sorted(m for m in ('vbi.cli.batch', 'vbi.cli.identify', 'vbi.cli.study', "
            "'vbi.cli.driveby', 'vbi.cli.profile', 'vbi.study', 'vbi.driveby') "
            "if m in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True)
    assert result.stdout.strip() == "False []"


def test_every_command_of_the_table_is_in_the_whole_parser():
    # vbi.cli.COMMANDS is the one list of commands: `vbi --help` (the whole parser) shows them
    # all, in its order, and each builds alone with the same options.
    whole = cli.build_parser()
    choices = next(action for action in whole._actions
                   if isinstance(action, argparse._SubParsersAction)).choices
    assert list(choices) == list(cli.COMMANDS)
    for name in cli.COMMANDS:
        alone = next(action for action in cli.build_parser(name)._actions
                     if isinstance(action, argparse._SubParsersAction)).choices
        assert list(alone) == [name]
        assert alone[name].format_help() == choices[name].format_help()


@pytest.mark.parametrize(("environment", "expected"), [
    ({}, "True 1 1 1"),  # nothing set: one thread
    ({"OMP_NUM_THREADS": "3"}, "False None 3 None"),  # the user's own choice is kept
    ({"OPENBLAS_NUM_THREADS": "2"}, "False 2 None None"),
])
def test_the_command_gives_blas_one_thread_unless_the_user_chose(environment, expected):
    code = ("import os; from vbi.cli import BLAS_THREAD_VARIABLES, one_blas_thread; "
            "done = one_blas_thread(); "
            "print(done, *(os.environ.get(name) for name in BLAS_THREAD_VARIABLES))")
    clean = {k: v for k, v in os.environ.items() if k not in cli.BLAS_THREAD_VARIABLES}
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True, env={**clean, **environment})
    assert result.stdout.strip() == expected


def test_blas_threads_are_not_touched_once_numpy_is_loaded(monkeypatch):
    # Too late to matter (the library read its variables when loaded): leave them alone.
    for name in cli.BLAS_THREAD_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    assert cli.one_blas_thread() is False
    assert not any(name in os.environ for name in cli.BLAS_THREAD_VARIABLES)


def test_run_with_traffic_measures_the_chosen_vehicle(tmp_path, capsys):
    # A truck crossing the other way on the same track ([[traffic]] of the scenario file):
    # --measured 0 identifies the half-car, --measured 1 the truck (3 axles, its own sensors).
    (tmp_path / "s.toml").write_text(
        'bridge = "span15"\napproach = 15.0\n\n[[traffic]]\nvehicle = "truck3"\n'
        'start = 40.0\ndirection = -1\nspeed = 20.0\n'
        'sensors = ["body1", "body2", "body3", "axle1"]\n')
    summaries = []
    for measured in ("0", "1"):
        out = tmp_path / f"out{measured}"
        code = cli.main(["run", "--scenario", str(tmp_path / "s.toml"), "--measured", measured,
                         "--no-plots", "--quiet", "--out", str(out)])
        assert code == 0, capsys.readouterr().err
        summaries.append(json.loads((out / "summary.json").read_text()))
    assert [len(summary["axles"]) for summary in summaries] == [2, 3]
    assert summaries[1]["settings"]["traffic"][0]["vehicle"] == "truck3"
    header = next(line for line in (tmp_path / "out1" / "measurement.csv").read_text()
                  .splitlines() if not line.startswith("#"))
    assert "axle1" in header and "body3" in header
    assert all(axle["force_rmse_percent"] < 25.0 for axle in summaries[0]["axles"])


def test_run_measured_beyond_the_traffic_is_refused(tmp_path, capsys):
    assert_main_input_error(["run", "--measured", "1", "--out", str(tmp_path / "out")], capsys,
                            "--measured 1", "0 traffic vehicle")
