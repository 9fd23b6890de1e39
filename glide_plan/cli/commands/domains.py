"""``glide domains``: the bundled tasks and examples."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from glide_plan.cli.support import (
    command_app,
    reports_errors,
)
from perception.errors import OptionError

app = command_app()


@app.command("domains")
@reports_errors
def domains(
    copy_to: Annotated[
        Path | None,
        typer.Option("--copy", help="Copy the bundled domains and examples into this folder."),
    ] = None,
) -> None:
    """List the bundled tasks and examples, or copy them out to edit."""
    import shutil

    from glide_plan.task.bundled import bundled_domains, bundled_examples, bundled_folder

    if copy_to is not None:
        if copy_to.exists() and any(copy_to.iterdir()):
            raise OptionError(f"--copy: {copy_to} exists and is not empty")
        for name in ("domains", "examples"):
            shutil.copytree(
                bundled_folder(name),
                copy_to / name,
                ignore=shutil.ignore_patterns("__pycache__"),
            )
        typer.echo(f"copied the bundled domains and examples to {copy_to}", err=True)
        return
    for name, folder in bundled_domains().items():
        problems = sorted(p.stem for p in (folder / "problems").glob("*.pddl"))
        typer.echo(f"{name}: {folder}  ({len(problems)} problems: {', '.join(problems)})")
    for name, folder in bundled_examples().items():
        typer.echo(f"example {name}: {folder}")
