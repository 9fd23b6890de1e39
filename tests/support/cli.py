"""``glide`` run in the test's own process, reported as a subprocess would report it."""

from __future__ import annotations

import traceback
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class CliRun:
    """The outcome of one ``glide`` command, as a subprocess would report it."""

    returncode: int
    stdout: str
    stderr: str


def run_glide(*args: str | Path) -> CliRun:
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
