"""pyperplan's fast reader accepts a file only if unified-planning's reader does.

Each mutant is a bundled domain or problem with one token deleted, replaced by another
token of the file, or shortened by a character (seeded). A mutant that the fast path
accepts must be one that read_task with unified-planning alone accepts too; a mutant
the fast path declines gets unified-planning's message, exactly as before.
"""

from __future__ import annotations

import random
import re
from pathlib import Path

import pytest
from support.paths import DOMAINS

import glide_plan.pddl.reader as pddl
from glide_plan.errors import PDDLError
from glide_plan.pddl.fast_reader import NotFast, parse_fast
from glide_plan.pddl.reader import read_task

TOWER = DOMAINS / "tower" / "domain.pddl"
TOWER5 = DOMAINS / "tower" / "problems" / "tower-5.pddl"
PAIRS = [
    (TOWER, TOWER5),
    (DOMAINS / "sort" / "domain.pddl", DOMAINS / "sort" / "problems" / "sort-3.pddl"),
    (DOMAINS / "duplo" / "domain.pddl", DOMAINS / "duplo" / "problems" / "tb.pddl"),
]
_TOKEN = re.compile(r"[^\s()]+|[()]")


def mutants(seed: int, n: int, tmp_path: Path) -> list[tuple[Path, Path]]:
    rng = random.Random(seed)
    out = []
    for i in range(n):
        domain, problem = rng.choice(PAIRS)
        which = rng.randrange(2)
        text = (domain, problem)[which].read_text()
        tokens = list(_TOKEN.finditer(text))
        m = rng.choice(tokens)
        kind = rng.randrange(3)
        new = "" if kind == 0 else rng.choice(tokens).group() if kind == 1 else m.group()[:-1]
        path = tmp_path / f"m{i}" / (domain, problem)[which].name
        path.parent.mkdir()
        path.write_text(text[: m.start()] + new + text[m.end() :])
        out.append((path, problem) if which == 0 else (domain, path))
    return out


def verdict(domain: Path, problem: Path) -> str:
    try:
        read_task(domain, problem)
    except PDDLError as err:
        return str(err)
    except Exception as err:  # unified-planning's own bugs (an AssertionError) alike
        return f"{type(err).__name__}: {err}"
    return "ok"


def slow_verdict(domain: Path, problem: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    def decline(*_: object) -> object:
        raise NotFast("test: unified-planning only")

    with monkeypatch.context() as m:
        m.setattr(pddl, "parse_fast", decline)
        return verdict(domain, problem)


def _agree(seed: int, n: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Compared: accepted, or refused and which file is blamed. (The wording comes from
    # unified-planning on both paths; it can differ between a file's first and second
    # reading in one process, as unified-planning's environment keeps expressions.)
    disagree = []
    for domain, problem in mutants(seed, n, tmp_path):
        fast = verdict(domain, problem).split(": ")[0]
        slow = slow_verdict(domain, problem, monkeypatch).split(": ")[0]
        if fast != slow:
            disagree.append((domain, problem, fast, slow))
    assert not disagree, disagree[:3]


def test_fast_reader_agrees_with_unified_planning_on_mutants(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _agree(1, 20, tmp_path, monkeypatch)


@pytest.mark.slow
def test_fast_reader_agrees_with_unified_planning_on_many_mutants(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _agree(2, 400, tmp_path, monkeypatch)


def test_bundled_tasks_take_the_fast_path() -> None:
    task = read_task(TOWER, TOWER5)
    assert task.fast is not None
    assert task.action_parameters() == {
        a.name: [p.name for p in a.parameters]
        for a in task.up_problem.actions  # type: ignore[attr-defined]
    }


@pytest.mark.parametrize(
    ("which", "old", "new", "why"),
    [
        # pyperplan's own reader accepts each of these; unified-planning does not
        ("problem", "(on red-1 blue-1)", "(on red-9 blue-1)", "undefined object"),
        ("problem", "(on-table blue-1 table)", "(on-tabl blue-1 table)", "undefined predicate"),
        ("problem", "(on-table blue-1 table)", "(on-table table blue-1)", "wrong type"),
        ("domain", "(holding ?c) (empty ?a)", "(holding ?x) (empty ?a)", "undefined name"),
        ("domain", "(:action pick", "(:action ?pick", "not a PDDL name"),
    ],
)
def test_fast_reader_declines_what_pyperplan_lets_through(
    tmp_path: Path, which: str, old: str, new: str, why: str
) -> None:
    source = TOWER5 if which == "problem" else TOWER
    text = source.read_text()
    assert old in text
    bad = tmp_path / source.name
    bad.write_text(text.replace(old, new, 1))
    domain, problem = (TOWER, bad) if which == "problem" else (bad, TOWER5)
    with pytest.raises(NotFast, match=why):
        parse_fast(domain.read_text(), problem.read_text())
    with pytest.raises(PDDLError, match=re.escape(bad.name)):
        read_task(domain, problem)
