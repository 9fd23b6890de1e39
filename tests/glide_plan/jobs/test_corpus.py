"""Corpora as tasks: a local Dask cluster reports what the serial run reports."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.cli import CliRun, run_glide
from support.paths import DOMAINS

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


def test_unreachable_scheduler_is_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("dask.distributed")
    import glide_plan.jobs.corpus

    monkeypatch.setattr(glide_plan.jobs.corpus, "CONNECT_TIMEOUT_S", 1.0)  # 10 s for users
    demos = corpus(tmp_path)
    run = glide("evaluate", demos, "--scheduler", "tcp://127.0.0.1:9")
    assert run.returncode == 1
    assert run.stderr.startswith("glide: --scheduler tcp://127.0.0.1:9: cannot connect")


def test_chunks_keep_the_order_and_balance() -> None:
    from glide_plan.jobs.corpus import chunked

    items = list(range(10))
    parts = chunked(items, 4)
    assert [x for p in parts for x in p] == items
    assert sorted(len(p) for p in parts) == [2, 2, 3, 3]
    assert chunked(items, 50) == [[x] for x in items]
    assert chunked([], 4) == []


def test_a_crashing_demo_is_reported_by_name_and_its_chunk_goes_on(tmp_path: Path) -> None:
    from glide_plan.jobs.corpus import DemoOutcome, _failed_demo, _run_chunk

    def flaky(folder: Path) -> DemoOutcome:
        if folder.name == "b":
            raise ZeroDivisionError("division by zero")
        return DemoOutcome(folder, None, "{}")

    out = _run_chunk(flaky, [tmp_path / "a", tmp_path / "b", tmp_path / "c"], (), _failed_demo)
    assert [o.folder.name for o in out] == ["a", "b", "c"]
    assert out[1].error == "ZeroDivisionError: division by zero"
    assert out[0].grounded_json == out[2].grounded_json == "{}"


def groups(tmp_path: Path) -> list[Path]:
    out = []
    for g in range(3):
        folder = tmp_path / f"participant-{g}"
        run = glide("simulate", "-p", TOWER3, "--out", folder, "--count", "2", "--seed", 10 * g)
        assert run.returncode == 0, run.stderr
        out.append(folder)
    return out


def test_leave_one_group_out_fits_on_the_others_and_scores_the_held_out(tmp_path: Path) -> None:
    from glide_plan.jobs.corpus import leave_one_group_out
    from glide_plan.jobs.demo_jobs import fit
    from grounding.model.params import ROBUST

    folders = groups(tmp_path)
    held = leave_one_group_out(folders, ROBUST)
    assert [h.group for h in held] == folders
    for h in held:
        assert h.error is None
        assert h.params == fit([f for f in folders if f != h.group], ROBUST).params
        assert [o.folder.parent for o in h.outcomes] == [h.group, h.group]
        assert all(o.score is not None and o.error is None for o in h.outcomes)
    with pytest.raises(Exception, match="needs two groups or more, got 1"):
        leave_one_group_out(folders[:1], ROBUST)


@pytest.mark.slow
def test_leave_one_group_out_on_a_local_cluster_gives_the_serial_results(tmp_path: Path) -> None:
    pytest.importorskip("dask.distributed")
    from glide_plan.jobs.corpus import leave_one_group_out
    from grounding.model.params import ROBUST

    folders = groups(tmp_path)
    serial = leave_one_group_out(folders, ROBUST)
    dask = leave_one_group_out(folders, ROBUST, scheduler="local", workers=2)
    assert dask == serial


def test_evaluate_leave_one_out_scores_every_group_with_the_others_fit(tmp_path: Path) -> None:
    groups(tmp_path / "groups")
    run = glide("evaluate", tmp_path / "groups", "--leave-one-out", "--json")
    assert run.returncode == 0, run.stderr
    assert '"n_demos": 6' in run.stdout
    one_demo = next((tmp_path / "groups" / "participant-0").iterdir())
    alone = glide("evaluate", one_demo, "--leave-one-out")  # no subfolders: no groups
    assert alone.returncode == 1
    assert "leave-one-group-out needs two groups or more, got 0" in alone.stderr
    bad = glide("evaluate", tmp_path / "groups", "--role-prior")
    assert bad.returncode == 1 and "--role-prior applies to --leave-one-out" in bad.stderr
