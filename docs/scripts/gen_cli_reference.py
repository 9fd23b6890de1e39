"""Append every ``glide`` command, argument and option to ``reference/cli.md``.

The command tree is read from the ``glide`` entry point of ``pyproject.toml`` through
click's public interface (``list_commands``, ``get_command``, ``get_params``,
``get_help_record``), the same records ``glide CMD --help`` prints, so this page lists
what the code accepts: a command or option added, renamed or removed shows on the next
build.
"""

from __future__ import annotations

import importlib
import re
import sys
import tomllib
from pathlib import Path
from typing import Any

import mkdocs_gen_files

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:  # document this checkout's code, installed or not
    sys.path.insert(0, str(ROOT))

PAGE = "reference/cli.md"
#: "text  [default: 0; 0<=x<=20]": the trailing bracket click adds to a help record
_EXTRA = re.compile(r"\s*\[([^\[\]]*)\]\s*$")


def _entry_point() -> Any:
    """The click command behind the ``glide`` script of pyproject.toml."""
    import typer.main

    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    module, attr = scripts["glide"].split(":")
    return typer.main.get_command(getattr(importlib.import_module(module), attr))


def _md(text: str) -> str:
    """Plain help text made safe inside a Markdown table cell."""
    text = " ".join(text.split())
    return (
        text.replace("&", "&amp;")
        .replace("<", "&lt;")
        .replace(">", "&gt;")
        .replace("|", "\\|")
        .replace("*", "\\*")
    )


def _split(record: tuple[str, str]) -> tuple[str, str, str, str]:
    """A help record as (flags, value, help, extra): ``-p, --problem``, ``<path>``, ..."""
    names, text = record
    flags, _, value = names.partition(" <")
    value = f"<{value}" if value else ""
    extras = []
    while (found := _EXTRA.search(text)) is not None and found.group(1):
        extras.insert(0, found.group(1))
        text = text[: found.start()]
    return flags, value, text, "; ".join(extras)


def _code(text: str) -> str:
    return f"`{text}`" if text else ""


def _params_table(out: Any, params: list[Any], ctx: Any, kind: str) -> None:
    rows = [p for p in params if p.param_type_name == kind and not getattr(p, "hidden", False)]
    rows = [p for p in rows if p.name != "help" and p.get_help_record(ctx) is not None]
    if not rows:
        return
    heading = "Arguments" if kind == "argument" else "Options"
    out.write(f"**{heading}**\n\n| {kind} | value | meaning | default, range |\n")
    out.write("|---|---|---|---|\n")
    for param in rows:
        flags, value, text, extra = _split(param.get_help_record(ctx))
        if kind == "argument":
            flags = flags.upper()
        out.write(f"| {_code(flags)} | {_code(value)} | {_md(text)} | {_md(extra)} |\n")
    out.write("\n")


def _anchor(path: list[str]) -> str:
    return "-".join(path)


def _command(out: Any, command: Any, path: list[str], parent: Any, level: int) -> None:
    ctx = command.make_context(path[-1], [], parent=parent, resilient_parsing=True)
    title = " ".join(path)
    out.write(f"{'#' * level} `{title}` {{#{_anchor(path)}}}\n\n")
    for para in (command.help or "").strip().split("\n\n"):
        if para.strip():
            out.write(_md(para) + "\n\n")
    pieces = " ".join(command.collect_usage_pieces(ctx))
    out.write(f"```text\n{title} {pieces}\n```\n\n")
    params = command.get_params(ctx)
    _params_table(out, params, ctx, "argument")
    _params_table(out, params, ctx, "option")
    if hasattr(command, "list_commands"):
        names = command.list_commands(ctx)
        subs = [(name, command.get_command(ctx, name)) for name in names]
        out.write("**Commands**\n\n| command | what it does |\n|---|---|\n")
        for name, sub in subs:
            link = f"[`{title} {name}`](#{_anchor([*path, name])})"
            first = (sub.help or "").strip().split("\n\n")[0]
            out.write(f"| {link} | {_md(first)} |\n")
        out.write("\n")
        for name, sub in subs:
            # the commands of ``glide`` are siblings of it; those of a sub-group nest
            _command(out, sub, [*path, name], ctx, level if len(path) == 1 else level + 1)


with mkdocs_gen_files.open(PAGE, "a") as page:
    page.write("\n## Commands\n\n")
    page.write(
        "Generated from the command line itself when this site is built: the same "
        "text as `glide --help` and `glide COMMAND --help`. Every command also takes "
        "`--help`.\n\n"
    )
    _command(page, _entry_point(), ["glide"], None, 3)
