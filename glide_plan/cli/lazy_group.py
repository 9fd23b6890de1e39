"""A command group that imports a command's module only when that command runs.

``glide --help`` lists the commands from a static table of names and one-line helps,
so it imports none of them; ``glide CMD ...`` imports ``CMD``'s own module (its
typer app) and no other (click's lazy-loading group pattern, with typer building
each command from its annotated function as before).
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from difflib import get_close_matches
from typing import Any, ClassVar

from typer import _click
from typer.core import TyperCommand

from glide_plan.cli.coercion import install, install_all
from glide_plan.cli.limits import GlideGroup


class LazyGroup(GlideGroup):
    """A :class:`GlideGroup` whose commands are loaded on first use.

    Subclasses set :attr:`lazy_commands`: command name -> (module, one-line help).
    The module holds a ``typer.Typer`` named ``app`` defining that one command (or a
    sub-group). The help listing shows the table's one-line help (a test checks it
    against each command's own docstring).
    """

    lazy_commands: ClassVar[Mapping[str, tuple[str, str]]] = {}

    def __init__(self, **attrs: Any) -> None:
        super().__init__(**attrs)
        self._loaded: dict[str, _click.Command] = {}
        self._listing = False

    def list_commands(self, ctx: _click.Context) -> list[str]:
        """Command names in table order (then any added eagerly)."""
        return [*self.lazy_commands, *(n for n in self.commands if n not in self.lazy_commands)]

    def get_command(self, ctx: _click.Context, cmd_name: str) -> _click.Command | None:
        """The command ``cmd_name``, its module imported now (a stub while listing help)."""
        if cmd_name in self.commands:
            return self.commands[cmd_name]
        entry = self.lazy_commands.get(cmd_name)
        if entry is None:
            return None
        module, short_help = entry
        if self._listing:  # the group's help: the name and one line, nothing imported
            return TyperCommand(name=cmd_name, help=short_help, short_help=short_help)
        if cmd_name not in self._loaded:
            command = load_command(module, cmd_name)
            install_all(command, ctx)  # plain option values converted without pydantic
            self._loaded[cmd_name] = command
        return self._loaded[cmd_name]

    def get_params(self, ctx: _click.Context) -> list[_click.Parameter]:
        """The group's options (help and completion included), converted as its commands'."""
        params = super().get_params(ctx)
        install(params)
        return params

    def resolve_command(
        self, ctx: _click.Context, args: list[str]
    ) -> tuple[str | None, _click.Command | None, list[str]]:
        """The command named by ``args[0]``; an unknown name suggests the nearest ones."""
        try:
            return self._click_resolve_command(ctx, args)
        except _click.exceptions.UsageError as err:
            matches = get_close_matches(args[0], self.list_commands(ctx)) if args else []
            if self.suggest_commands and matches:
                names = ", ".join(f"{m!r}" for m in matches)
                err.message = f"{err.message.rstrip('.')}. Did you mean {names}?"
            raise

    def format_help(self, ctx: _click.Context, formatter: _click.HelpFormatter) -> None:
        """The group's help, its command listing taken from the static table."""
        self._listing = True
        try:
            super().format_help(ctx, formatter)
        finally:
            self._listing = False


def load_command(module: str, name: str) -> _click.Command:
    """The click command typer builds from the ``app`` of ``module``, named ``name``."""
    from typer.main import get_command

    command = get_command(importlib.import_module(module).app)
    command.name = name
    return command
