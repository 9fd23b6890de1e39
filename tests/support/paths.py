"""The repository's folders the tests read, and the bundled tasks."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOMAINS = ROOT / "domains"
DATA = ROOT / "tests" / "data"


def domain_dirs() -> list[Path]:
    return sorted(p for p in DOMAINS.iterdir() if (p / "domain.pddl").exists())


def all_problems() -> list[tuple[Path, Path]]:
    """Every bundled (domain, problem) pair: the data-driven tests run on all of them."""
    return [
        (d / "domain.pddl", p)
        for d in domain_dirs()
        for p in sorted((d / "problems").glob("*.pddl"))
    ]
