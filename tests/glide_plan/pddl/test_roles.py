from __future__ import annotations

from pathlib import Path

import pytest
from support.paths import DOMAINS, domain_dirs

from glide_plan.errors import RolesError
from glide_plan.pddl.reader import read_task
from glide_plan.pddl.roles import read_roles

TOWER = DOMAINS / "tower" / "domain.pddl"
TOWER5 = DOMAINS / "tower" / "problems" / "tower-5.pddl"


@pytest.fixture(scope="module")
def tower_params() -> dict[str, list[str]]:
    return read_task(TOWER, TOWER5).action_parameters()


@pytest.mark.parametrize("domain_dir", domain_dirs(), ids=lambda p: p.name)
def test_every_domain_has_complete_roles(domain_dir: Path) -> None:
    problem = sorted((domain_dir / "problems").glob("*.pddl"))[0]
    params = read_task(domain_dir / "domain.pddl", problem).action_parameters()
    roles = read_roles(domain_dir / "roles.toml", params)
    assert set(roles.actions) == set(params)
    for action, entry in roles.actions.items():
        assert entry.object in params[action]
        assert entry.location in params[action]


def _roles(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "roles.toml"
    path.write_text(text)
    return path


def test_tower_roles(tower_params: dict[str, list[str]]) -> None:
    roles = read_roles(DOMAINS / "tower" / "roles.toml", tower_params)
    assert roles.actions["pick"].looks_at == "object"
    assert roles.actions["stack"].looks_at == "location"
    assert roles.label("stack") == "place"


def test_unknown_action(tmp_path: Path, tower_params: dict[str, list[str]]) -> None:
    text = (
        DOMAINS / "tower" / "roles.toml"
    ).read_text() + '\n[grab]\nobject = "c"\nlocation = "t"\nlooks-at = "object"\n'
    with pytest.raises(RolesError, match=r"roles\.toml: action 'grab' is not in the domain"):
        read_roles(_roles(tmp_path, text), tower_params)


def test_unknown_parameter(tmp_path: Path, tower_params: dict[str, list[str]]) -> None:
    text = (
        (DOMAINS / "tower" / "roles.toml")
        .read_text()
        .replace('location = "a"', 'location = "?where"', 1)
    )
    with pytest.raises(
        RolesError,
        match=r"action 'place': location parameter '\?where' is not a parameter of the action \(parameters: \?c \?a\)",
    ):
        read_roles(_roles(tmp_path, text), tower_params)


def test_missing_entry(tmp_path: Path, tower_params: dict[str, list[str]]) -> None:
    text = (DOMAINS / "tower" / "roles.toml").read_text().split("[put-back]")[0]
    with pytest.raises(RolesError, match=r"roles\.toml: no entry for action 'put-back'"):
        read_roles(_roles(tmp_path, text), tower_params)


def test_missing_field_and_bad_looks_at(tmp_path: Path, tower_params: dict[str, list[str]]) -> None:
    text = (DOMAINS / "tower" / "roles.toml").read_text()
    no_object = text.replace('[pick]\nobject = "c"\n', "[pick]\n", 1)
    with pytest.raises(RolesError, match=r"action 'pick': object: Field required"):
        read_roles(_roles(tmp_path, no_object), tower_params)
    bad_look = text.replace('looks-at = "object"', 'looks-at = "hand"', 1)
    with pytest.raises(
        RolesError, match=r"action 'pick': looks-at: Input should be 'object' or 'location'"
    ):
        read_roles(_roles(tmp_path, bad_look), tower_params)


def test_toml_syntax_and_missing_file(tmp_path: Path, tower_params: dict[str, list[str]]) -> None:
    with pytest.raises(RolesError, match=r"roles\.toml: TOML syntax error"):
        read_roles(_roles(tmp_path, "[pick\nobject = c"), tower_params)
    with pytest.raises(RolesError, match=r"nothere\.toml: roles file not found"):
        read_roles(tmp_path / "nothere.toml", tower_params)
