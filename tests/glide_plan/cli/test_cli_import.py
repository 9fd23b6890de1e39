from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from glide_plan.cli.app import app
from perception.fixations.program import read_fixations
from perception.geometry.table import parse_table

REC = Path(__file__).resolve().parents[2] / "data" / "recordings"

#: command, fixture, extra options, files written
GOOD = [
    (
        "pupil-surface",
        "pupil-surface",
        ["--surface-size", "0.5,0.5"],
        ["fixations.csv", "recording.json"],
    ),
    (
        "neon-surface",
        "neon-surface",
        ["--surface-size", "0.6,0.4", "--fixations", "vendor"],
        ["fixations.csv", "recording.json"],
    ),
    (
        "neon",
        "invisible-cloud",
        ["--fixations", "ivt"],
        ["fixations_camera.csv", "gaze_camera.csv", "recording.json"],
    ),
    (
        "neon-native",
        "neon-native",
        [],
        ["fixations_camera.csv", "gaze_camera.csv", "recording.json"],
    ),
    (
        "neon-native",
        "neon-native",
        ["--fixations", "vendor-like"],
        ["fixations_camera.csv", "gaze_camera.csv", "recording.json"],
    ),
    (
        "pupil-player",
        "pupil-player",
        [],
        ["fixations_camera.csv", "gaze_camera.csv", "recording.json"],
    ),
    ("tobii", "tobii-glasses2", ["--fixations", "none"], ["gaze_camera.csv", "recording.json"]),
    (
        "tobii-pro-lab",
        "tobii-pro-lab-glasses",
        [],
        ["fixations_camera.csv", "gaze_camera.csv", "recording.json"],
    ),
]


@pytest.mark.parametrize(
    ("command", "fixture", "options", "files"),
    GOOD,
    ids=[f"{g[0]}{'-' + g[2][-1] if g[2] else ''}" for g in GOOD],
)
def test_import_command_writes_the_demo_folder(
    tmp_path: Path, command: str, fixture: str, options: list[str], files: list[str]
) -> None:
    out = tmp_path / "demo"
    result = CliRunner().invoke(
        app, ["import", command, str(REC / fixture), "--out", str(out), *options]
    )
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == files
    assert f"-> {out}" in result.output
    if "fixations.csv" in files:  # what a table import writes, glide ground reads
        width, height = options[options.index("--surface-size") + 1].split(",")
        program = read_fixations(out / "fixations.csv", parse_table(None, f"0,0,{width},{height}"))
        assert len(program) >= 10


#: command, fixture, a file of the export, extra options
BY_FILE = [
    ("neon", "invisible-cloud", "gaze.csv", ["--fixations", "ivt"]),
    ("neon-surface", "neon-surface", "gaze.csv", ["--surface-size", "0.6,0.4"]),
    ("neon-native", "neon-native", "info.json", []),
    ("pupil-player", "pupil-player", "gaze_positions.csv", []),
    ("pupil-surface", "pupil-surface", None, ["--surface-size", "0.5,0.5"]),
    ("tobii", "tobii-glasses2", "segments/1/livedata.json.gz", ["--fixations", "none"]),
    ("tobii", "tobii-glasses3", "gazedata.gz", ["--fixations", "none"]),
    ("tobii", "tobii-glasses2", "recording.json", ["--fixations", "none"]),
    ("tobii-pro-lab", "tobii-pro-lab-glasses", "Data Export.tsv", ["--fixations", "none"]),
]


@pytest.mark.parametrize(
    ("command", "fixture", "name", "options"), BY_FILE, ids=[f"{b[1]}-{b[2]}" for b in BY_FILE]
)
def test_every_importer_takes_a_file_of_its_export_as_the_folder(
    tmp_path: Path, command: str, fixture: str, name: str | None, options: list[str]
) -> None:
    folder = REC / fixture
    if name is None:  # the surface CSV, whatever the surface is called
        (found,) = sorted(folder.rglob("gaze_positions_on_surface_*.csv"))
        name = str(found.relative_to(folder))
    demos = {}
    for how, src in (("folder", folder), ("file", folder / name)):
        assert src.exists(), src
        out = tmp_path / how
        result = CliRunner().invoke(app, ["import", command, str(src), "--out", str(out), *options])
        assert result.exit_code == 0, (how, result.output)
        demos[how] = {p.name: p.read_bytes() for p in out.iterdir() if p.suffix == ".csv"}
    assert demos["file"] == demos["folder"] and demos["file"]


def test_every_vendor_importer_is_taken_by_folder_and_by_file_and_says_so() -> None:
    import typer.main

    from glide_plan.cli.commands.import_formats import import_app

    group = typer.main.get_group(import_app)
    commands = set(group.commands)
    assert commands == {b[0] for b in BY_FILE}  # a new importer joins BY_FILE
    for name, command in group.commands.items():
        (src,) = [p for p in command.params if p.name == "src"]
        assert "folder (or file)" in str(getattr(src, "help", "")), name


