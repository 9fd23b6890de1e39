"""perception's messages name Python parameters; the CLI shows the option that sets each."""

from __future__ import annotations

import ast
import re
from collections.abc import Callable
from pathlib import Path

import pytest

from glide_plan.cli.flags import FLAG_FOR_PARAMETER, flag_for, message_for
from perception.errors import OptionError
from perception.geometry.table import parse_table
from perception.recordings.recording import parse_surface_placement

ROOT = Path(__file__).resolve().parents[3]
OPTION = re.compile(r"--[a-z][a-z-]*")


def _perception_trees() -> list[tuple[Path, ast.Module]]:
    return [
        (path, ast.parse(path.read_text(encoding="utf-8")))
        for path in sorted((ROOT / "perception").rglob("*.py"))
    ]


def _named_parameters() -> set[str]:
    """Every ``parameter="..."`` of perception (call keywords and ``parameter`` attributes)."""
    names: set[str] = set()
    for _, tree in _perception_trees():
        for node in ast.walk(tree):
            if isinstance(node, ast.keyword) and node.arg == "parameter":
                if isinstance(node.value, ast.Constant) and isinstance(node.value.value, str):
                    names.add(node.value.value)
            elif (
                isinstance(node, ast.AnnAssign)
                and isinstance(node.target, ast.Name)
                and node.target.id == "parameter"
                and isinstance(node.value, ast.Constant)
            ):
                names.add(str(node.value.value))
    return names


def test_every_parameter_perception_names_has_its_option() -> None:
    named = _named_parameters()
    assert {"table", "table_radius_m", "table_rect", "fixations", "markers"} <= named
    assert sorted(named - set(FLAG_FOR_PARAMETER)) == []


def test_every_option_in_the_map_is_one_the_cli_defines() -> None:
    cli_text = "".join(
        p.read_text(encoding="utf-8") for p in sorted((ROOT / "glide_plan" / "cli").rglob("*.py"))
    )
    unknown = [
        option
        for flag in FLAG_FOR_PARAMETER.values()
        for option in OPTION.findall(flag)
        if f'"{option}"' not in cli_text
    ]
    assert unknown == []


def test_no_message_raised_in_perception_names_an_option() -> None:
    found = []
    for path, tree in _perception_trees():
        for node in ast.walk(tree):
            if not isinstance(node, ast.Raise) or node.exc is None:
                continue
            for part in ast.walk(node.exc):
                text = part.value if isinstance(part, ast.Constant) else None
                if isinstance(text, str) and OPTION.search(text):
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {text}")
    assert found == []


@pytest.mark.parametrize(
    ("raise_it", "api", "cli"),
    [
        (
            lambda: parse_table(None, None),
            "no table outline: give table=",
            "no table outline: give --table-radius R (metres) or --table-rect XMIN,YMIN,XMAX,YMAX",
        ),
        (
            lambda: parse_table(0.6, "0,0,1,1"),
            "two table outlines: give only one, table=",
            "two table outlines: give only one, --table-radius R (metres) or --table-rect "
            "XMIN,YMIN,XMAX,YMAX",
        ),
        (
            lambda: parse_table(None, "0,0,1"),
            "table_rect= must be four numbers XMIN,YMIN,XMAX,YMAX, got '0,0,1'",
            "--table-rect must be four numbers XMIN,YMIN,XMAX,YMAX, got '0,0,1'",
        ),
        (
            lambda: parse_surface_placement("0.5,0.5", "0,0", float("nan")),
            "surface_angle_deg= must be a number of degrees, got nan",
            "--surface-angle must be a number of degrees, got nan",
        ),
    ],
    ids=["no-table", "two-tables", "bad-rect", "bad-angle"],
)
def test_the_api_reads_the_parameter_the_cli_its_option(
    raise_it: Callable[[], object], api: str, cli: str
) -> None:
    with pytest.raises(OptionError) as caught:
        raise_it()
    assert str(caught.value) == api
    assert message_for(caught.value) == cli


def test_a_parameter_without_an_entry_is_spelled_as_an_option() -> None:
    assert flag_for("min_confidence") == "--min-confidence"
    assert message_for(OptionError("plain text")) == "plain text"
