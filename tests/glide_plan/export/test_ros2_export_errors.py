"""What a user can get wrong in ``glide export ros2``: one line naming the file, exit code 1,
nothing half-written; and a bag this command wrote is replaced as a unit.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from support.cli import run_glide

from glide_plan.errors import ExportError
from glide_plan.execution.targets import make_targets
from glide_plan.export.ros2_messages import ros2_records
from grounding.report.grounded_plan import read_grounded


def _export(grounded: Path, out: Path, *options: str) -> tuple[int, str]:
    done = run_glide("export", "ros2", grounded, "--out", out, *options)
    return done.returncode, done.stderr


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def test_a_malformed_grounded_file_is_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "grounded.json"
    bad.write_text('{"schema_version": "2", "plan": []}')
    code, err = _export(bad, tmp_path / "bag")
    assert code == 1
    assert err.strip().splitlines() == [f"glide: {bad}: not a grounded plan: task: Field required"]
    assert not (tmp_path / "bag").exists()


def test_a_grounded_file_that_is_not_json_is_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "grounded.json"
    bad.write_text("{not json")
    code, err = _export(bad, tmp_path / "bag")
    assert code == 1
    [line] = err.strip().splitlines()
    assert line.startswith(f"glide: {bad}: ")
    assert not (tmp_path / "bag").exists()


def test_an_out_that_is_a_file_is_refused(grounded_tower5: Path, tmp_path: Path) -> None:
    out = tmp_path / "bag"
    out.write_text("mine")
    code, err = _export(grounded_tower5, out)
    assert (code, err.strip()) == (1, f"glide: {out}: output path is a file, expected a folder")
    assert out.read_text() == "mine"


def test_an_out_folder_holding_other_files_is_refused(
    grounded_tower5: Path, tmp_path: Path
) -> None:
    out = tmp_path / "bag"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    code, err = _export(grounded_tower5, out)
    assert (code, err.strip()) == (
        1,
        f"glide: {out}: output folder holds other files (notes.txt); give a new or empty "
        "folder, or one this command wrote",
    )
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    assert _leftovers(tmp_path) == []


def test_a_bag_this_command_wrote_is_replaced_as_a_unit(
    grounded_tower5: Path, tmp_path: Path
) -> None:
    out = tmp_path / "bag"
    assert _export(grounded_tower5, out)[0] == 0
    assert _export(grounded_tower5, out, "--storage", "sqlite3")[0] == 0
    assert sorted(p.name for p in out.iterdir()) == ["bag.db3", "metadata.yaml"]
    assert _leftovers(tmp_path) == []


def test_without_rosbags_it_says_to_install_the_extra(
    grounded_tower5: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    for name in [m for m in sys.modules if m == "rosbags" or m.startswith("rosbags.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "rosbags", None)  # import rosbags raises ImportError
    out = tmp_path / "bag"
    code, err = _export(grounded_tower5, out)
    assert (code, err.strip()) == (
        1,
        f"glide: {out}: the ROS 2 export needs rosbags: pip install 'glide[ros]'",
    )
    assert not out.exists()


def test_a_failure_while_writing_leaves_nothing(
    grounded_tower5: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import glide_plan.export.ros2_types as types

    real = types.serialize
    written: list[str] = []

    def fail_on_markers(store: object, msgtype: str, message: dict[str, object]) -> bytes:
        written.append(msgtype)
        if msgtype.endswith("MarkerArray"):
            raise ExportError("no markers today")
        return real(store, msgtype, message)  # type: ignore[arg-type]

    monkeypatch.setattr(types, "serialize", fail_on_markers)
    out = tmp_path / "bag"
    code, err = _export(grounded_tower5, out)
    assert (code, err.strip()) == (1, "glide: no markers today")
    assert written  # it had begun writing
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_clock_before_zero_is_refused(grounded_tower5: Path) -> None:
    grounded = read_grounded(grounded_tower5)
    steps = [s.model_copy(update={"t_start_s": s.t_start_s - 5.0}) for s in grounded.plan.steps]
    shifted = grounded.model_copy(
        update={"plan": grounded.plan.model_copy(update={"steps": steps})}
    )
    with pytest.raises(
        ExportError, match=r"clock starts at -5 s: a bag's times cannot be negative"
    ):
        ros2_records(shifted, make_targets(shifted))


def test_an_unknown_distro_is_one_line(grounded_tower5: Path, tmp_path: Path) -> None:
    code, err = _export(grounded_tower5, tmp_path / "bag", "--distro", "rolling")
    assert (code, err.strip()) == (
        1,
        "glide: Invalid value for '--distro': Value error, 'rolling' is not one of 'humble', "
        "'jazzy'.",
    )
    assert not (tmp_path / "bag").exists()
