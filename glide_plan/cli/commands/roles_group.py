"""``glide roles suggest``: a draft roles file guessed from a domain."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from glide_plan.cli.support import command_app, reports_errors

app = command_app(help="Write a draft roles.toml for a domain: which parameter moves, where to.")


@app.callback()
def roles() -> None:
    """Write a draft roles.toml for a domain: which parameter moves, where to."""


@app.command("suggest")
@reports_errors
def suggest(
    domain: Annotated[Path, typer.Option("-d", "--domain", help="The PDDL domain.")],
    problem: Annotated[
        Path | None,
        typer.Option("-p", "--problem", help="A problem of the domain, read to check the draft."),
    ] = None,
    out: Annotated[
        Path | None, typer.Option("-o", "--out", help="Write here (default: standard output).")
    ] = None,
) -> None:
    """Guess each action's object, location and item looked at, one comment per guess."""
    from glide_plan.pddl.roles_suggest import suggest_roles
    from perception.io.files import atomic_write_text

    text = suggest_roles(domain)
    if problem is not None:  # the draft must read against the task
        import tempfile

        from glide_plan.pddl.reader import read_task
        from glide_plan.pddl.roles import read_roles

        task = read_task(domain, problem)
        with tempfile.TemporaryDirectory() as tmp:
            draft = Path(tmp) / "roles.toml"
            draft.write_text(text)
            read_roles(draft, task.action_parameters())
    if out is None:
        typer.echo(text, nl=False)
        return
    atomic_write_text(out, text)
    typer.echo(f"wrote {out}: check each guess", err=True)
