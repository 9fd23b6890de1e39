from __future__ import annotations

import json
from pathlib import Path

from support.cli import CliRun, run_glide
from support.paths import DOMAINS, ROOT
from typer.testing import CliRunner

from glide_plan.cli.app import app

TOWER = str(DOMAINS / "tower" / "domain.pddl")
SORT = str(DOMAINS / "sort" / "domain.pddl")
runner = CliRunner()


def problem(domain: str, name: str) -> str:
    return str(DOMAINS / domain / "problems" / f"{name}.pddl")


def test_tower5_prints_one_plan_of_ten_steps() -> None:
    result = runner.invoke(app, ["plans", "-d", TOWER, "-p", problem("tower", "tower-5")])
    assert result.exit_code == 0, result.output
    lines = result.stdout.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].count("(") == 10
    assert lines[0].startswith("(pick blue-1 table) (place blue-1 building-area)")


def test_count_is_last_line() -> None:
    result = runner.invoke(app, ["plans", "-d", SORT, "-p", problem("sort", "sort-8"), "--count"])
    assert result.exit_code == 0
    assert result.stdout.strip().splitlines()[-1] == "40320"
    result = runner.invoke(app, ["plans", "-d", SORT, "-p", problem("sort", "sort-12"), "--count"])
    assert result.stdout.strip().splitlines()[-1] == "479001600"


def test_too_many_plans_refused_with_count_and_option() -> None:
    result = runner.invoke(app, ["plans", "-d", SORT, "-p", problem("sort", "sort-8")])
    assert result.exit_code == 1
    assert result.stderr.strip() == (
        f"glide: {problem('sort', 'sort-8')}: 40,320 plans: too many to list; "
        "use --limit N, --sample N or --count"
    )


def test_limit_json_and_sample() -> None:
    result = runner.invoke(
        app, ["plans", "-d", SORT, "-p", problem("sort", "sort-4"), "--limit", "3", "--json"]
    )
    assert result.exit_code == 0
    data = json.loads(result.stdout)
    assert data["count"] == 24 and data["status"] == "truncated" and len(data["plans"]) == 3
    assert data["plans"][0][0] == {
        "action": "pick",
        "object": "blue-1",
        "location": "table",
        "item": "blue-1",
        "pddl": "(pick blue-1 table)",
    }
    a = runner.invoke(
        app, ["plans", "-d", SORT, "-p", problem("sort", "sort-6"), "--sample", "4", "--seed", "5"]
    )
    b = runner.invoke(
        app, ["plans", "-d", SORT, "-p", problem("sort", "sort-6"), "--sample", "4", "--seed", "5"]
    )
    assert a.exit_code == 0 and a.stdout == b.stdout and len(a.stdout.splitlines()) == 4


def test_slack_option(tmp_path: Path) -> None:
    shelves = ROOT / "tests" / "data" / "pddl" / "shelves"
    args = [
        "plans",
        "-d",
        str(shelves / "domain.pddl"),
        "-p",
        str(shelves / "two-cubes.pddl"),
        "--count",
    ]
    base = runner.invoke(app, args)
    more = runner.invoke(app, [*args, "--slack", "2"])
    assert int(base.stdout.split()[-1]) < int(more.stdout.split()[-1])


def _run(*args: str) -> CliRun:
    return run_glide(*args)


def test_bad_input_is_one_line_exit_1_no_traceback(tmp_path: Path) -> None:
    bad_domain = tmp_path / "domain.pddl"
    bad_domain.write_text(
        Path(TOWER)
        .read_text()
        .replace("(hand-empty))\n    :effect", "(hand-empty)\n    :effect", 1)
    )
    mismatch = tmp_path / "other.pddl"
    mismatch.write_text(Path(problem("sort", "sort-3")).read_text())
    unreachable = tmp_path / "unreachable.pddl"
    unreachable.write_text(
        Path(problem("tower", "tower-3"))
        .read_text()
        .replace("(on red-1 blue-1)", "(on red-1 blue-1) (on blue-1 red-1)")
    )
    roles_dir = tmp_path / "r"
    roles_dir.mkdir()
    (roles_dir / "domain.pddl").write_text(Path(TOWER).read_text())
    (roles_dir / "roles.toml").write_text(
        (DOMAINS / "tower" / "roles.toml").read_text().replace("[put-back]", "[put-away]")
    )
    cases = [
        ((str(bad_domain), problem("tower", "tower-5")), r"domain.pddl: syntax error at line"),
        ((TOWER, str(mismatch)), "other.pddl: problem is for domain 'sort'"),
        ((TOWER, str(unreachable)), "unreachable.pddl: goal unreachable"),
        (
            (str(roles_dir / "domain.pddl"), problem("tower", "tower-3")),
            "roles.toml: action 'put-away' is not in the domain",
        ),
        ((TOWER, str(tmp_path / "missing.pddl")), "missing.pddl: problem file not found"),
    ]
    for args, expected in cases:
        done = _run("plans", "-d", str(args[0]), "-p", str(args[1]))
        assert done.returncode == 1, (args, done.stderr)
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1, done.stderr
        assert expected in lines[0]
        assert lines[0].startswith("glide: ")
        assert done.stdout == ""


def test_state_limit_is_reported_with_the_option() -> None:
    result = runner.invoke(
        app, ["plans", "-d", SORT, "-p", problem("sort", "sort-8"), "--count", "--max-states", "50"]
    )
    assert result.exit_code == 1
    assert (
        "stopped after 50 states without completing the plan set (raise --max-states)"
        in result.stderr
    )
