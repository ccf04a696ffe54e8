"""``vbi profile`` on wheel tracks: tables against the library, the HTML report, bad input."""

from __future__ import annotations

import base64
import binascii
import io as bytes_io
import json
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import vbi
from vbi import cli
from vbi import io as vbi_io
from vbi.erd import write_erd
from vbi.metrics.ride import continuous_iri, hri, interval_iri, mri
from vbi.profile_files import read_tracks

SPACING = 0.05  # [m]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: Elements without an end tag in HTML.
VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source",
        "track", "wbr"}


def two_tracks(length: float = 200.0) -> tuple[vbi.Profile, vbi.Profile]:
    left = vbi.iso8608_profile("C", length, seed=1, spacing=SPACING, band=(0.01, 5.0))
    right = vbi.iso8608_profile("C", length, seed=2, spacing=SPACING, band=(0.01, 5.0))
    return vbi.Profile(left.x, left.z, name="left"), vbi.Profile(right.x, right.z, name="right")


def read_columns(path: Path) -> dict[str, np.ndarray]:
    lines = [line for line in path.read_text().splitlines() if not line.startswith("#")]
    names = lines[0].split(",")
    values = np.array([[float(field) for field in line.split(",")] for line in lines[1:]])
    return {name: values[:, k] for k, name in enumerate(names)}


def run(args: list[str], capsys) -> tuple[int, str, str]:
    try:
        status = cli.main(args)
    except SystemExit as exit_:
        status = exit_.code
    captured = capsys.readouterr()
    return status, captured.out, captured.err


