from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

# The Hypothesis properties run the same examples every time (CI must not fail on a
# draw it never made before); HYPOTHESIS_PROFILE=random explores new ones. No
# per-example deadline: on a loaded two-core machine a 200 ms deadline fails examples
# that are correct, only slow to schedule.
settings.register_profile("repeatable", derandomize=True, database=None, deadline=None)
settings.register_profile("random", deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--slow", action="store_true", default=False, help="run slow tests")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--slow"):
        return
    skip = pytest.mark.skip(reason="slow: run with --slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def grounded_tower5(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``grounded.json`` of the README's first command (tower-5, a 0.6 m round table)."""
    from support.cli import run_glide
    from support.paths import DOMAINS, ROOT

    out = tmp_path_factory.mktemp("tower5") / "grounded.json"
    done = run_glide(
        "ground", ROOT / "examples" / "tower-5" / "fixations.csv",
        "--domain", DOMAINS / "tower" / "domain.pddl",
        "--problem", DOMAINS / "tower" / "problems" / "tower-5.pddl",
        "--table-radius", "0.6", "--out", out,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return out
