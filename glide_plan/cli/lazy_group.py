"""A command group that imports a command's module only when that command runs.

``glide --help`` lists the commands from a static table of names and one-line helps,
so it imports none of them; ``glide CMD ...`` imports ``CMD``'s own module (its
typer app) and no other. This is click's documented lazy-loading pattern on typer's
public group class (:class:`typer.core.TyperGroup`): :meth:`LazyGroup.list_commands`
names the commands, :meth:`LazyGroup.get_command` imports one on demand, and typer
builds it from its annotated function (:func:`typer.main.get_command`).
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from difflib import get_close_matches
from typing import Any, ClassVar

from typer.core import TyperCommand, TyperGroup

from glide_plan.cli.limits import GlideGroup


class LazyGroup(GlideGroup):
    """A :class:`GlideGroup` whose commands are loaded on first use.

    Subclasses set :attr:`lazy_commands`: command name -> (module, one-line help).
    The module holds a ``typer.Typer`` named ``app`` defining that one command (or a
    sub-group). The help listing shows the table's one-line help (a test checks it
    against each command's own docstring).
    """

    lazy_commands: ClassVar[Mapping[str, tuple[str, str]]] = {}

    def list_commands(self, ctx: Any) -> list[str]:
        """Command names in table order (then any added eagerly)."""
        return [*self.lazy_commands, *(n for n in self.commands if n not in self.lazy_commands)]

    def get_command(self, ctx: Any, cmd_name: str) -> Any:
        """The command ``cmd_name``, its module imported now; ``None`` if there is none."""
        if cmd_name not in self.commands and cmd_name in self.lazy_commands:
            self.add_command(load_command(self.lazy_commands[cmd_name][0], cmd_name))
        return self.commands.get(cmd_name)

    def resolve_command(self, ctx: Any, args: list[str]) -> Any:
        """The command named by ``args[0]``; an unknown name suggests the nearest ones."""
        name = args[0] if args else ""
        if (
            name
            and not name.startswith("-")
            and not ctx.resilient_parsing
            and self.get_command(ctx, name) is None
        ):
            message = f"No such command {name!r}."
            matches = get_close_matches(name, self.list_commands(ctx))
            if self.suggest_commands and matches:
                message = f"{message[:-1]}. Did you mean {', '.join(map(repr, matches))}?"
            ctx.fail(message)
        return super().resolve_command(ctx, args)

    def format_commands(self, ctx: Any, formatter: Any) -> None:
        """The help's command listing, from the static table: no command imported."""
        rows = [(name, short_help) for name, (_, short_help) in self.lazy_commands.items()]
        rows += [
            (name, cmd.get_short_help_str())
            for name, cmd in self.commands.items()
            if name not in self.lazy_commands and not cmd.hidden
        ]
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)


def load_command(module: str, name: str) -> TyperCommand | TyperGroup:
    """The command typer builds from the ``app`` of ``module``, named ``name``.

    Raises:
        TypeError: ``module``'s ``app`` does not make a typer command or group.
    """
    from typer.main import get_command

    command = get_command(importlib.import_module(module).app)
    if not isinstance(command, TyperCommand | TyperGroup):
        raise TypeError(f"{module}.app makes a {type(command).__name__}, not a typer command")
    command.name = name
    return command
