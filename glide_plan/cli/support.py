"""What every ``glide`` command shares: the error wrapper, exit codes, options, progress, output.

A :class:`~perception.errors.GlideError` becomes one line on stderr and exit code 1;
anything else is a bug and keeps its traceback. Commands in other modules
(``glide import``, ``glide learn``) use the same pieces.
"""

from __future__ import annotations

import contextlib
import enum
import functools
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, TypeVar

import typer

from glide_plan.cli import limits as lim
from perception.errors import GlideError

if TYPE_CHECKING:
    from grounding.model.params import ModelParams

F = TypeVar("F", bound=Callable[..., Any])

#: Exit codes: 0 done; 1 the input (a file, an option) is wrong, in one line on stderr;
#: 2 the command line itself is malformed (an unknown option, a missing argument: one
#: line too, see :class:`glide_plan.cli.limits.GlideGroup`); 3 the robot failed a step (``glide
#: execute``), the input was fine. An option value out of range is an input error (1).
EXIT_INPUT_ERROR = 1
EXIT_ROBOT_FAILED = 3

Progress = Callable[[int, int], None]


def command_app(**attrs: Any) -> typer.Typer:
    """The typer app of one ``glide`` command or sub-group, its help in plain text.

    Rich markup is off (as for the ``glide`` group), so an option's help shows square
    brackets as written (``[tags]``, ``[colour]``: TOML tables) and a flag shows no
    value placeholder; the shell-completion options are the group's alone.

    Args:
        attrs: further ``typer.Typer`` settings (``help=...``).
    """
    return typer.Typer(add_completion=False, rich_markup_mode=None, **attrs)


def reports_errors(func: F) -> F:
    """Turn a GlideError raised by ``func`` into one line on stderr and exit 1.

    The command runs in one output transaction: what it writes is committed when it
    returns, and nothing is written when it fails.
    """

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from perception.io.files import output_transaction

        try:
            with output_transaction():  # outputs appear together, or not at all
                return func(*args, **kwargs)
        except GlideError as err:
            from glide_plan.cli.flags import message_for

            typer.echo(f"glide: {message_for(err)}", err=True)
            raise typer.Exit(EXIT_INPUT_ERROR) from None

    return wrapper  # type: ignore[return-value]


DomainOpt = Annotated[
    Path | None,
    typer.Option(
        "--domain",
        "-d",
        help="PDDL domain file (default: domain.pddl beside PROBLEM or in its parent folder).",
    ),
]
ProblemOpt = Annotated[Path, typer.Option("--problem", "-p", help="PDDL problem file.")]
RolesOpt = Annotated[
    Path | None, typer.Option("--roles", help="Roles file (default: roles.toml beside the domain).")
]
SlackOpt = Annotated[
    int,
    typer.Option(
        "--slack",
        min=0,
        max=lim.MAX_SLACK,
        help="Admit plans up to K steps longer than the shortest.",
    ),
]
TableRadiusOpt = Annotated[
    float | None,
    typer.Option(
        "--table-radius",
        callback=lim.in_range(*lim.TABLE_RANGE_M, unit="m"),
        help="Round table of radius R metres.",
    ),
]
TableRectOpt = Annotated[
    str | None,
    typer.Option(
        "--table-rect",
        callback=lim.table_rect_in_range,
        help="Rectangular table XMIN,YMIN,XMAX,YMAX (m).",
    ),
]
ParamsOpt = Annotated[
    Path | None, typer.Option("--params", help="Model parameters (JSON, from glide fit).")
]
BeamOpt = Annotated[
    int | None,
    typer.Option(
        "--beam",
        min=1,
        max=lim.MAX_BEAM,
        help="exact: keep this many partial plans per plan-graph node (approximate; "
        "for tasks whose steps share instances in too many ways).",
    ),
]

# The targets' options, shared by the commands that make targets (execute, export ros2)
MaxSigmaOpt = Annotated[
    float | None,
    typer.Option(
        "--max-sigma",
        callback=lim.in_range(0.0, lim.TABLE_RANGE_M[1], unit="m"),
        help="Grasp threshold on an instance's 1-sigma (m) (default: half the object size).",
    ),
]
TablePoseOpt = Annotated[
    str | None,
    typer.Option(
        "--table-pose",
        help="Table frame in the robot's world: X,Y,Z,YAW_DEG (default: 0,0,0,0).",
    ),
]
FrameIdOpt = Annotated[str, typer.Option("--frame-id", help="The world frame's name in the poses.")]
ObjectSizeOpt = Annotated[
    float | None,
    typer.Option(
        "--object-size", help="Object size (m) (default: the sizes the grounded plan records)."
    ),
]


class Method(enum.StrEnum):
    """Inference methods."""

    exact = "exact"
    is_ = "is"


class Estimate(enum.StrEnum):
    """Where exact grounding takes instances from."""

    map = "map"
    posterior = "posterior"


MethodOpt = Annotated[Method, typer.Option("--method", help="Inference method.")]


def params_model(path: Path | None) -> ModelParams | None:
    """The ``--params`` file's :class:`~grounding.model.params.ModelParams`, or ``None``.

    ``None`` means the task's or the method's default.

    Raises:
        InputFileError: the file cannot be read or is not a valid parameter file.
    """
    if path is None:
        return None
    from grounding.model.params import ModelParams
    from perception.io.files import read_json_model

    return read_json_model(path, ModelParams, "parameter file")


def is_stdout(path: Path | None) -> bool:
    """Whether an ``--out`` value is ``-`` (standard output)."""
    return path is not None and str(path) == "-"


def write_document(out: Path | None, text: str) -> None:
    """Write one document to ``out`` atomically, or print it (``None`` or ``-``)."""
    from perception.io.files import atomic_write_text

    if out is None or is_stdout(out):
        typer.echo(text, nl=not text.endswith("\n"))
    else:
        atomic_write_text(out, text)


def progress_bar(label: str, enabled: bool = True, counted: bool = True) -> Any:
    """A rich progress bar on stderr, as a context manager yielding a callback.

    The bar appears once the work has been reporting for half a second (quick work
    shows none); ``counted``: show done/total, else a percentage.
    """

    @contextlib.contextmanager
    def bar() -> Iterator[Progress | None]:
        if not enabled:  # rich is not even imported
            yield None
            return
        from rich.console import Console

        console = Console(stderr=True)
        if not enabled or not console.is_terminal:
            yield None
            return
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TaskProgressColumn,
            TimeElapsedColumn,
        )

        first_s: float | None = None  # when the work first reported
        shown: tuple[Progress, Any] | None = None  # made once it has reported for 0.5 s

        def update(done: int, total: int) -> None:
            nonlocal first_s, shown
            if shown is None:
                now = time.monotonic()
                if first_s is None:
                    first_s = now
                if now - first_s <= 0.5:
                    return
                count = MofNCompleteColumn() if counted else TaskProgressColumn()
                prog = Progress(label, BarColumn(), count, TimeElapsedColumn(), console=console)
                prog.start()
                shown = (prog, prog.add_task(label, total=None))
            shown[0].update(shown[1], completed=done, total=total)

        try:
            yield update
        finally:
            if shown is not None:
                shown[0].stop()

    return bar()
