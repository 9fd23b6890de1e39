from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from perception.errors import InputFileError, OptionError
from perception.fixations.program import read_fixations, read_labelled_fixations
from perception.geometry.table import parse_table

TABLE = parse_table(0.6, None)


def write(tmp_path: Path, text: str, name: str = "fix.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_reads_drops_nan_and_off_table_and_ignores_extra_columns(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "t,x,y,confidence,label\n0.0,0.1,0.1,0.9,0\n0.1,nan,0.1,0.1,0\n0.2,,,0,-5\n0.3,0.9,0.0,1,-4\n0.4,0.1,0.12,1,0\n",
    )
    program, labels = read_labelled_fixations(path, TABLE)
    assert program.t_s.tolist() == [0.0, 0.4]
    assert program.table_xy_m.shape == (2, 2)
    assert (program.n_rows, program.n_missing, program.n_off_table) == (5, 2, 1)
    assert labels is not None and labels.tolist() == [0, 0]


def test_rect_table(tmp_path: Path) -> None:
    table = parse_table(None, "0,0,0.76,0.38")
    assert table.d_max_m == pytest.approx(np.hypot(0.76, 0.38))
    path = write(tmp_path, "t,x,y\n0,0.1,0.1\n1,0.8,0.1\n2,0.7,0.3\n")
    assert len(read_fixations(path, table)) == 2


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", r"fix\.csv: fixation file is empty"),
        ("t,x,y\n", r"fix\.csv: fixation file has a header but no samples"),
        (
            "time,x\n0,1\n",
            r"fix\.csv: missing columns t, y \(header is 'time,x'; expected t,x,y: seconds, metres\)",
        ),
        ("t,x,y\n0,nan,nan\n1,,\n", r"fix\.csv: all 2 samples are missing \(NaN\)"),
        (
            "t,x,y\n0,0.1,0.1\n1,0.1,0.1\n0.5,0.1,0.1\n",
            r"fix\.csv: timestamps not increasing at row 4 \(t=0\.5 after 1 at row 3\); samples are not reordered: sort the file by t",
        ),
        (
            "t,x,y\n0,0.1,0.1\n0.1,0.1,0.1\n0.1,0.1,0.1\n",
            r"fix\.csv: duplicate timestamp t=0\.1 at rows 3 and 4; each sample needs its own time",
        ),
        (
            "t,x,y\n1700000000000000000,0.1,0.1\n1700000000005000000,0.1,0.1\n1700000000010000000,0.1,0.1\n",
            r"fix\.csv: timestamps look like nanoseconds \(median step \S+\); t must be in seconds",
        ),
        ("t,x,y\n0,0.1,0.1\n0.1,abc,0.1\n", r"fix\.csv: row 3: 'abc' is not a number"),
        (
            "t,x,y\n0,12.0,30.0\n0.1,13.0,31.0\n0.2,12.5,30.5\n",
            r"fix\.csv: coordinates look like the wrong unit: median distance from the table centre is \S+ but the table \(table_radius_m= 0\.6\) spans 1\.2 m",
        ),
        ("t,x,y\n0,640,480\n0.1,641,480\n", r"wrong unit"),
        (
            "t,x,y\n0,0.1,0.1\n16,0.1,0.1\n33,0.1,0.1\n",
            r"fix\.csv: timestamps look like milliseconds \(median step 16\.5\); t must be in seconds",
        ),
        (
            "t,x,y\n0,0.7,0.0\n0.1,0.0,0.9\n",
            r"fix\.csv: none of the 2 samples lies on the table \(table_radius_m= 0\.6\)",
        ),
        (
            "t,x,y,duration\n0,0.1,0.1,0\n16,0.1,0.1,0\n33,0.1,0.1,0\n",
            r"fix\.csv: timestamps look like milliseconds \(median step 16\.5\)",
        ),
        (
            "t,x,y,duration\n0,0.1,0.1,700\n1100,0.1,0.1,900\n2300,0.1,0.1,1500\n",
            r"fix\.csv: fixation durations look like milliseconds \(median 900\); duration and t must be in seconds",
        ),
    ],
    ids=[
        "empty",
        "header-only",
        "missing-columns",
        "all-nan",
        "unsorted",
        "duplicate",
        "nanoseconds",
        "not-a-number",
        "centimetres",
        "pixels",
        "milliseconds",
        "off-table",
        "milliseconds-samples-with-durations",
        "milliseconds-fixations",
    ],
)
def test_bad_files_name_the_file_and_problem(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(InputFileError, match=message):
        read_fixations(write(tmp_path, text), TABLE)


def test_one_row_per_fixation_reads_with_long_fixations(tmp_path: Path) -> None:
    # a vendor's fixations, a second and more apart: seconds, not milliseconds
    rows = "".join(f"{1.3 * i:.3f},0.1,0.0{i % 9 + 1},1.100\n" for i in range(12))
    program = read_fixations(write(tmp_path, "t,x,y,duration\n" + rows), TABLE)
    assert len(program) == 12
    assert program.t_s[-1] == pytest.approx(14.3)


def test_a_demo_folder_is_read_from_its_fixation_file(tmp_path: Path) -> None:
    demo = tmp_path / "demo"
    demo.mkdir()
    write(demo, "t,x,y\n0,0.1,0.1\n0.1,0.1,0.2\n", name="fixations.csv")
    assert len(read_fixations(demo, TABLE)) == 2
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputFileError, match=r"empty: a folder without fixations\.csv: give"):
        read_fixations(tmp_path / "empty", TABLE)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match=r"nope\.csv: fixation file not found"):
        read_fixations(tmp_path / "nope.csv", TABLE)


