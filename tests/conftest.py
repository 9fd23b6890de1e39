from __future__ import annotations

from pathlib import Path

import pytest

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
