"""kill -9 in the middle of a write leaves the old result or the new one, never a mix.

``glide import gaipat`` into a folder holding an earlier import, and ``glide ground
--figure`` over an earlier grounded plan and figure, are killed at delays spread
over their run; afterwards the outputs are compared with the old and the new
complete results, and the next run leaves no temporary file behind. A kill at each
step of a commit of several outputs comes from a wrapper process
(:mod:`fuzz.commit_faults`) that runs the command line with that step wrapped.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fuzz.commit_faults import COMMIT_STEPS, SCRIPT

ROOT = Path(__file__).resolve().parents[2]
GAIPAT = ROOT / "tests" / "data" / "gaipat"
TRIAL = GAIPAT / "participants" / "245213" / "tb" / "table"


def _digest(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def _glide(args: list[str], cwd: Path) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", "glide_plan", *args],
        cwd=cwd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def _run(args: list[str], cwd: Path) -> None:
    proc = _glide(args, cwd)
    assert proc.wait(timeout=120) == 0, args


def _killed_at(args: list[str], cwd: Path, delay_s: float) -> None:
    proc = _glide(args, cwd)
    time.sleep(delay_s)
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)


def _temporaries(folder: Path) -> list[str]:
    return [p.name for p in folder.rglob("*") if p.name.endswith(".tmp")]


@pytest.mark.slow
def test_kill_during_gaipat_import(tmp_path: Path) -> None:
    # two trials differing in their gaze: the old import and the new one
    old_trial = tmp_path / "old" / "245213" / "tb" / "table"
    shutil.copytree(TRIAL, old_trial)
    gaze = (old_trial / "gazepoints.csv").read_text().splitlines()
    (old_trial / "gazepoints.csv").write_text("\n".join(gaze[: len(gaze) // 2]) + "\n")
    setup = str(GAIPAT / "setup")
    _run(["import", "gaipat", str(TRIAL), "--setup", setup, "--out", "new"], tmp_path)
    new = _digest(tmp_path / "new")
    _run(["import", "gaipat", str(old_trial), "--setup", setup, "--out", "demo"], tmp_path)
    old = _digest(tmp_path / "demo")
    assert old != new
    start = time.monotonic()
    _run(["import", "gaipat", str(TRIAL), "--setup", setup, "--out", "probe"], tmp_path)
    run_s = time.monotonic() - start
    outcomes = set()
    for k in range(8):
        _killed_at(
            ["import", "gaipat", str(TRIAL), "--setup", setup, "--out", "demo"],
            tmp_path,
            run_s * (0.3 + 0.1 * k),
        )
        now = _digest(tmp_path / "demo")
        assert now in (old, new), f"kill {k}: a mix of the old and the new import"
        outcomes.add("new" if now == new else "old")
        if now == new:  # start again from the old import
            _run(["import", "gaipat", str(old_trial), "--setup", setup, "--out", "demo"], tmp_path)
    # the next run cleans what a killed run left
    _run(["import", "gaipat", str(TRIAL), "--setup", setup, "--out", "demo"], tmp_path)
    assert _digest(tmp_path / "demo") == new
    assert not _temporaries(tmp_path), _temporaries(tmp_path)
    assert "old" in outcomes  # some kills landed before the commit


@pytest.mark.slow
def test_kill_during_ground_keeps_plan_and_figure_together(tmp_path: Path) -> None:
    d = str(ROOT / "domains" / "tower" / "domain.pddl")
    p3 = str(ROOT / "domains" / "tower" / "problems" / "tower-3.pddl")
    fix = ROOT / "examples" / "tower-5" / "fixations.csv"
    _run(["simulate", "--domain", d, "--problem", p3, "--out", "demo3", "--seed", "3"], tmp_path)
    args_old = ["ground", "demo3/fixations.csv", "--domain", d, "--problem", p3]
    args_old += ["--table-radius", "0.6", "--out", "out/g.json", "--figure", "out/g.png"]
    p5 = str(ROOT / "domains" / "tower" / "problems" / "tower-5.pddl")
    args_new = ["ground", str(fix), "--domain", d, "--problem", p5]
    args_new += ["--table-radius", "0.6", "--out", "out/g.json", "--figure", "out/g.png"]
    _run(args_new, tmp_path)
    new = _digest(tmp_path / "out")
    _run(args_old, tmp_path)
    old = _digest(tmp_path / "out")
    assert old != new
    start = time.monotonic()
    _run(args_new, tmp_path)
    run_s = time.monotonic() - start
    _run(args_old, tmp_path)
    for k in range(6):
        _killed_at(args_new, tmp_path, run_s * (0.4 + 0.12 * k))
        now = _digest(tmp_path / "out")
        assert now in (old, new), f"kill {k}: the figure and the plan are of different runs"
        if now == new:
            _run(args_old, tmp_path)
    _run(args_new, tmp_path)
    assert _digest(tmp_path / "out") == new
    assert not _temporaries(tmp_path), _temporaries(tmp_path)


def _ground_args(problem: str, fixations: Path | str) -> list[str]:
    d = str(ROOT / "domains" / "tower" / "domain.pddl")
    p = str(ROOT / "domains" / "tower" / "problems" / f"{problem}.pddl")
    outs = ["--out", "out/g.json", "--figure", "figs/g.png"]
    return ["ground", str(fixations), "--domain", d, "--problem", p, "--table-radius", "0.6", *outs]


@pytest.mark.slow
@pytest.mark.parametrize("step", COMMIT_STEPS)
def test_kill_at_each_commit_step_leaves_old_or_new(tmp_path: Path, step: str) -> None:
    # the plan and its figure in two folders: two renames and two journal copies
    d = str(ROOT / "domains" / "tower" / "domain.pddl")
    p3 = str(ROOT / "domains" / "tower" / "problems" / "tower-3.pddl")
    _run(["simulate", "--domain", d, "--problem", p3, "--out", "demo3", "--seed", "3"], tmp_path)
    args_old = _ground_args("tower-3", "demo3/fixations.csv")
    args_new = _ground_args("tower-5", ROOT / "examples" / "tower-5" / "fixations.csv")

    def both() -> dict[str, str]:  # what a reader sees: the named files, not temporaries
        return {
            name: digest
            for folder in ("out", "figs")
            for name, digest in _digest(tmp_path / folder).items()
            if not name.startswith(".")
        }

    _run(args_new, tmp_path)
    new = both()
    _run(args_old, tmp_path)
    old = both()
    assert old != new
    proc = subprocess.Popen(
        [sys.executable, str(SCRIPT), step, *args_new],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    assert proc.wait(timeout=120) == -signal.SIGKILL, step
    journals = [p.name for p in tmp_path.rglob(".glide-commit-*.journal")]
    now = both()
    # right after the kill: the journal is there whenever the files are not all new
    seen, copies = {
        "before-journal": ("old", 0),
        "journal-written": ("old", 2),
        "file-0": ("mix", 2),  # the plan renamed, not its figure: the journal says so
        "file-1": ("new", 2),
        "journal-removed": ("new", 1),
    }[step]
    assert ("old" if now == old else "new" if now == new else "mix") == seen, step
    assert len(journals) == copies, (step, journals)
    # the next command reading the plan sees old or new, never a mix, and tidies up
    _run(["execute", "out/g.json", "--out", "targets.json"], tmp_path)
    after = both()
    assert after in (old, new), step
    expect_new = step not in ("before-journal",)
    assert after == (new if expect_new else old), step
    # the figure's folder is finished too, and no journal or temporary is left
    assert not list(tmp_path.rglob(".glide-commit-*")), step
    _run(args_old, tmp_path)  # a write into both folders cleans any temporary
    assert not _temporaries(tmp_path), _temporaries(tmp_path)
