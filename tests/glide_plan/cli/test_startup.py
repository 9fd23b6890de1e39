"""Start-up: what each command imports (heavy dependencies only where they are used)."""

from __future__ import annotations

import json
import subprocess
import sys

from support.paths import DOMAINS, ROOT

HEAVY = ("numpy", "scipy", "unified_planning", "matplotlib", "dask", "pyperplan")

PROBE = """
import json, runpy, sys
sys.argv = ["glide", *sys.argv[1:]]
try:
    runpy.run_module("glide_plan", run_name="__main__")
except SystemExit:
    pass
print(json.dumps(sorted(m for m in {heavy!r} if m in sys.modules)), file=sys.stderr)
"""


def loaded(*args: str) -> list[str]:
    done = subprocess.run(
        [sys.executable, "-c", PROBE.format(heavy=HEAVY), *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    return list(json.loads(done.stderr.strip().splitlines()[-1]))


def test_help_imports_no_numpy_scipy_or_unified_planning() -> None:
    assert loaded("--help") == []


def test_plan_count_reads_pddl_without_unified_planning_or_matplotlib() -> None:
    got = loaded("plans", "-p", str(DOMAINS / "sort" / "problems" / "sort-4.pddl"), "--count")
    assert "unified_planning" not in got and "matplotlib" not in got and "scipy" not in got
    assert "pyperplan" in got  # the fast reader did the work


def test_help_loads_no_rich_nor_pydantic() -> None:
    # plain help: rich's import (markdown, syntax highlighting) was most of --help's time
    probe = PROBE.format(heavy=("rich", "pydantic"))
    done = subprocess.run(
        [sys.executable, "-c", probe, "--help"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert "Commands:" in done.stdout
    assert json.loads(done.stderr.strip().splitlines()[-1]) == []


def test_plan_listing_loads_no_rich_nor_numpy() -> None:
    # typer converts option values through pydantic (its public API has no other way):
    # pydantic is loaded; rich (help, progress bars) and numpy (sampling) are not
    probe = PROBE.format(heavy=("rich", "numpy", "matplotlib"))
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            probe,
            "plans",
            "-p",
            str(DOMAINS / "sort" / "problems" / "sort-4.pddl"),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert done.stdout.count("\n") == 24  # 4! plans listed
    assert json.loads(done.stderr.strip().splitlines()[-1]) == []
