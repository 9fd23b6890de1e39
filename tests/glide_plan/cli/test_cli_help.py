"""What ``glide <command> --help`` shows: option help as written, flags without a value.

Help is plain text: a TOML table written in an option's help (``[tags]``, ``[colour]``)
shows as written, and a flag (``--no-drift``) is listed alone, with no placeholder
suggesting it takes a value.
"""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from support.cli import run_glide
from support.paths import ROOT

from glide_plan.cli.app import COMMANDS
from glide_plan.cli.lazy_group import load_command


def _help(*command: str) -> str:
    done = run_glide(*command, "--help")
    assert done.returncode == 0, done.stderr
    return done.stdout


def _flat(text: str) -> str:
    """The help with its line wrapping undone."""
    return " ".join(text.split())


def _every_command() -> list[tuple[str, ...]]:
    found: list[tuple[str, ...]] = [()]
    for name, (module, _) in COMMANDS.items():
        found.append((name,))
        command = load_command(module, name)
        found += [(name, sub) for sub in getattr(command, "commands", {})]
    return found


@pytest.mark.parametrize("command", _every_command(), ids=lambda c: " ".join(c) or "glide")
def test_no_flag_shows_a_value_placeholder(command: tuple[str, ...]) -> None:
    shown = _help(*command)
    assert "<bool>" not in shown
    assert "[default: False]" not in shown and "[default: True]" not in shown


def test_a_flag_is_listed_alone() -> None:
    shown = _help("simulate")
    assert re.search(r"^  --no-drift {2,}No view-ray drift at the tower\.$", shown, re.M), shown
    shown = _help("import", "tobii")
    assert re.search(r"^  --figure / --no-figure {2,}With --markers", shown, re.M), shown


@pytest.mark.parametrize("importer", ["neon", "pupil-player", "tobii", "tobii-pro-lab"])
def test_markers_help_shows_its_toml_table(importer: str) -> None:
    shown = _flat(_help("import", importer))
    assert "(TOML: family, size_m, [tags] id = [x_m, y_m, yaw_deg]): map gaze onto" in shown


def test_attributes_help_shows_its_toml_table() -> None:
    assert '(TOML: [colour] c1 = "red")' in _flat(_help("ground"))
    assert '(TOML: [colour] blue-1 = "blue"); each must be seen' in _flat(_help("learn"))


def test_the_installed_command_shows_the_same_help() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "glide_plan", "import", "tobii", "--help"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "[tags] id = [x_m, y_m, yaw_deg]" in _flat(done.stdout)
    assert "<bool>" not in done.stdout
