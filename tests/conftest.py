from __future__ import annotations

import os
import traceback
from dataclasses import dataclass
from pathlib import Path

import pytest
from hypothesis import settings

# The Hypothesis properties run the same examples every time (CI must not fail on a
# draw it never made before); HYPOTHESIS_PROFILE=random explores new ones.
settings.register_profile("repeatable", derandomize=True, database=None)
settings.register_profile("random")
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))

ROOT = Path(__file__).resolve().parent.parent
DOMAINS = ROOT / "domains"
DATA = Path(__file__).resolve().parent / "data"


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--slow", action="store_true", default=False, help="run slow tests")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--slow"):
        return
    skip = pytest.mark.skip(reason="slow: run with --slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


def domain_dirs() -> list[Path]:
    return sorted(p for p in DOMAINS.iterdir() if (p / "domain.pddl").exists())


def all_problems() -> list[tuple[Path, Path]]:
    """Every bundled (domain, problem) pair: the data-driven tests run on all of them."""
    return [
        (d / "domain.pddl", p)
        for d in domain_dirs()
        for p in sorted((d / "problems").glob("*.pddl"))
    ]


@dataclass(frozen=True)
class CliRun:
    """The outcome of one ``glide`` command, as a subprocess would report it."""

    returncode: int
    stdout: str
    stderr: str


def run_glide(*args: str) -> CliRun:
    """Run ``glide ARGS`` in this process (the CLI's real code, without a new interpreter).

    An exception that escaped the CLI (a bug: a traceback for the user) is returned as
    its traceback on stderr with return code 99, so a test asserting one clean line
    fails on it. The subprocess runs of every command are in ``test_cli_smoke.py``.
    """
    from typer.testing import CliRunner

    from glide_plan.cli.app import app
    from glide_plan.planning import budget

    limit_s = budget.default_time_limit_s()  # ``--time-limit`` sets it for the process
    try:
        result = CliRunner().invoke(app, [str(a) for a in args])
    finally:
        budget.set_default_time_limit(limit_s)
    stderr = result.stderr
    code = result.exit_code
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        stderr += "".join(traceback.format_exception(result.exception))
        code = 99
    return CliRun(code, result.stdout, stderr)
