"""ERD files: a hand-written file in the published layout, bit-exact round trip, bad headers."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import vbi
from vbi.erd import read_erd, write_erd
from vbi.errors import ParameterError
from vbi.profile_files import read_tracks

# The header layout of a published LTPP profile file (vbi.erd's module notes), with a short
# data block of our own: 3 channels, 5 samples, 25 mm interval, heights in mm.
LTPP_LAYOUT = """\
ERDFILEV2.00
      3,      5,     -1,      1,      5,       0.0250,     -1,
TITLE   LTPP SPS Section 06B410SF: Run 1
UNITSNAMmm      mm      mm
XUNITS  m
DATE    11/Apr/1997

END
 0.0 0.0 0.0
 0.5 -0.25 1.0
 1.5 -0.5 2.0
 2.0 -1.0 2.5
 1.0 -0.75 3.0
"""


def test_hand_written_file_in_the_published_layout_is_read(tmp_path):
    path = tmp_path / "ltpp.erd"
    path.write_text(LTPP_LAYOUT)
    data = read_erd(path)
    assert len(data.profiles) == 3
    assert data.title == "LTPP SPS Section 06B410SF: Run 1"
    assert data.keywords["DATE"].strip() == "11/Apr/1997"
    assert data.format_fields == ("3", "5", "-1", "1", "5", "0.0250", "-1")
    for profile in data.profiles:
        assert_allclose(profile.x, 0.025 * np.arange(5), rtol=0.0, atol=1e-15)
    # mm -> m: the heights of the data block divided by 1000.
    assert_allclose(data.profiles[0].z, [0.0, 0.5e-3, 1.5e-3, 2.0e-3, 1.0e-3], rtol=1e-15)
    assert_allclose(data.profiles[2].z, [0.0, 1e-3, 2e-3, 2.5e-3, 3e-3], rtol=1e-15)
    # A start coordinate is the caller's (the header carries none).
    assert read_erd(path, start=100.0).profiles[1].start == 100.0


def test_round_trip_is_bit_exact(tmp_path):
    x = 0.05 * np.arange(2401)
    left = vbi.Profile(x, vbi.iso8608_profile("C", 120.0, seed=1, spacing=0.05,
                                              band=(0.01, 5.0)).z, name="left")
    right = vbi.Profile(x, vbi.iso8608_profile("C", 120.0, seed=2, spacing=0.05,
                                               band=(0.01, 5.0)).z, name="right")
    path = tmp_path / "tracks.erd"
    write_erd(path, [left, right], title="two tracks")
    data = read_erd(path)
    assert [p.name for p in data.profiles] == ["left", "right"]
    assert data.title == "two tracks"
    for written, read in zip((left, right), data.profiles, strict=True):
        # 17 significant digits in metres: every float64 reads back to itself.
        assert_array_equal(read.z, written.z)
        assert_array_equal(read.x, written.x)
    # Through the generic reader, and in other units: heights within rounding of the unit
    # conversion (one multiply and one divide by the unit's factor: 2 ulp).
    write_erd(tmp_path / "mm.erd", [left, right], units="mm", x_units="ft")
    tracks = read_tracks(tmp_path / "mm.erd")
    assert_allclose(tracks[0].z, left.z, rtol=5e-16, atol=1e-18)
    assert_allclose(tracks[1].x, right.x, rtol=1e-15, atol=1e-15)
    with pytest.raises(ParameterError, match="exists"):
        write_erd(path, [left, right])


def test_written_header_follows_the_published_layout(tmp_path):
    x = 0.25 * np.arange(50)
    path = tmp_path / "one.erd"
    write_erd(path, [vbi.Profile(x, np.zeros(50), name="left")], units="mm")
    lines = path.read_text().splitlines()
    assert lines[0] == "ERDFILEV2.00"
    fields = [item.strip() for item in lines[1].split(",")]
    assert fields[:2] == ["1", "50"] and float(fields[5]) == 0.25
    assert lines[lines.index("END") - 2].startswith("UNITSNAMmm")
    assert len(lines) == lines.index("END") + 1 + 50


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace("ERDFILEV2.00", "PROFILE"), "not an ERD header"),
        (lambda t: t.replace("      3,      5,", "three,five,"), "not an ERD format line"),
        (lambda t: t.replace("      5,       0.0250", "      5,       -0.025"),
         "interval > 0"),
        (lambda t: t.replace("END\n", ""), "no END line"),
        (lambda t: t.replace("UNITSNAMmm      mm      mm\n", ""), "no UNITSNAM keyword"),
        (lambda t: t.replace("XUNITS  m\n", ""), "no XUNITS keyword"),
        (lambda t: t.replace("UNITSNAMmm      mm      mm", "UNITSNAMmm      mm"),
         "UNITSNAM lists 2 value"),
        (lambda t: t.replace("UNITSNAMmm      mm      mm", "UNITSNAMmm      mm      furlong"),
         "must be one of m, mm, in, ft; got 'furlong'"),
        (lambda t: t.replace(" 1.0 -0.75 3.0\n", ""), "4 row\\(s\\) but line 2 declares 5"),
        (lambda t: t + " 1.0 -0.75 3.0\n", "6 row\\(s\\) but line 2 declares 5"),
        (lambda t: t.replace(" 0.5 -0.25 1.0", " 0.5 -0.25"), "line 10: 2 value\\(s\\)"),
        (lambda t: t.replace(" 0.5 -0.25 1.0", " 0.5 abc 1.0"), "line 10, channel 2"),
    ],
)
def test_malformed_headers_and_data_are_rejected(tmp_path, edit, message):
    path = tmp_path / "bad.erd"
    path.write_text(edit(LTPP_LAYOUT))
    with pytest.raises(ParameterError, match=message):
        read_erd(path)


def test_units_from_the_caller_and_conflicts(tmp_path):
    path = tmp_path / "nounits.erd"
    path.write_text(LTPP_LAYOUT.replace("UNITSNAMmm      mm      mm\n", ""))
    data = read_erd(path, units="in")
    assert_allclose(data.profiles[0].z[1], 0.5 * 0.0254, rtol=1e-15)
    with pytest.raises(ParameterError, match="declares distance in 'm'"):
        read_erd(tmp_path / "nounits.erd", units="in", x_units="ft")
    with pytest.raises(ParameterError, match="units must be one of"):
        read_erd(path, units="yards")


def test_binary_data_are_reported(tmp_path):
    path = tmp_path / "binary.erd"
    path.write_text(LTPP_LAYOUT.split("END\n")[0] + "END\n")
    (tmp_path / "binary.erd.bin").write_bytes(b"\x00" * 60)
    with pytest.raises(ParameterError, match="binary ERD data are not supported"):
        read_erd(path)


# ------------------------------------------------------------------- multi-column CSV files
def test_csv_with_several_tracks_and_declared_units(tmp_path):
    path = tmp_path / "tracks.csv"
    path.write_text("x [ft],left [mm],right (in)\n0,1,0.5\n1,2,1.0\n2,3,1.5\n")
    left, right = read_tracks(path)
    assert (left.name, right.name) == ("left", "right")
    assert_allclose(left.x, [0.0, 0.3048, 0.6096], rtol=1e-15)  # international foot
    assert_allclose(left.z, [1e-3, 2e-3, 3e-3], rtol=1e-15)
    assert_allclose(right.z, [0.0127, 0.0254, 0.0381], rtol=1e-15)
    (only,) = read_tracks(path, tracks=["right"])
    assert only.name == "tracks"  # a single track is named after the file


def test_csv_units_by_option_and_conflicts(tmp_path):
    path = tmp_path / "plain.csv"
    path.write_text("x,left,right\n0,1,2\n10,3,4\n20,5,6\n")
    left, right = read_tracks(path, units="mm", x_units="m")
    assert_allclose(right.z, [2e-3, 4e-3, 6e-3], rtol=1e-15)
    declared = tmp_path / "declared.csv"
    declared.write_text("x,left [mm]\n0,1\n1,2\n")
    with pytest.raises(ParameterError, match="declares 'mm' but units 'in'"):
        read_tracks(declared, units="in")
    with pytest.raises(ParameterError, match="units must be one of m, mm, in, ft; got 'cm'"):
        read_tracks(path, units="cm")
    with pytest.raises(ParameterError, match="no column 'middle'"):
        read_tracks(path, tracks=["middle"])
    odd = tmp_path / "odd.csv"
    odd.write_text("x,left [furlong]\n0,1\n1,2\n")
    with pytest.raises(ParameterError, match="'furlong'"):
        read_tracks(odd)
