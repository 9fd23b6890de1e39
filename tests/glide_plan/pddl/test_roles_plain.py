"""A plainly valid roles entry is read without pydantic, exactly as the file model reads it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from glide_plan.pddl.roles import ActionRoles, _plain_entry, action_roles
from glide_plan.pddl.roles_file import validate_action_roles

VALUES = st.one_of(
    st.sampled_from(["c", "?c", "", "object", "location", "OBJECT", "a b", "(x)", "place"]),
    st.text(max_size=70),
    st.integers(-2, 2),
    st.booleans(),
    st.floats(allow_nan=True),
    st.lists(st.text(max_size=3), max_size=2),
)
KEYS = st.sampled_from(["object", "location", "looks-at", "looks_at", "label", "moves", "extra"])


def _model(entry: dict[str, Any]) -> Any:
    try:
        model = validate_action_roles(entry)
    except ValueError as err:
        return ("error", str(err))
    return ActionRoles(model.object, model.location, model.looks_at, model.label, model.moves)


@given(entry=st.dictionaries(KEYS, VALUES, max_size=6))
def test_plain_entries_read_as_the_file_model_reads_them(entry: dict[str, Any]) -> None:
    plain = _plain_entry(entry)
    if plain is not None:
        assert plain == _model(entry)
    assert _outcome(entry) == _model(entry)


@given(
    obj=st.sampled_from(["c", "?c", "x"]),
    looks=st.sampled_from(["object", "location"]),
    label=st.one_of(st.none(), st.text(min_size=1, max_size=70)),
    moves=st.booleans(),
)
def test_valid_entries_of_every_shape(obj: str, looks: str, label: str | None, moves: bool) -> None:
    entry: dict[str, Any] = {"object": obj, "location": "t", "looks-at": looks, "moves": moves}
    if label is not None:
        entry["label"] = label
    assert _outcome(entry) == _model(entry)


def _outcome(entry: dict[str, Any]) -> Any:
    try:
        return action_roles(entry)
    except ValueError as err:
        return ("error", str(err))


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ({"location": "t", "looks-at": "object"}, "object: Field required"),
        ({"object": "c", "location": "t", "looks-at": "hand"}, "looks-at: Input should be"),
        ({"object": "c", "location": "t", "looks-at": "object", "label": "a b"}, "label: String"),
        ({"object": 1, "location": "t", "looks-at": "object"}, "object: Input should be a valid"),
    ],
)
def test_other_entries_get_the_file_models_message(entry: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        action_roles(entry)


def test_reading_the_bundled_roles_loads_no_pydantic() -> None:
    probe = (
        "import sys\n"
        "from glide_plan.pddl.reader import read_task\n"
        "from glide_plan.pddl.roles import read_roles\n"
        "from support.paths import DOMAINS\n"
        "d = DOMAINS / 'tower'\n"
        "t = read_task(d / 'domain.pddl', d / 'problems' / 'tower-5.pddl')\n"
        "read_roles(d / 'roles.toml', t.action_parameters())\n"
        "print('pydantic' in sys.modules)\n"
    )
    tests = str(Path(__file__).parents[2])
    env = {**os.environ, "PYTHONPATH": tests}
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, env=env
    )
    assert done.stdout.strip() == "False"
