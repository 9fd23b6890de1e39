"""Outputs as a unit: temporaries locked by their writer, commits of several files journaled.

A stale temporary is one no live process holds a lock on (not one whose process id
is free: ids are reused); a commit cut by a kill is rolled forward by the next run.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from perception.errors import OutputFileError
from perception.io.input_files import read_input_text
from perception.io.journal_model import CommitJournal
from perception.io.leftovers import clean_stale_temporaries, recover_commits
from perception.io.output_files import atomic_write_text
from perception.io.transaction import output_transaction


def _age(path: Path, seconds: float) -> None:
    then = time.time() - seconds
    os.utime(path, (then, then))


def test_a_dead_writers_temporary_is_removed_whatever_its_pid(tmp_path: Path) -> None:
    # the old naming carried a pid: this one is alive (ours) yet the file is stale
    by_pid = tmp_path / f".g.json.glide-{os.getpid()}-abc.tmp"
    by_pid.write_text("half")
    plain = tmp_path / ".g.json.glide-k3j2.tmp"
    plain.write_text("half")
    folder = tmp_path / ".demo.glide-x9.tmp"
    folder.mkdir()
    (folder / "fixations.csv").write_text("t,x,y\n")
    atomic_write_text(tmp_path / "g.json", "{}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.json"]


def test_a_live_writers_temporary_is_kept(tmp_path: Path) -> None:
    held = tmp_path / ".g.json.glide-live.tmp"
    held.write_text("being written")
    _age(held, 3600)
    code = (
        "import fcntl, os, sys, time\n"
        f"fd = os.open({str(held)!r}, os.O_RDONLY)\n"
        "fcntl.flock(fd, fcntl.LOCK_EX)\n"
        "print('locked', flush=True)\n"
        "time.sleep(30)\n"
    )
    writer = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert writer.stdout is not None and writer.stdout.readline().strip() == "locked"
        assert clean_stale_temporaries(tmp_path) == 0
        assert held.exists()
    finally:
        writer.kill()
        writer.wait()
    # the writer is gone (killed: its lock went with it): now the file is stale
    assert clean_stale_temporaries(tmp_path) == 1
    assert not held.exists()


def test_a_just_made_empty_temporary_is_left_for_its_writer(tmp_path: Path) -> None:
    fresh = tmp_path / ".g.json.glide-new.tmp"
    fresh.touch()  # made, not yet locked: a writer between mkstemp and flock
    assert clean_stale_temporaries(tmp_path) == 0
    _age(fresh, 60)
    assert clean_stale_temporaries(tmp_path) == 1


def test_an_old_folder_cut_off_from_its_place_is_put_back(tmp_path: Path) -> None:
    # killed between "demo -> old" and "new -> demo" (the fallback without renameat2)
    old = tmp_path / ".demo.glide-1f2e-old.tmp"
    old.mkdir()
    (old / "truth.json").write_text("{}")
    assert clean_stale_temporaries(tmp_path) == 1
    assert (tmp_path / "demo" / "truth.json").read_text() == "{}"


def _journal(tmp_path: Path, files: list[tuple[Path, Path]]) -> Path:
    name = tmp_path / ".glide-commit-0123abcd.journal"
    journal = CommitJournal(
        files=[(str(a), str(b)) for a, b in files],
        folders=[],
        journals=[str(name)],
        complete=True,
    )
    name.write_text(journal.model_dump_json())
    return name


def test_a_journaled_commit_is_rolled_forward_by_the_next_reader(tmp_path: Path) -> None:
    # killed after the JSON's rename and before the figure's
    (tmp_path / "g.json").write_text('{"new": 1}')
    (tmp_path / "g.png").write_bytes(b"\x89PNG old")
    new_png = tmp_path / ".g.png.glide-aa.tmp"
    new_png.write_bytes(b"\x89PNG new")
    journal = _journal(
        tmp_path,
        [(tmp_path / ".g.json.glide-bb.tmp", tmp_path / "g.json"), (new_png, tmp_path / "g.png")],
    )
    assert read_input_text(tmp_path / "g.json", "grounded plan", 1000) == '{"new": 1}'
    assert (tmp_path / "g.png").read_bytes() == b"\x89PNG new"
    assert not journal.exists() and not new_png.exists()


def test_a_journal_cut_short_is_dropped_and_nothing_renamed(tmp_path: Path) -> None:
    (tmp_path / "g.json").write_text('{"old": 1}')
    tmp = tmp_path / ".g.json.glide-cc.tmp"
    tmp.write_text('{"new": 1}')
    name = _journal(tmp_path, [(tmp, tmp_path / "g.json")])
    name.write_text(name.read_text()[:-5])  # the kill came while it was written
    assert recover_commits(tmp_path) == 0
    assert not name.exists()
    assert (tmp_path / "g.json").read_text() == '{"old": 1}'
    clean_stale_temporaries(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.json"]


def test_a_transaction_of_two_files_leaves_no_journal(tmp_path: Path) -> None:
    with output_transaction():
        atomic_write_text(tmp_path / "a" / "g.json", "{}")
        atomic_write_text(tmp_path / "b" / "g.txt", "text")
    assert [p.name for p in (tmp_path / "a").iterdir()] == ["g.json"]
    assert [p.name for p in (tmp_path / "b").iterdir()] == ["g.txt"]


def test_a_failed_transaction_writes_nothing(tmp_path: Path) -> None:
    same = "two outputs of the command name the same file"
    with pytest.raises(OutputFileError, match=same), output_transaction():
        atomic_write_text(tmp_path / "g.json", "{}")
        atomic_write_text(tmp_path / "g.json", "{}")
    assert list(tmp_path.iterdir()) == []
