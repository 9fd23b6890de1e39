"""Corpora as tasks: a local Dask cluster reports what the serial run reports."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import DOMAINS, CliRun, run_glide

TOWER3 = DOMAINS / "tower" / "problems" / "tower-3.pddl"


def glide(*args: object) -> CliRun:
    return run_glide(*(str(a) for a in args))


def corpus(tmp_path: Path) -> Path:
    out = tmp_path / "demos"
    assert glide("simulate", "-p", TOWER3, "--out", out, "--count", "3").returncode == 0
    (out / "demo-0001" / "fixations.csv").write_text("t,x,y\n")  # a broken recording
    return out


def test_serial_corpus_run_reports_a_failed_demo_and_goes_on(tmp_path: Path) -> None:
    demos = corpus(tmp_path)
    run = glide("evaluate", demos, "--json", "--grounded-dir", tmp_path / "g")
    assert run.returncode == 1
    assert "demo-0001/fixations.csv: fixation file has a header but no samples" in run.stderr
    assert '"n_demos": 2' in run.stdout
    written = sorted(p.parent.name for p in (tmp_path / "g").rglob("grounded.json"))
    assert written == ["demo-0000", "demo-0002"]
    again = glide("evaluate", demos, "--grounded-dir", tmp_path / "g")
    assert again.returncode == 1 and "exists already" in again.stderr


@pytest.mark.slow
def test_local_dask_cluster_gives_the_serial_results(tmp_path: Path) -> None:
    pytest.importorskip("dask.distributed")
    demos = corpus(tmp_path)
    serial = glide("evaluate", demos, "--json", "--grounded-dir", tmp_path / "serial")
    dask = glide(
        "evaluate", demos, "--json", "--dask", "--workers", "2", "--grounded-dir", tmp_path / "dask"
    )
    assert serial.returncode == dask.returncode == 1
    assert serial.stdout == dask.stdout
    assert "demo-0001" in dask.stderr
    files = sorted(
        p.relative_to(tmp_path / "serial") for p in (tmp_path / "serial").rglob("*.json")
    )
    assert len(files) == 2
    for rel in files:
        assert (tmp_path / "serial" / rel).read_text() == (tmp_path / "dask" / rel).read_text()


def test_unreachable_scheduler_is_one_line(tmp_path: Path) -> None:
    pytest.importorskip("dask.distributed")
    demos = corpus(tmp_path)
    run = glide("evaluate", demos, "--scheduler", "tcp://127.0.0.1:9")
    assert run.returncode == 1
    assert run.stderr.startswith("glide: --scheduler tcp://127.0.0.1:9: cannot connect")
