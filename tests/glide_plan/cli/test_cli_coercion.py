"""The light option conversion gives typer's own result or message, on every option.

``glide_plan.cli.coercion`` converts plain option values without pydantic; any value
it does not take as plain goes to typer's conversion. These tests run both on each
option of each command over plain, odd and wrong values and compare.
"""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Any, get_args, get_origin

import pytest
from typer import _click
from typer._coercion import build_runtime_param
from typer.core import _TyperParameter
from typer.testing import CliRunner

from glide_plan.cli.app import COMMANDS, app
from glide_plan.cli.coercion import LightRuntimeParam, install
from glide_plan.cli.lazy_group import load_command

HERE = Path(__file__)


def _commands() -> list[tuple[str, _click.Command]]:
    found = []
    for name, (module, _) in COMMANDS.items():
        command = load_command(module, name)
        found.append((name, command))
        for sub_name, sub in getattr(command, "commands", {}).items():
            found.append((f"{name} {sub_name}", sub))
    return found


def _probes(annotation: Any, param: _TyperParameter) -> list[Any]:
    if get_origin(annotation) is list:
        return [("a.csv", "b.csv"), [], ("",), (str(HERE),), "a.csv"]
    if annotation is bool:
        return [True, False, "true", "no", ""]
    if annotation is int:
        return ["0", "1", "-1", "7", "007", "+3", " 5", "1e3", "1.0", "abc", "", "9" * 25, 3]
    if annotation is float:
        return ["0", "1.5", "-2.25", ".5", "5.", "1e3", "1E-2", "nan", "inf", "-inf", "abc", ""]
    if annotation is str:
        return ["abc", "", "x y", "0,0"]
    if annotation is Path:
        return ["x.pddl", "-", str(HERE), str(HERE.parent), "", "no/such/file.csv"]
    if isinstance(annotation, type) and issubclass(annotation, enum.Enum):
        members = list(annotation)
        return [m.value for m in members] + [m.value.upper() for m in members] + ["nope", 1]
    return []


def _outcome(run: Any, value: Any, param: _TyperParameter, ctx: _click.Context) -> Any:
    try:
        got = run._coerce_value(value, param=param, ctx=ctx)
        return ("ok", type(got).__name__, repr(got))  # repr: nan equals nan
    except Exception as err:  # the message a user would see
        msg = err.format_message() if isinstance(err, _click.ClickException) else str(err)
        return ("error", type(err).__name__, msg)


CASES = [
    (f"{name} --{p.name}", command, p)
    for name, command in _commands()
    for p in command.params
    if isinstance(p, _TyperParameter)
]


@pytest.mark.parametrize(("label", "command", "param"), CASES, ids=[c[0] for c in CASES])
def test_light_conversion_equals_typers(
    label: str, command: _click.Command, param: _TyperParameter
) -> None:
    descriptor = param.type_descriptor
    ctx = _click.Context(command)
    own = build_runtime_param(descriptor)
    light = LightRuntimeParam(
        parameter_info=descriptor.parameter_info,
        annotation=descriptor.annotation,
        descriptor=descriptor,
    )
    annotation = descriptor.annotation
    probes = _probes(annotation, param)
    if descriptor.parameter_info.min is not None or descriptor.parameter_info.max is not None:
        info = descriptor.parameter_info
        probes += [str(b + d) for b in (info.min, info.max) if b is not None for d in (-1, 0, 1)]
    if param.default is not None and not callable(param.default):
        probes.append(param.default)
    assert probes or get_args(annotation), f"{label}: no probe values for {annotation!r}"
    for value in probes:
        assert _outcome(light, value, param, ctx) == _outcome(own, value, param, ctx), (
            f"{label} = {value!r}"
        )


PLAIN = {int: "3", float: "0.25", str: "abc", Path: "x.pddl", bool: True}


def test_plain_values_are_converted_without_typers_adapters() -> None:
    (command,) = [c for n, c in _commands() if n == "plans"]
    ctx = _click.Context(command)
    for param in command.params:
        assert isinstance(param, _TyperParameter)
        descriptor = param.type_descriptor
        light = LightRuntimeParam(
            parameter_info=descriptor.parameter_info,
            annotation=descriptor.annotation,
            descriptor=descriptor,
        )
        light._coerce_value(PLAIN[descriptor.annotation], param=param, ctx=ctx)
        assert light.fallback == [], param.name  # typer's conversion was not needed


def test_every_command_option_gets_the_light_conversion() -> None:
    # the commands as they run: loaded through the group
    runner = CliRunner()
    assert runner.invoke(app, ["plans", "--help"]).exit_code == 0
    for name, command in _commands():
        params = [p for p in command.params if isinstance(p, _TyperParameter)]
        fresh = [p for p in params if p._runtime_param is None]
        assert install(fresh) == len(fresh), name
        assert all(isinstance(p._runtime_param, LightRuntimeParam) for p in params), name


def test_plans_bad_values_keep_typers_messages(tmp_path: Path) -> None:
    runner = CliRunner()
    sort6 = Path(__file__).parents[3] / "domains" / "sort" / "problems" / "sort-6.pddl"
    bad = runner.invoke(app, ["plans", "-p", str(sort6), "--limit", "0"])
    assert bad.exit_code == 1
    assert bad.stderr.strip() == (
        "glide: Invalid value for '--limit': Input should be greater than or equal to 1"
    )
    bad = runner.invoke(app, ["plans", "-p", str(sort6), "--limit", "x"])
    assert "Input should be a valid integer" in bad.stderr
    bad = runner.invoke(app, ["--time-limit", "nan", "plans", "-p", str(sort6), "--count"])
    assert bad.stderr.strip() == (
        "glide: Invalid value for '--time-limit': nan is not a finite number (range (0, 86400] s)"
    )
    ok = runner.invoke(app, ["--time-limit", "5", "plans", "-p", str(sort6), "--limit", "2"])
    assert ok.exit_code == 0 and ok.stdout.count("\n") == 2
