"""The ``vbi`` command end to end (subprocesses on short crossings) and its error handling."""

from __future__ import annotations

import io as text_io
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import vbi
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


def assert_main_input_error(args: list[str], capsys, *fragments: str) -> None:
    """In-process variant of :func:`assert_input_error` (for errors found before any work)."""
    try:
        status = cli.main(args)
    except SystemExit as exit_:  # argparse's own usage errors
        status = exit_.code
    error = capsys.readouterr().err
    assert status == 2, error
    lines = error.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in error, error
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
        ('speed = -1.0\n', ("speed", "> 0")),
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
        (["run", "--speed", "-3"], ("--speed", "> 0", "'-3'")),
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
