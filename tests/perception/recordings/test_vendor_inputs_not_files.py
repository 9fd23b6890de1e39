"""A vendor export whose files are folders or FIFOs ends in one line, and never hangs."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from support.paths import DATA

EXPORT = DATA / "recordings" / "invisible-cloud"


@pytest.mark.parametrize("name", ["gaze.csv", "info.json", "scene_camera.json"])
@pytest.mark.parametrize("kind", ["fifo", "folder"])
def test_an_export_file_that_is_not_a_file(tmp_path: Path, name: str, kind: str) -> None:
    export = tmp_path / "export"
    shutil.copytree(EXPORT, export)
    (export / name).unlink()
    if kind == "fifo":
        os.mkfifo(export / name)
    else:
        (export / name).mkdir()
    out = tmp_path / "demo"
    done = subprocess.run(
        [sys.executable, "-m", "glide_plan", "import", "neon", str(export), "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
        timeout=60,  # a FIFO opened for reading would block: the test fails, not hangs
    )
    assert done.returncode == 1, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("glide: ") and name in lines[0], done.stderr
    assert not out.exists()