@pytest.mark.parametrize(
    ("radius", "rect", "message"),
    [
        (None, None, "no table outline: give table="),
        (0.5, "0,0,1,1", "two table outlines: give only one, table="),
        (-1.0, None, "table_radius_m= must be a positive number of metres, got -1.0"),
        (None, "0,0,1", "table_rect= must be four numbers XMIN,YMIN,XMAX,YMAX, got '0,0,1'"),
        (None, "1,0,0,1", "table_rect= needs XMIN < XMAX and YMIN < YMAX"),
        (None, "a,b,c,d", "table_rect= must be four numbers"),
    ],
)
def test_table_options(radius: float | None, rect: str | None, message: str) -> None:
    with pytest.raises(OptionError, match=message):
        parse_table(radius, rect)


def test_atomic_writes_get_the_usual_permissions(tmp_path: Path) -> None:
    import os
    import stat

    from perception.io.output_files import atomic_write_text

    mask = os.umask(0o022)
    try:
        new = tmp_path / "out" / "new.json"
        atomic_write_text(new, "{}")
        assert stat.S_IMODE(new.stat().st_mode) == 0o644  # not the temporary file's 0600
        assert new.read_text() == "{}"
        kept = tmp_path / "kept.json"
        kept.write_text("old")
        kept.chmod(0o640)
        atomic_write_text(kept, "new")
        assert stat.S_IMODE(kept.stat().st_mode) == 0o640 and kept.read_text() == "new"
        assert sorted(p.name for p in tmp_path.iterdir()) == ["kept.json", "out"]
    finally:
        os.umask(mask)


def test_a_scene_camera_import_says_how_to_map_it_onto_the_table(tmp_path: Path) -> None:
    (tmp_path / "gaze_camera.csv").write_text("t,u,v\n0.0,100.0,200.0\n")
    for path in (tmp_path / "fixations.csv", tmp_path):
        with pytest.raises(InputFileError) as err:
            read_fixations(path, TABLE)
        line = str(err.value)
        assert line.startswith(f"{path}: fixation file not found: ")
        assert "gaze_camera.csv" in line and "markers= MARKERS.toml" in line and "surface" in line
        assert err.value.render("--markers").endswith(
            "import the recording again with --markers MARKERS.toml (the tags on the table) "
            "to map it onto the table, or import the vendor's surface export (the "
            "neon-surface or pupil-surface importer)"
        )
    # any other missing file: as before
    with pytest.raises(InputFileError, match=r"other\.csv: fixation file not found$"):
        read_fixations(tmp_path / "sub" / "other.csv", TABLE)
