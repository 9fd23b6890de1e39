"""The ``glide`` command line: the group, its options, and which module holds each command.

Each command lives in its own module (``glide_plan.cli.commands.<name>``: parse the
options, call one API function, write) and is imported only when it runs; ``glide
--help`` lists the commands from :data:`COMMANDS` without importing any
(:class:`~glide_plan.cli.lazy_group.LazyGroup`). Help is plain text (typer's rich
markup off: text in square brackets shows as written, and ``--help`` imports no rich).
A :class:`~perception.errors.GlideError` becomes one line on stderr and exit code 1;
anything else is a bug and keeps its traceback (:mod:`glide_plan.cli.support`); a
malformed command line is one line and exit code 2 (:mod:`glide_plan.cli.limits`).
The work itself lives in the API (:mod:`glide_plan`): :mod:`~glide_plan.task.loading`,
:mod:`~glide_plan.jobs.ground_demo`, :mod:`~glide_plan.jobs.demo_jobs`,
:mod:`~glide_plan.execution.targets`, :mod:`~glide_plan.execution.backends`.
"""

from __future__ import annotations

import logging
from typing import Annotated

import typer

from glide_plan import __version__
from glide_plan.cli import limits as lim
from glide_plan.cli.lazy_group import LazyGroup

#: Every command: name -> (the module whose ``app`` defines it, its one-line help).
#: A new command: a module with its typer ``app``, and a line here (a test checks
#: that the help here is the first line of the command's own).
COMMANDS: dict[str, tuple[str, str]] = {
    "plans": (
        "glide_plan.cli.commands.plans",
        "List the plan set P_T of a task as (action object location) steps.",
    ),
    "ground": (
        "glide_plan.cli.commands.ground",
        "Ground a fixation program against a task: bind every plan symbol to an instance.",
    ),
    "live": (
        "glide_plan.cli.commands.live",
        "Ground while the person works: the step under way, the plan so far, the next target.",
    ),
    "schema": (
        "glide_plan.cli.commands.schema",
        "Print the JSON schema of a document GLIDE writes (default: the grounded plan).",
    ),
    "simulate": (
        "glide_plan.cli.commands.simulate",
        "Simulate a demonstration: fixations.csv, truth.json and scene.json in OUT.",
    ),
    "evaluate": (
        "glide_plan.cli.commands.evaluate",
        "Ground every demonstration in FOLDER and score it against its ground truth.",
    ),
    "fit": (
        "glide_plan.cli.commands.fit",
        "Learn lambda_m, lambda_s and the robust model's parameters from labelled demos.",
    ),
    "execute": (
        "glide_plan.cli.commands.execute",
        "Turn a grounded plan into robot pick/place targets and execute them.",
    ),
    "export": (
        "glide_plan.cli.commands.export",
        "Export a grounded plan for other tools (a ROS 2 bag).",
    ),
    "view": (
        "glide_plan.cli.commands.view",
        "Show a demonstration in Foxglove: gaze, steps, instances, targets, scene video.",
    ),
    "domains": (
        "glide_plan.cli.commands.domains",
        "List the bundled tasks and examples, or copy them out to edit.",
    ),
    "learn": (
        "glide_plan.cli.commands.learn",
        "Learn what each grounded instance looks like: colour, size, mean crop, Fig. 8.",
    ),
    "roles": (
        "glide_plan.cli.commands.roles_group",
        "Write a draft roles.toml for a domain: which parameter moves, where to.",
    ),
    "import": (
        "glide_plan.cli.commands.import_group",
        "Import recordings of other formats as GLIDE demonstrations.",
    ),
}


class GlideCommands(LazyGroup):
    """The ``glide`` group: the commands of :data:`COMMANDS`, each loaded when it runs."""

    lazy_commands = COMMANDS


app = typer.Typer(
    name="glide",
    help="GLIDE: ground PDDL plan symbols to table-top instances from eye-tracking demos.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    cls=GlideCommands,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"glide {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    verbose: Annotated[bool, typer.Option("--verbose", "-v", help="Log progress details.")] = False,
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Print the version."),
    ] = False,
    time_limit: Annotated[
        float,
        typer.Option(
            "--time-limit",
            callback=lim.in_range(0.0, lim.MAX_TIME_LIMIT_S, lo_open=True, unit="s"),
            help="CPU seconds a plan-set search may take; predicted to take longer: stops early.",
        ),
    ] = lim.DEFAULT_TIME_LIMIT_S,
) -> None:
    """GLIDE command line."""
    from glide_plan.planning.budget import set_default_time_limit  # light: os, time, resource

    set_default_time_limit(time_limit)  # every run sets it (in-process runs share it)
    logging.basicConfig(
        level=logging.INFO if verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    # numpy's RuntimeWarnings go to the log (shown with -v), not as stray stderr lines
    logging.captureWarnings(True)
    logging.getLogger("py.warnings").setLevel(logging.INFO if verbose else logging.ERROR)