#: command, fixture, extra options, the error line's text
BAD = [
    (
        "pupil-surface",
        "pupil-player",
        ["--surface-size", "0.5,0.5"],
        "expected a Pupil Player surface export",
    ),
    (
        "pupil-surface",
        "pupil-surface",
        ["--surface-size", "0.5"],
        "--surface-size W,H must be two numbers",
    ),
    (
        "neon-surface",
        "invisible-cloud",
        ["--surface-size", "0.6,0.4"],
        "found a Neon/Invisible Cloud timeseries export",
    ),
    ("neon", "neon-surface", [], "expected a Cloud timeseries export"),
    ("neon-native", "tobii-glasses2", [], "info.json: missing: expected a Neon native recording"),
    (
        "pupil-player",
        "neon-native",
        [],
        "gaze_positions.csv: missing: expected a Pupil Player raw data export",
    ),
    ("tobii", "pupil-player", [], "found a Pupil Player raw export"),
    (
        "tobii-pro-lab",
        "pupil-player",
        [],
        "expected one Tobii Pro Lab data export (.tsv), found 0",
    ),
    (
        "tobii",
        "tobii-glasses2",
        ["--fixations", "vendor"],
        "--fixations vendor: this tobii export holds no fixations",
    ),
    (
        "neon",
        "invisible-cloud",
        ["--fixations", "best"],
        "--fixations must be one of idt, ivt, vendor, vendor-like, vendor-like-flow, none",
    ),
    (
        "neon-surface",
        "neon-surface",
        ["--surface-size", "0.6,0.4", "--fixations", "vendor-like"],
        "--fixations vendor-like needs scene-camera gaze in pixels; this neon-surface export",
    ),
]


@pytest.mark.parametrize(
    ("command", "fixture", "options", "message"),
    BAD,
    ids=[f"{b[0]}-{i}" for i, b in enumerate(BAD)],
)
def test_import_error_is_one_line_and_writes_nothing(
    tmp_path: Path, command: str, fixture: str, options: list[str], message: str
) -> None:
    out = tmp_path / "demo"
    result = CliRunner().invoke(
        app, ["import", command, str(REC / fixture), "--out", str(out), *options]
    )
    assert result.exit_code == 1
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("glide: ") and message in lines[0], result.output
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_failed_import_leaves_the_old_folder(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    runner = CliRunner()
    assert (
        runner.invoke(
            app, ["import", "neon-native", str(REC / "neon-native"), "--out", str(out)]
        ).exit_code
        == 0
    )
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    broken = tmp_path / "broken"
    shutil.copytree(REC / "neon-native", broken)
    (broken / "calibration.bin").write_bytes(b"\x01" * 10)
    result = runner.invoke(app, ["import", "neon-native", str(broken), "--out", str(out)])
    assert result.exit_code == 1 and "calibration.bin: 10 bytes, expected 803" in result.output
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_surface_imports_write_every_sample_by_default(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    result = CliRunner().invoke(
        app,
        [
            "import",
            "pupil-surface",
            str(REC / "pupil-surface"),
            "--surface-size",
            "0.5,0.5",
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    rows = (out / "fixations.csv").read_text(encoding="utf-8").splitlines()
    assert rows[0] == "t,x,y,duration" and len(rows) == 1 + 144
    assert '"name": "none"' in (out / "recording.json").read_text(encoding="utf-8")


@pytest.mark.slow
def test_marker_mapper_export_grounds_end_to_end(tmp_path: Path) -> None:
    """The README's commands: import a Marker Mapper export, ground it (about 6 s)."""
    runner = CliRunner()
    demo = tmp_path / "demo"
    imported = runner.invoke(
        app,
        [
            "import",
            "neon-surface",
            str(REC / "neon-surface"),
            "--surface-size",
            "0.6,0.4",
            "--surface-origin",
            "-0.3,-0.2",
            "--out",
            str(demo),
        ],
    )
    assert imported.exit_code == 0, imported.output
    root = Path(__file__).resolve().parents[3] / "domains" / "tower"
    out = tmp_path / "g.json"
    grounded = runner.invoke(
        app,
        [
            "ground",
            str(demo / "fixations.csv"),
            "--domain",
            str(root / "domain.pddl"),
            "--problem",
            str(root / "problems" / "tower-3.pddl"),
            "--table-rect",
            "-0.3,-0.2,0.3,0.2",
            "--out",
            str(out),
        ],
    )
    assert grounded.exit_code == 0, grounded.output
    # 1,668 samples at 200 Hz, binned to 60 Hz by the robust model (resample_hz) before grounding
    assert "grounded 6 steps, 4 instances from 503 fixations" in grounded.output and out.is_file()


def _world_video(path: Path, size: tuple[int, int]) -> None:
    import cv2
    import numpy as np

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), 30.0, size)
    for _ in range(2):
        writer.write(np.zeros((size[1], size[0], 3), dtype=np.uint8))
    writer.release()


def test_a_camera_model_of_another_shape_than_the_video_is_refused(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    export = tmp_path / "export"
    shutil.copytree(REC / "pupil-player", export)
    _world_video(export / "world.mp4", (128, 72))  # 16:9; the intrinsics are 1088x1080
    out = tmp_path / "demo"
    args = ["import", "pupil-player", str(export), "--out", str(out)]
    refused = CliRunner().invoke(app, args)
    assert refused.exit_code == 1 and not out.exists()
    assert refused.output.strip() == (
        f"glide: {export / 'world.intrinsics'}: the camera model is for 1088x1080 images but "
        "the scene video world.mp4 is 128x72, so it is not this recording's camera; give the "
        "recording's own world.intrinsics, or --any-intrinsics to use it anyway"
    )
    insisted = CliRunner().invoke(app, [*args, "--any-intrinsics"])
    assert insisted.exit_code == 0, insisted.output
    assert "not this recording's camera; used anyway" in caplog.text
    # the same shape at another size is the same camera, scaled: accepted
    _world_video(export / "world.mp4", (544, 540))
    assert CliRunner().invoke(app, args).exit_code == 0