class StrictHTML(HTMLParser):
    """Checks that every non-void element is closed in order and collects the images."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.images: list[str] = []
        self.seen: set[str] = set()
        self.errors: list[str] = []
        self.doctype = None

    def handle_decl(self, decl):
        self.doctype = decl

    def handle_starttag(self, tag, attrs):
        self.seen.add(tag)
        if tag == "img":
            self.images.append(dict(attrs).get("src", ""))
        if tag not in VOID:
            self.stack.append(tag)

    def handle_startendtag(self, tag, attrs):
        self.handle_starttag(tag, attrs)
        if tag not in VOID:
            self.stack.pop()

    def handle_endtag(self, tag):
        if tag in VOID:
            self.errors.append(f"end tag of void element {tag}")
        elif not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.stack[-1] if self.stack else 'nothing'}")
        else:
            self.stack.pop()


@pytest.fixture(scope="module")
def report_run(tmp_path_factory):
    """One ``vbi profile --report`` run on a generated two-track CSV in mm (shared, ~5 s)."""
    folder = tmp_path_factory.mktemp("report")
    left, right = two_tracks()
    vbi_io.write_csv(folder / "tracks.csv", {"x": left.x, "left [mm]": 1e3 * left.z,
                                             "right [mm]": 1e3 * right.z})
    status = cli.main(["profile", str(folder / "tracks.csv"), "--threshold", "11",
                       "--offset", "5", "--chainage", "1000", "--report", "-q",
                       "--out", str(folder / "out")])
    assert status == 0
    return folder


def test_report_is_valid_html_whose_images_decode(report_run):
    import matplotlib.image

    text = (report_run / "out" / "report.html").read_text(encoding="utf-8")
    parser = StrictHTML()
    parser.feed(text)
    parser.close()
    assert parser.doctype is not None and parser.doctype.lower() == "doctype html"
    assert not parser.errors and not parser.stack, (parser.errors, parser.stack)
    assert {"html", "head", "title", "body", "table", "img"} <= parser.seen
    # profiles, two continuous IRIs (7.62 and 160.9 m), PSD: four embedded PNGs, no links.
    assert len(parser.images) == 4
    for src in parser.images:
        prefix = "data:image/png;base64,"
        assert src.startswith(prefix)
        try:
            data = base64.b64decode(src[len(prefix):], validate=True)
        except binascii.Error as exc:  # pragma: no cover - the assertion's message
            pytest.fail(f"image is not valid base64: {exc}")
        assert data.startswith(PNG_SIGNATURE)
        pixels = matplotlib.image.imread(bytes_io.BytesIO(data), format="png")
        assert pixels.ndim == 3 and min(pixels.shape[:2]) > 100
    assert "http://" not in text and "https://" not in text  # self-contained
    for heading in ("Ride statistics", "interval", "Continuous IRI over 7.62 m",
                    "Localized roughness", "ISO 8608"):
        assert heading in text


def test_tables_equal_the_library_on_the_tracks_read(report_run):
    out = report_run / "out"
    left, right = read_tracks(report_run / "tracks.csv")
    summary = json.loads((out / "summary.json").read_text())
    # The input CSV holds 12 significant digits of the heights in mm and the output CSVs 12
    # digits of the IRIs: agreement to 1e-10 relative (the golden car averages the rounding).
    assert_allclose(summary["ride"]["hri"], hri(left, right), rtol=1e-12)
    assert_allclose(summary["ride"]["mri"], mri(left, right), rtol=1e-12)
    intervals = read_columns(out / "iri_segments.csv")
    expected = interval_iri(left, 10.0, offset=5.0, chainage=1000.0)
    assert_allclose(intervals["start"], expected.starts)
    assert_allclose(intervals["iri_left"], expected.values, rtol=1e-10)
    average = vbi.Profile(left.x, 0.5 * (left.z + right.z))
    assert_allclose(intervals["hri"], interval_iri(average, 10.0, offset=5.0).values,
                    rtol=1e-10)
    continuous = read_columns(out / "continuous_iri_7.62m.csv")
    assert_allclose(continuous["iri_right"], continuous_iri(right, 7.62).values, rtol=1e-10)
    stretches = (out / "localized_roughness.csv").read_text().splitlines()
    counted = sum(1 for line in stretches if line.startswith(("left,", "right,")))
    assert counted == sum(len(x) for x in summary["localized_roughness"])


def test_iri_in_inches_per_mile_and_erd_input(tmp_path, capsys):
    left, right = two_tracks(60.0)
    write_erd(tmp_path / "tracks.erd", [left, right], units="mm")
    status, out, err = run(["profile", str(tmp_path / "tracks.erd"), "--iri-units", "in/mi",
                            "--base-length", "7.62", "--out", str(tmp_path / "o")], capsys)
    assert status == 0, err
    assert "in/mi" in out and "HRI" in out
    intervals = read_columns(tmp_path / "o" / "iri_segments.csv")
    # 1 m/km = 63.36 in/mi exactly (SPEC §13); the CSV holds 12 significant digits (half a
    # unit in the 12th digit is up to 5e-12 relative).
    assert_allclose(intervals["iri_left"], 63.36 * vbi.iri_segments(left, 10.0).values,
                    rtol=5e-12)


def test_single_track_file_keeps_its_outputs(tmp_path, capsys):
    profile = vbi.iso8608_profile("B", 40.0, seed=3)
    vbi_io.write_csv(tmp_path / "road.csv", {"x": profile.x, "z": profile.z})
    status, out, err = run(["profile", str(tmp_path / "road.csv"), "--base-length", "20",
                            "--out", str(tmp_path / "o")], capsys)
    assert status == 0, err
    columns = read_columns(tmp_path / "o" / "iri_segments.csv")
    assert set(columns) == {"start", "end", "iri"}
    assert "MRI" not in out


@pytest.mark.parametrize(
    ("extra", "fragments"),
    [
        (["--units", "cm"], ("--units", "'cm'")),
        (["--threshold", "0"], ("--threshold", "> 0")),
        (["--threshold", "-1"], ("--threshold", "> 0")),
        (["--base-length", "0.1"], ("--base-length must be at least 0.25 m",)),
        (["--segment-length", "0.2"], ("--segment-length must be at least 0.25 m",)),
        (["--iri-units", "mm/m"], ("--iri-units",)),
        (["--z-column", "middle"], ("no column 'middle'",)),
    ],
)
def test_bad_input_is_one_line_with_exit_status_2(tmp_path, capsys, extra, fragments):
    left, right = two_tracks(30.0)
    vbi_io.write_csv(tmp_path / "t.csv", {"x": left.x, "left": left.z, "right": right.z})
    status, _, err = run(["profile", str(tmp_path / "t.csv"), "-q", *extra,
                          "--out", str(tmp_path / "o")], capsys)
    assert status == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


def test_compare_reports_raw_and_band_rmse(tmp_path, capsys):
    left, right = two_tracks(100.0)
    vbi_io.write_csv(tmp_path / "true.csv", {"x": left.x, "left": left.z, "right": right.z})
    offset = 0.001 * np.sin(2 * np.pi * left.x / 4.0)  # a 4 m error of 1 mm, inside the band
    vbi_io.write_csv(tmp_path / "est.csv", {"x": left.x, "left": left.z + offset,
                                            "right": right.z + offset})
    status, out, err = run(["profile", str(tmp_path / "est.csv"), "--compare",
                            str(tmp_path / "true.csv"), "--base-length", "7.62",
                            "--out", str(tmp_path / "o")], capsys)
    assert status == 0, err
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    for entry in summary["comparison"]:
        # RMSE of a 1 mm sine: 0.707 mm (25 whole periods in 100 m, to the CSV's digits);
        # the band-pass keeps it (4 m is well inside 0.5-50 m) up to the edge transients.
        assert entry["rmse"] == pytest.approx(1e-3 / np.sqrt(2.0), rel=1e-3)
        assert entry["band_rmse"] == pytest.approx(1e-3 / np.sqrt(2.0), rel=0.03)
    vbi_io.write_csv(tmp_path / "one.csv", {"x": left.x, "left": left.z})
    status, _, err = run(["profile", str(tmp_path / "est.csv"), "--compare",
                          str(tmp_path / "one.csv"), "--out", str(tmp_path / "o2")], capsys)
    assert status == 2 and "has 1 track(s)" in err, err


def test_plot_continuous_iri_draws_curves_threshold_and_stretches():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vbi.metrics.ride import localized_roughness
    from vbi.plotting import plot_continuous_iri

    left, right = two_tracks(60.0)
    found = localized_roughness(left, 7.62, 9.0)
    curves = [found.continuous, continuous_iri(right, 7.62)]
    figure, ax = plt.subplots()
    assert plot_continuous_iri(curves, labels=["left", "right"], threshold=9.0,
                               stretches=found.stretches, iri_units="in/mi", ax=ax) is ax
    lines = ax.get_lines()
    assert_allclose(lines[0].get_ydata(), 63.36 * found.continuous.values)  # in/mi
    assert_allclose(lines[0].get_xdata(), found.continuous.centres)
    assert_allclose(lines[-1].get_ydata(), [63.36 * 9.0] * 2)  # the threshold
    assert len(ax.patches) == len(found.stretches) > 0
    with pytest.raises(TypeError, match="ContinuousIRI"):
        plot_continuous_iri([left], ax=ax)
    plt.close(figure)
