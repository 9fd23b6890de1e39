"""Option values converted without pydantic where that is plainly the same conversion.

typer (0.29) converts every option value, defaults included, through a pydantic
``TypeAdapter`` built for that option: importing pydantic's schema machinery and
building the adapters costs about 0.1 s CPU per process, as much as a whole small
``glide plans`` run. :class:`LightRuntimeParam` converts the plain cases itself (an
``int`` written in decimal digits, a decimal ``float``, a ``str``, a path, an enum
member's name, lists of those) and hands every other value to typer's own
conversion, so an odd or wrong value gets exactly typer's result or message
(``tests/glide_plan/test_cli_coercion.py`` compares the two on every option of
every command). This module alone would fall back to typer's own conversion where
typer's internals are not as expected, but the CLI as a whole needs typer 0.29.x
(:mod:`glide_plan.cli.lazy_group` and :mod:`glide_plan.cli.limits` import its vendored
click, ``typer._click``), which is why ``pyproject.toml`` pins ``typer>=0.29,<0.30``.
"""

from __future__ import annotations

import enum
import logging
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, get_args, get_origin

if TYPE_CHECKING:
    from typer import _click

logger = logging.getLogger(__name__)

_INT = re.compile(r"-?(0|[1-9][0-9]{0,17})")
_FLOAT = re.compile(r"-?([0-9]{1,18}(\.[0-9]{0,18})?|\.[0-9]{1,18})([eE][-+]?[0-9]{1,2})?")

try:  # typer's runtime-coercion layer (typer >= 0.29)
    from typer._coercion import RuntimeParam, build_runtime_param
    from typer._param_types import coerce_cli_choice, coerce_cli_path
    from typer.core import _TyperParameter
except ImportError:  # another typer: its own conversion throughout
    RuntimeParam = None  # type: ignore[assignment,misc]


def _leaf(annotation: Any, info: Any, value: Any, param: Any, ctx: Any) -> Any:
    """``value`` converted to ``annotation``; raises ``_Delegate`` if not a plain case."""
    if annotation is bool:
        if isinstance(value, bool):
            return value
    elif annotation is int:
        if isinstance(value, str) and _INT.fullmatch(value):
            value = int(value)
        low_ok = info.min is None or (type(value) is int and value >= info.min)
        high_ok = info.max is None or (type(value) is int and value <= info.max)
        if type(value) is int and info.clamp is not True and low_ok and high_ok:
            return value
    elif annotation is float:
        if isinstance(value, str) and _FLOAT.fullmatch(value):
            value = float(value)
        if type(value) is float and info.min is None and info.max is None:
            return value
    elif annotation is str:
        if isinstance(value, str):
            return value
    elif isinstance(annotation, type) and issubclass(annotation, enum.Enum):
        if isinstance(value, str | annotation):
            return coerce_cli_choice(
                value, choices=list(annotation), case_sensitive=info.case_sensitive, ctx=ctx
            )
    elif (
        annotation is Path
        and info.path_type in (None, Path)
        and isinstance(value, str)
        and value
        and "\x00" not in value
    ):  # the same checks as typer's (stat, readable), on the same Path
        return coerce_cli_path(Path(value), info, path_type=Path, param=param, ctx=ctx)
    raise _Delegate


class _Delegate(Exception):
    """Not a plain case: typer's own conversion decides."""


if RuntimeParam is not None:

    @dataclass(frozen=True)
    class LightRuntimeParam(RuntimeParam):
        """Plain values converted here, every other one by typer's own conversion.

        Attributes:
            fallback: typer's conversion of this option, built on first use.
        """

        descriptor: Any = None
        fallback: list[Any] = field(default_factory=list)

        def _coerce_value(self, value: Any, param: Any, ctx: Any) -> Any:
            annotation, info = self.annotation, self.parameter_info
            try:
                if get_origin(annotation) is list:
                    if not isinstance(value, list | tuple):
                        raise _Delegate
                    (item,) = get_args(annotation)
                    return [_leaf(item, info, v, param, ctx) for v in value]
                return _leaf(annotation, info, value, param, ctx)
            except Exception:  # not plain, or typer would say what is wrong: typer decides
                if not self.fallback:
                    self.fallback.append(build_runtime_param(self.descriptor))
                return self.fallback[0]._coerce_value(value, param=param, ctx=ctx)


def install(params: Sequence[_click.Parameter]) -> int:
    """Give each typer option or argument in ``params`` the light conversion.

    Returns:
        How many parameters got it (0 where typer is not the expected version).
    """
    if RuntimeParam is None:
        return 0
    n = 0
    for param in params:
        descriptor = getattr(param, "type_descriptor", None)
        if not isinstance(param, _TyperParameter) or descriptor is None:
            continue
        if getattr(param, "_runtime_param", "missing") is not None:
            continue  # not typer's lazy slot, or already built
        if descriptor.file_annotation is not None or descriptor.parameter_info.parser:
            continue
        param._runtime_param = LightRuntimeParam(
            parameter_info=descriptor.parameter_info,
            annotation=descriptor.annotation,
            descriptor=descriptor,
        )
        n += 1
    return n


def install_all(command: _click.Command, ctx: _click.Context) -> int:
    """:func:`install` on a command's parameters (its ``--help`` too) and its subcommands'."""
    n = install(command.get_params(ctx))
    for sub in getattr(command, "commands", {}).values():
        n += install_all(sub, ctx)
    return n
