from __future__ import annotations

from pathlib import Path

import pytest
from support.paths import DOMAINS, all_problems

from glide_plan.errors import PDDLError
from glide_plan.pddl.reader import read_task

TOWER = DOMAINS / "tower" / "domain.pddl"
TOWER5 = DOMAINS / "tower" / "problems" / "tower-5.pddl"


@pytest.mark.parametrize(("domain", "problem"), all_problems(), ids=lambda p: p.stem)
def test_every_bundled_task_reads(domain: Path, problem: Path) -> None:
    task = read_task(domain, problem)
    assert task.domain_name == domain.parent.name
    assert task.problem_name == problem.stem
    assert task.action_parameters()


def _edit(tmp_path: Path, source: Path, old: str, new: str, name: str | None = None) -> Path:
    text = source.read_text()
    assert old in text, f"test fixture out of date: {old!r} not in {source}"
    out = tmp_path / (name or source.name)
    out.write_text(text.replace(old, new, 1))
    return out


def test_syntax_error_names_file_line_and_column(tmp_path: Path) -> None:
    bad = _edit(
        tmp_path,
        TOWER,
        "(hand-empty))\n    :effect (and (holding",
        "(hand-empty)\n    :effect (and (holding",
    )
    with pytest.raises(PDDLError, match=r"domain\.pddl: syntax error at line \d+, column \d+: "):
        read_task(bad, TOWER5)


def test_undefined_predicate_is_named(tmp_path: Path) -> None:
    bad = _edit(tmp_path, TOWER, "(and (holding ?c) (empty ?a))", "(and (holdin ?c) (empty ?a))")
    with pytest.raises(
        PDDLError,
        match=r"domain\.pddl: line 23, column 24: unknown expression or predicate \(holdin \?c\)",
    ):
        read_task(bad, TOWER5)


def test_undefined_object_is_named(tmp_path: Path) -> None:
    bad = _edit(tmp_path, TOWER5, "(on red-1 blue-1)", "(on purple-1 blue-1)")
    with pytest.raises(PDDLError, match=r"tower-5\.pddl: line 15, .*undefined name purple-1"):
        read_task(TOWER, bad)


def test_undefined_type_is_named(tmp_path: Path) -> None:
    bad = _edit(tmp_path, TOWER5, "blue-2 - cube", "blue-2 - cub")
    with pytest.raises(PDDLError, match=r"tower-5\.pddl: undefined type or name 'cub'"):
        read_task(TOWER, bad)


def test_domain_mismatch(tmp_path: Path) -> None:
    bad = _edit(tmp_path, TOWER5, "(:domain tower)", "(:domain sort)")
    with pytest.raises(
        PDDLError,
        match=r"tower-5\.pddl: problem is for domain 'sort' but domain\.pddl defines 'tower'",
    ):
        read_task(TOWER, bad)


def test_a_declared_but_unused_requirement_keeps_the_fast_path(tmp_path: Path) -> None:
    bad = _edit(tmp_path, TOWER, ":strips :typing", ":strips :typing :conditional-effects")
    assert read_task(bad, TOWER5).fast is not None


def test_missing_and_empty_files(tmp_path: Path) -> None:
    with pytest.raises(PDDLError, match=r"nope\.pddl: problem file not found"):
        read_task(TOWER, tmp_path / "nope.pddl")
    empty = tmp_path / "empty.pddl"
    empty.write_text("; only a comment\n")
    with pytest.raises(PDDLError, match=r"empty\.pddl: domain file is empty"):
        read_task(empty, TOWER5)


def test_not_a_problem_file(tmp_path: Path) -> None:
    with pytest.raises(PDDLError, match=r"domain\.pddl: not a PDDL problem"):
        read_task(TOWER, TOWER)


def test_byte_order_mark_and_crlf_as_windows_editors_write(tmp_path: Path) -> None:
    from glide_plan.task.loading import load_task

    files = []
    for source in (DOMAINS / "sort" / "domain.pddl", DOMAINS / "sort" / "problems" / "sort-3.pddl"):
        out = tmp_path / source.name
        out.write_bytes(b"\xef\xbb\xbf" + source.read_text().replace("\n", "\r\n").encode())
        files.append(out)
    loaded = load_task(files[0], files[1], DOMAINS / "sort" / "roles.toml")
    assert loaded.graph.count() == 6
