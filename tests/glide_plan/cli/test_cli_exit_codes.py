"""Exit codes as the README documents them, each failure one line on stderr.

0 done; 1 bad input (a file, an option value out of range or not a number); 2 a
malformed command line (an unknown command or option, an option without its value,
a missing required option or argument); 3 the robot failed a step.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from support.cli import CliRun, run_glide
from support.paths import DOMAINS, ROOT

from glide_plan.execution import backends

TOWER = DOMAINS / "tower" / "domain.pddl"
TOWER5 = DOMAINS / "tower" / "problems" / "tower-5.pddl"
SORT6 = DOMAINS / "sort" / "problems" / "sort-6.pddl"
FIXATIONS = ROOT / "examples" / "tower-5" / "fixations.csv"


def _ground(out: Path, *extra: str) -> tuple[str | Path, ...]:
    return ("ground", FIXATIONS, "-d", TOWER, "-p", TOWER5, "--out", out, *extra)


def glide(*args: str | Path) -> CliRun:
    """``glide ARGS`` in this process."""
    return run_glide(*(str(a) for a in args))


def _one_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("glide: "), stderr
    return lines[0]


USAGE_ERRORS = [
    (("plan",), "glide: No such command 'plan'. Did you mean 'plans', 'learn'?"),
    (("plans", "-p", SORT6, "--bogus"), "glide: No such option: --bogus"),
    (("plans", "--count"), "glide: Missing option '--problem' / '-p'."),
    (("ground", "-p", TOWER5, "--out", "x.json"), "glide: Missing argument 'fixations'."),
    (("plans", "-p", SORT6, "--limit"), "glide: Option '--limit' requires an argument."),
    (("import",), "glide: Missing command."),
    (("--bogus",), "glide: No such option: --bogus"),
]


@pytest.mark.parametrize(
    ("args", "line"), USAGE_ERRORS, ids=[" ".join(map(str, a)) for a, _ in USAGE_ERRORS]
)
def test_a_malformed_command_line_exits_2(args: tuple[str | Path, ...], line: str) -> None:
    done = glide(*args)
    assert done.returncode == 2, done.stderr
    assert _one_line(done.stderr).startswith(line)
    assert done.stdout == ""


def test_a_missing_required_option_of_ground_exits_2() -> None:
    done = glide("ground", FIXATIONS, "-p", TOWER5, "--table-radius", "0.6")
    assert done.returncode == 2
    assert _one_line(done.stderr) == "glide: Missing option '--out'."


BAD_VALUES = [
    (
        ("plans", "-p", SORT6, "--limit", "0"),
        "glide: Invalid value for '--limit': Input should be greater than or equal to 1",
    ),
    (
        ("plans", "-p", SORT6, "--limit", "x"),
        "glide: Invalid value for '--limit': Input should be a valid integer",
    ),
    (
        ("--time-limit", "nan", "plans", "-p", SORT6, "--count"),
        "glide: Invalid value for '--time-limit': nan is not a finite number (range (0, 86400] s)",
    ),
    (
        ("plans", "-d", TOWER, "-p", "no/such/problem.pddl", "--count"),
        "glide: no/such/problem.pddl: ",
    ),
]


@pytest.mark.parametrize(
    ("args", "line"), BAD_VALUES, ids=[" ".join(map(str, a)) for a, _ in BAD_VALUES]
)
def test_a_bad_value_exits_1(args: tuple[str | Path, ...], line: str) -> None:
    done = glide(*args)
    assert done.returncode == 1, done.stderr
    assert _one_line(done.stderr).startswith(line)


def test_good_values_still_run() -> None:
    done = glide("--time-limit", "5", "plans", "-p", SORT6, "--limit", "2")
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("\n") == 2


def test_no_arguments_prints_the_help_and_exits_0() -> None:
    done = glide()
    assert done.returncode == 0
    assert done.stderr.startswith("Usage: ") and "Commands:" in done.stderr


TABLES = [
    (
        ("--table-rect", "-1e308,-1e308,1e308,1e308"),
        "glide: Invalid value for '--table-rect': -1e+308 is outside the range [-100, 100] m",
    ),
    (
        ("--table-rect", "-1000,0,1,1"),
        "glide: Invalid value for '--table-rect': -1000 is outside the range [-100, 100] m",
    ),
    (
        ("--table-rect", "0,0,1e-9,1e-9"),
        "glide: Invalid value for '--table-rect': 1e-09 m by 1e-09 m: each side must be at "
        "least 0.01 m",
    ),
    (("--table-rect", "nan,0,1,1"), "glide: --table-rect must be four numbers"),
    (("--table-rect", "0,0,inf,1"), "glide: --table-rect must be four numbers"),
    (("--table-rect", "1,1,0,0"), "glide: --table-rect needs XMIN < XMAX and YMIN < YMAX"),
    (
        ("--table-radius", "1e308"),
        "glide: Invalid value for '--table-radius': 1e+308 is outside the range [0.01, 100] m",
    ),
    (
        ("--table-radius", "nan"),
        "glide: Invalid value for '--table-radius': nan is not a finite number",
    ),
    (
        ("--table-radius", "-inf"),
        "glide: Invalid value for '--table-radius': -inf is not a finite number",
    ),
]


@pytest.mark.parametrize(("table", "line"), TABLES, ids=[" ".join(t) for t, _ in TABLES])
def test_an_absurd_table_is_refused_in_one_line(
    tmp_path: Path, table: tuple[str, str], line: str
) -> None:
    out = tmp_path / "g.json"
    done = glide(*_ground(out, *table))
    assert done.returncode == 1, done.stderr
    assert _one_line(done.stderr).startswith(line)
    assert not out.exists()


def test_simulate_refuses_an_absurd_table_in_one_line(tmp_path: Path) -> None:
    done = glide("simulate", "-p", TOWER5, "--out", tmp_path / "s", "--table-radius", "inf")
    assert done.returncode == 1
    assert _one_line(done.stderr).startswith("glide: Invalid value for '--table-radius'")


def _failing_robot(plan: object, scene: object, options: dict[str, object]) -> object:
    step = backends.StepOutcome(1, "pick", "a", False, "gripper closed on nothing")
    return backends.ExecutionReport("pybullet", False, [step], message="step 1 failed")


def test_a_failed_robot_step_exits_3(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    grounded = tmp_path / "grounded.json"
    done = glide(*_ground(grounded, "--table-radius", "0.6"))
    assert done.returncode == 0, done.stderr
    monkeypatch.setitem(backends.BACKENDS, "pybullet", _failing_robot)
    done = glide("execute", grounded, "--backend", "pybullet")
    assert done.returncode == 3, done.stderr
    step, report = done.stdout.splitlines()
    assert step == "step  1 pick  a            FAIL gripper closed on nothing"
    assert json.loads(report)["success"] is False
