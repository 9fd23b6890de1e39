"""The ``glide`` group loads a command's module only when that command runs.

``glide --help`` lists the commands from a static table (``glide_plan.cli.app.COMMANDS``);
these tests keep that table in step with the commands themselves, check that every
command's help still lists its options, and that a run imports no other command.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from glide_plan.cli.app import COMMANDS, app
from glide_plan.cli.lazy_group import load_command

runner = CliRunner()

#: Options each command had before its module was split out (each must stay listed;
#: a command may gain options).
OPTIONS_BEFORE = {
    (): "--help --install-completion --show-completion --time-limit --verbose --version",
    ("plans",): "--count --domain --help --json --limit --max-states --problem --roles "
    "--sample --seed --slack",
    ("ground",): "--appearance --attributes --beam --domain --estimate --figure --help "
    "--method --no-places --out --params --places --problem --roles --samples --seed "
    "--slack --table-radius --table-rect",
    ("schema",): "--help --out",
    ("simulate",): "--count --distractors --domain --glances --help --keep-out --no-drift "
    "--out --plan-index --problem --rate --roles --seed --table-radius --table-rect",
    ("evaluate",): "--beam --dask --figure --grounded-dir --help --json --leave-one-out "
    "--method --params --role-prior --samples --scheduler --workers",
    ("fit",): "--help --method --only --out --params --role-prior",
    ("execute",): "--backend --frame-id --help --max-sigma --no-refine --object-size --out "
    "--scene --strict --table-pose",
    ("domains",): "--copy --help",
    ("learn",): "--attributes --camera --fixations --frames --help --image --out",
    ("import",): "--help",
    ("import", "gaipat"): "--domain --help --min-confidence --out --setup",
    ("import", "neon-native"): "--fixations --help --out",
    ("import", "tobii"): "--figure --fixations --help --markers --no-figure --out --poses",
}


def _help(*command: str) -> str:
    result = runner.invoke(app, [*command, "--help"], env={"COLUMNS": "250"})
    assert result.exit_code == 0, result.output
    return result.stdout


@pytest.mark.parametrize("command", list(OPTIONS_BEFORE), ids=" ".join)
def test_help_of_each_command_lists_its_options(command: tuple[str, ...]) -> None:
    shown = _help(*command)
    for option in OPTIONS_BEFORE[command].split():
        assert f" {option} " in shown, f"glide {' '.join(command)} --help lacks {option}"
    if command:  # completion is the group's, not each command's
        assert "--install-completion" not in shown


@pytest.mark.parametrize("name", list(COMMANDS))
def test_help_lists_every_option_the_command_parses(name: str) -> None:
    command = load_command(COMMANDS[name][0], name)
    shown = _help(name)
    for param in command.params:
        for opt in [*param.opts, *param.secondary_opts]:
            if opt.startswith("--"):
                assert f" {opt} " in shown, f"glide {name} --help lacks {opt}"


@pytest.mark.parametrize("name", list(COMMANDS))
def test_group_help_line_is_the_commands_own(name: str) -> None:
    module, listed = COMMANDS[name]
    command = load_command(module, name)
    assert command.name == name
    own = (command.help or "").strip().splitlines()[0]
    assert listed == own, f"COMMANDS['{name}'] says {listed!r}, the command says {own!r}"
    commands = _help().split("\nCommands:\n", 1)[1]
    assert f" {name} {listed} " in f" {' '.join(commands.split())} ", commands


def _modules_after(*args: str) -> list[str]:
    """The ``glide_plan.cli`` modules a fresh interpreter imports to run ``glide ARGS``."""
    probe = (
        "import json, sys\n"
        "from glide_plan.cli.app import app\n"
        "try:\n"
        "    app(sys.argv[1:])\n"
        "except SystemExit:\n"
        "    pass\n"
        "sys.stdout = sys.__stdout__\n"
        "mods = sorted(m for m in sys.modules if m.startswith('glide_plan.cli.') and m not in ('glide_plan.cli.app', 'glide_plan.cli.commands'))\n"
        "print('\\n' + json.dumps(mods))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe, *args], capture_output=True, text=True, check=True
    )
    loaded: list[str] = json.loads(done.stdout.strip().splitlines()[-1])
    return loaded


SHARED = ["glide_plan.cli.lazy_group", "glide_plan.cli.limits"]


def test_group_help_imports_no_command() -> None:
    assert _modules_after("--help") == SHARED


def test_a_command_imports_only_its_own_module() -> None:
    assert _modules_after("plans", "--help") == sorted(
        [*SHARED, "glide_plan.cli.commands.plans", "glide_plan.cli.support"]
    )
    assert "glide_plan.cli.commands.ground" not in _modules_after("domains")


def test_unknown_command_suggests_the_nearest() -> None:
    result = runner.invoke(app, ["plan"])
    assert result.exit_code == 2
    assert result.stderr.strip() == "glide: No such command 'plan'. Did you mean 'plans', 'learn'?"
