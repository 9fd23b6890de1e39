"""The quick form of the CLI fuzz run (CI): a few dozen cases, every one must end well.

Each case runs ``glide`` as a subprocess in a fresh work folder (see ``harness.py``);
every outcome must be ``ok`` (exit 0, valid output) or ``error`` (exit 1, one
``glide:`` line, nothing written). The long form is ``python tools/fuzz_cli.py``.
"""

from __future__ import annotations

from fuzz.corpus import quick_cases
from fuzz.harness import GOOD, run_cases, summarise


def test_quick_fuzz() -> None:
    cases = quick_cases()
    assert len(cases) >= 24
    results = run_cases(cases, timeout_s=20.0, jobs=2)
    failures = [r for r in results if r.outcome not in GOOD]
    assert not failures, summarise(results)
    # the corpus is not vacuous: its bad inputs were refused, its valid ones ran
    outcomes = {r.outcome for r in results}
    assert "error" in outcomes
