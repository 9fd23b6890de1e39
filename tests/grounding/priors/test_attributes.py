"""Declared colours as evidence: the per-(step, symbol) term of the plan posterior."""

from __future__ import annotations

import math

import pytest

from grounding.priors.attributes import AppearanceEvidence, declared_colours
from perception.appearance.colour_classes import COLOUR_CLASSES


def test_declared_colours_from_facts() -> None:
    facts = [
        ("cube-colour", ["blue-1", "blue"]),
        ("colour", ["c1", "Red"]),
        ("on-table", ["blue-1", "table"]),
        ("bin-colour", ["x", "plaid"]),  # not a colour class
    ]
    assert declared_colours(facts, COLOUR_CLASSES) == {"blue-1": "blue", "c1": "red"}


def test_the_term_favours_the_symbol_of_the_seen_colour() -> None:
    def flat(symbol: str, group: tuple[int, ...]) -> float:
        return -1.0 * len(group)

    seen = [{"blue": 0.9, "cyan": 0.1}, None]
    ev = AppearanceEvidence(flat, {"blue-1": "blue", "red-1": "red"}, seen, len(COLOUR_CLASSES))
    k = len(COLOUR_CLASSES)
    assert ev.step_log_likelihood(0, "blue-1") == pytest.approx(math.log(0.95 * 0.9 + 0.05 / k))
    assert ev.step_log_likelihood(0, "red-1") == pytest.approx(math.log(0.05 / k))
    assert ev.step_log_likelihood(0, "plate") == pytest.approx(-math.log(k))  # undeclared
    assert ev.step_log_likelihood(1, "red-1") == 0.0  # nothing seen at step 1
    assert ev("blue-1", (0, 1)) > ev("red-1", (0, 1))
    assert ev("red-1", ()) == 0.0
